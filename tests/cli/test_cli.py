"""The command line: happy paths and every bad input, one line and exit code 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from fistool.cli import main
from tests.conftest import QUAD, make_urdf


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, list(args))
    return r.exit_code, r.stdout, r.stderr


def test_robots_lists_bundled() -> None:
    code, out, _ = run("robots")
    assert code == 0
    assert "go1" in out and "anymal_c" in out and "LF,RF,LH,RH" in out


def test_precompute_writes_tables_summary_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "go1" / "fis.npz"
    code, text, _ = run("precompute", "go1", "--nodes", "20", "--out", str(out), "--plot")
    assert code == 0, text
    assert out.exists()
    assert "touchdown x" in text and text.count("\nLF ") == 2  # the summary and the U* band
    assert "3 legs, spent" in text and "0.56" in text  # go1's identical legs: 1 - (2/3)^2
    # A figure per leg (there was one for LF only), and the ratios figure.
    for f in [f"ffs_fis_{leg}.{e}" for leg in ("LF", "RF", "LH", "RH") for e in ("png", "svg")]:
        assert (out.parent / f).stat().st_size > 1000
    assert (out.parent / "utility_ratios.png").stat().st_size > 1000


def test_precompute_and_analyze_say_their_progress_on_stderr_unless_quiet(tmp_path: Path) -> None:
    # CliRunner's stderr is no terminal: plain lines, a line per stage and its quarters.
    out = tmp_path / "t.npz"
    code, text, err = run("precompute", "go1", "--nodes", "6", "--dims", "3", "--out", str(out))
    assert code == 0, err
    lines = err.splitlines()
    assert "leg sweeps and feasible force sets: 4/4" in lines[0]
    assert [l.rsplit(" (", 1)[0] for l in lines if l.startswith("pFIS")] == [
        f"pFIS volumes (legs x directions): {k}/8" for k in (2, 4, 6, 8)
    ]
    assert lines[-1].startswith("mixed volumes: 276/276")  # 24 polytopes: 276 pairs, once
    assert "\x1b" not in err and "#" not in err  # no bar drawn into a pipe
    code, text, err = run("precompute", "go1", "--nodes", "6", "--quiet", "--out", str(out))
    assert code == 0 and err == ""
    log = tmp_path / "s.mcap"
    assert (
        run("run", "scenario", "stand", "--set", "duration_s=0.5", "--quiet", "--out", str(log))[0]
        == 0
    )
    code, _, err = run("analyze", "log", str(log), "--out", str(tmp_path / "r"))
    assert code == 0, err
    assert [l.rsplit(" (", 1)[0] for l in err.splitlines()] == [
        "reading the log and computing metrics: 1/1",
        "figures: 5/5",
    ]


def test_precompute_custom_urdf_3d(tmp_path: Path) -> None:
    urdf = tmp_path / "quad.urdf"
    urdf.write_text(make_urdf(QUAD, abduction=True))
    code, text, err = run(
        "precompute",
        str(urdf),
        "--hip-height",
        "0.3",
        "--dims",
        "3",
        "--nodes",
        "5",
        "--out",
        str(tmp_path / "q.npz"),
    )
    assert code == 0, err
    assert "3D" in text
    assert "3 legs, spent" in text and "volumes of the 3D FIS" in text  # the U* band, from volumes


def _bad(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ("notxml", "not a URDF"),
        ("nofeet", "no detectable feet"),
        ("noeffort", "no or zero effort"),
        ("zeroeffort", "no or zero effort"),
        ("height", "cannot reach a hip height"),
        ("mu0", "mu = 0.0 is invalid"),
        ("muneg", "mu = -0.5 is invalid"),
        ("nodes", "nodes = 1 is invalid"),
        ("unknown", "unknown robot"),
        ("missing", "no such file"),
        ("outdir", "cannot write"),
    ],
)
def test_bad_inputs_one_line_exit_2(tmp_path: Path, case: str, match: str) -> None:
    quad = _bad(tmp_path, "quad.urdf", make_urdf(QUAD))
    args = {
        "notxml": [_bad(tmp_path, "x.urdf", "hello")],
        "nofeet": [_bad(tmp_path, "nf.urdf", make_urdf(QUAD, foot_suffix="_end"))],
        "noeffort": [_bad(tmp_path, "ne.urdf", make_urdf(QUAD, effort=None))],
        "zeroeffort": [_bad(tmp_path, "ze.urdf", make_urdf(QUAD, effort='effort="0"'))],
        "height": [quad, "--hip-height", "2.0"],
        "mu0": ["go1", "--mu", "0"],
        "muneg": ["go1", "--mu", "-0.5"],
        "nodes": ["go1", "--nodes", "1"],
        "unknown": ["go3"],
        "missing": [str(tmp_path / "nope.urdf")],
        "outdir": ["go1", "--nodes", "5", "--out", str(tmp_path / "quad.urdf" / "t.npz")],
    }[case]
    code, out, err = (
        run("precompute", *args, "--out", str(tmp_path / "t.npz"))
        if case != "outdir"
        else run("precompute", *args)
    )
    assert code == 2, (out, err)
    assert err.startswith("error: ") and match in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_inspect_reads_tables_back(tmp_path: Path) -> None:
    out = tmp_path / "t.npz"
    assert run("precompute", "a1", "--nodes", "8", "--out", str(out))[0] == 0
    code, text, _ = run("inspect", str(out))
    assert code == 0 and "a1: 4 legs, 2D, 8 nodes" in text and "pin " in text


@pytest.mark.parametrize("content", [b"", b"not a zip", b"PK\x03\x04\x14\x00broken"])
def test_inspect_corrupted_table_file(tmp_path: Path, content: bytes) -> None:
    p = tmp_path / "bad.npz"
    p.write_bytes(content)
    code, _, err = run("inspect", str(p))
    assert code == 2 and "corrupted or not a fistool table file" in err and err.count("\n") == 1


def test_click_never_checks_paths_itself() -> None:
    # Click's readable=True check answers an unreadable path with its usage box; the library
    # names the file in one line instead (root reads anything, so this cannot be shown live).
    import click

    def params(cmd: click.Command) -> list[click.Parameter]:
        if isinstance(cmd, click.Group):
            return [p for c in cmd.commands.values() for p in params(c)]
        return list(cmd.params)

    paths = [p for p in params(main) if isinstance(p.type, click.Path)]
    assert len(paths) >= 10
    assert all(not p.type.readable and not p.type.exists for p in paths)


def test_the_readmes_lists_are_what_the_cli_lists() -> None:
    import re

    from fistool import bundled_names

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    robots = re.search(r"load as legged robots: ([^)]*)\)", readme)
    assert robots is not None
    assert [n.strip() for n in robots.group(1).replace("\n", " ").split(",")] == bundled_names()
    code, out, _ = run("report", "--list")
    assert code == 0
    suites = [line.split()[0] for line in out.splitlines()]
    listed = re.search(r"shipped suites, one line each \(([^)]*)\)", readme)
    assert listed is not None
    assert [n.strip() for n in listed.group(1).replace("\n", " ").split(",")] == suites
    code, _, err = run("report")
    assert code == 2 and err.startswith("error: give a suite name or file; --list shows")
