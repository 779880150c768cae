"""`fistool analyze log|logs` and `fistool report`: reports, gates, and bad inputs."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner
from mcap.writer import Writer

from fistool.cli import main
from fistool.log.record import run_and_log


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, list(args))
    return r.exit_code, r.stdout, r.stderr


@pytest.fixture(scope="module")
def trot_log(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("an") / "trot.mcap"
    run_and_log(
        "trot",
        ["duration_s=3.5", "pushes=[{t_s=2.0, impulse_Ns=[0, 2, 0], duration_s=0.1}]"],
        out=out,
    )
    return out


def test_analyze_log_writes_the_report_folder(trot_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    code, text, err = run("analyze", "log", str(trot_log), "--out", str(out))
    assert code == 0, err
    assert "gait trot" in text and "recovery" in text
    for f in (
        "index.html",
        "report.md",
        "summary.json",
        "foxglove_layout.json",
        "gait_diagram.png",
        "gait_diagram.svg",
        "phase_portraits.png",
        "cot.png",
        "recovery.png",
        "contacts.csv",
        "contacts.parquet",
        "strides.csv",
        "segments.parquet",
    ):
        assert (out / f).exists(), f
    s = json.loads((out / "summary.json").read_text())
    assert s["schema"] == "fistool.summary/1" and s["fell"] is False
    assert set(s["steps"]) == {"LF", "RF", "LH", "RH"}
    seg = s["segments"][1]
    assert seg["gait"] == "trot" and seg["beats"] == 2 and seg["cot"]["abs"] > 0
    assert s["recoveries"][0]["kind"] == "push" and s["recoveries"][0]["recovered"]
    html = (out / "index.html").read_text()
    assert "data:image/png;base64," in html  # self-contained
    # Figures under human titles with captions, not file stems.
    md = (out / "report.md").read_text()
    assert (
        "### Gait diagram" in md
        and "### gait_diagram" not in md
        and "(as the paper's Fig. 4)" in md
    )
    assert "<figcaption>" in html and "<h3>gait_diagram</h3>" not in html
    layout = json.loads((out / "foxglove_layout.json").read_text())
    assert "3D!base" in layout["configById"]


def test_start_end_window(trot_log: Path, tmp_path: Path) -> None:
    code, _, err = run(
        "analyze",
        "log",
        str(trot_log),
        "--out",
        str(tmp_path / "w"),
        "--start",
        "1",
        "--end",
        "2",
        "--no-figures",
    )
    assert code == 0, err
    s = json.loads((tmp_path / "w" / "summary.json").read_text())
    assert s["span_s"][0] >= 1.0 and s["span_s"][1] <= 2.0
    code, _, err = run("analyze", "log", str(trot_log), "--start", "2", "--end", "1")
    assert code == 2 and "--end" in err


def test_unfinished_log_is_analysed_with_a_warning(trot_log: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    data = trot_log.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.8)])
    code, text, err = run("analyze", "log", str(cut), "--out", str(tmp_path / "c"), "--no-figures")
    assert code == 0, err
    assert "warning:" in err and "unfinished" in err
    assert "[unfinished]" in text


def test_analyze_logs_side_by_side(trot_log: Path, tmp_path: Path) -> None:
    code, text, err = run(
        "analyze", "logs", str(trot_log), str(trot_log), "--out", str(tmp_path / "cmp")
    )
    assert code == 0, err
    assert (tmp_path / "cmp" / "comparison.csv").exists() and "trot" in text
    # A table a person reads: units in the titles, rounded numbers, "-" for what is undefined
    # (a standing segment's CoT), never pandas' NaN or 17 digits.
    header = text.splitlines()[0]
    assert "speed [m/s]" in header and "|roll| p95 [rad]" in header
    assert "NaN" not in text and "nan" not in text
    assert not re.search(r"\d\.\d{4,}", text)


def test_bad_logs_are_one_line_exit_2(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_text("not mcap")
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="x")
        w.finish()
    for path, msg in (
        (tmp_path / "none.mcap", "no such file"),
        (junk, "not an MCAP file"),
        (foreign, "not a fistool log"),
    ):
        code, _, err = run("analyze", "log", str(path))
        assert code == 2 and msg in err and len(err.strip().splitlines()) == 1


def _suite(tmp_path: Path, text: str) -> str:
    p = tmp_path / "suite.toml"
    p.write_text(text)
    return str(p)


def test_report_runs_a_suite_and_gates_on_expectations(tmp_path: Path) -> None:
    suite = _suite(
        tmp_path,
        """
suite = "t"
description = "two short runs"
[[runs]]
name = "stand"
scenario = "stand"
set = ["duration_s=1"]
expect = ["fell = false", "steps.LF = 0"]
[[runs]]
name = "trot"
scenario = "trot"
set = ["duration_s=4"]
expect = ["segments.1.gait = 'trot'", "steps.LF > 1000", "segments.7.gait = 'trot'"]
""",
    )
    out = tmp_path / "out"
    code, text, err = run("report", suite, "--out", str(out), "--jobs", "2")
    assert code == 1, (text, err)  # two expectations fail
    assert text.count("pass ") == 3 and text.count("FAIL ") == 2
    assert "no item 7" in text
    res = json.loads((out / "results.json").read_text())
    assert res["passed"] is False and len(res["rows"]) == 5
    assert (out / "index.html").exists() and (out / "runs" / "trot" / "summary.json").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ('suite = "x"\n', "no [[runs]] or [[grids]]"),
        ('description = "no suite key"\n[[runs]]\nname="a"\nscenario="stand"\n', "missing"),
        (
            'suite = "x"\n[[runs]]\nname = "a"\nscenario = "stand"\nexpect = ["fell is false"]\n',
            "expected PATH OP VALUE",
        ),
        ('suite = "x"\n[[runs]]\nname = "a"\nscenaro = "stand"\n', "unknown key"),
        ('suite = "x"\n[[runs]]\nname = "a"\nscenario = "nope"\n', "unknown scenario"),
        (
            'suite = "x"\n[[runs]]\nname = "a"\nscenario = "stand"\nset = ["duraton_s=1"]\n',
            "duraton_s",
        ),
        (
            'suite = "x"\n[[runs]]\nname = "a"\nscenario = "stand"\n[[runs]]\nname = "a"\nscenario = "stand"\n',
            "unique",
        ),
        (
            'suite = "x"\n[[grids]]\nname = "a-{sed}"\nscenario = "stand"\nseed = [0, 1]\n',
            "grids.0.name: {sed} is not an axis of this grid; axes: scenario, seed",
        ),
        ('suite = "x"\n[[grids]]\nname = "a"\nscenaro = "stand"\n', "did you mean 'scenario'?"),
        (  # a path no summary can hold: refused before the runs, not after them
            'suite = "x"\n[[runs]]\nname = "a"\nscenario = "stand"\nexpect = ["atitude.roll_p95_rad < 0.1"]\n',
            "has no field 'atitude'",
        ),
        (
            'suite = "x"\n[[runs]]\nname = "a"\nscenario = "stand"\nexpect = ["segments.last.gait = \'trot\'"]\n',
            "segments is a list: give an item number",
        ),
        (
            'suite = "x"\n[[runs]]\nname = "a"\nscenario = "stand"\nexpect = ["fell.at < 1"]\n',
            "fell is a bool, it has no 'at'",
        ),
    ],
)
def test_bad_suites_fail_before_running(tmp_path: Path, text: str, message: str) -> None:
    code, _, err = run("report", _suite(tmp_path, text), "--out", str(tmp_path / "o"))
    assert code == 2, err
    assert message in err and len(err.strip().splitlines()) == 1


def test_unknown_suite_name() -> None:
    code, _, err = run("report", "no-such-suite")
    assert code == 2 and "unknown suite" in err


def test_the_runs_notes_reach_the_report(tmp_path: Path) -> None:
    # With 3D volumes go1's three-leg U* band at U_bar is 0.52-0.70 (same-side legs identical,
    # left and right mirrored): the run tells that U*_bar 0.8 is above it.
    log = tmp_path / "u.mcap"
    run_and_log("speed-ramp-mu80", ["duration_s=0.2"], robot="go1", out=log)
    code, text, err = run("analyze", "log", str(log), "--out", str(tmp_path / "r"), "--no-figures")
    assert code == 0, err
    all_notes = json.loads((tmp_path / "r" / "summary.json").read_text())["notes"]
    tables = [n for n in all_notes if n.startswith("FIS tables")]  # built or loaded, 2D and 3D
    notes = [n for n in all_notes if not n.startswith("FIS tables")]
    assert [n.split(":")[0] for n in tables] == [
        "FIS tables (2D, 30 nodes)",
        "FIS tables (3D, 16 nodes)",
    ]
    assert len(notes) == 1 and "three-leg U* band (0.52-0.70 at U = 0.15, 3D volumes" in notes[0]
    assert "note       controller.utility.marginal_utility_threshold 0.8" in text
