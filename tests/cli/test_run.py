"""`fistool run scenario`: happy path, listing, and every bad input as one line, exit code 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from fistool.cli import main
from fistool.log.reader import read_log


def run(*args: str, env: dict[str, str] | None = None) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, list(args), env=env)
    return r.exit_code, r.stdout, r.stderr


def test_list_shows_shipped_scenarios_one_line_each() -> None:
    code, out, _ = run("run", "scenario", "--list")
    assert code == 0
    lines = out.strip().splitlines()
    names = [ln.split()[0] for ln in lines]
    assert {"stand", "trot", "treadmill-trot", "speed-ramp"} <= set(names)
    assert all(len(ln.split()) > 1 for ln in lines)


def test_run_writes_a_log_and_prints_the_summary(tmp_path: Path) -> None:
    out = tmp_path / "x" / "trot.mcap"
    code, text, err = run(
        "run",
        "scenario",
        "trot",
        "--set",
        "duration_s=1",
        "--robot",
        "anymal_c",
        "--seed",
        "5",
        "--out",
        str(out),
    )
    assert code == 0, err
    for word in ("simulated", "distance", "speed", "fell       no", "steps", str(out)):
        assert word in text
    log = read_log(out)
    assert log.meta["robot"] == "anymal_c" and log.meta["seed"] == 5
    assert len(log.messages["/state"]) == 500


def test_viewer_and_video_without_display_or_gl_still_run(tmp_path: Path) -> None:
    env = {"DISPLAY": "", "WAYLAND_DISPLAY": "", "MUJOCO_GL": "egl"}
    code, text, err = run(
        "run",
        "scenario",
        "stand",
        "--set",
        "duration_s=0.3",
        "--out",
        str(tmp_path / "s.mcap"),
        "--viewer",
        "--video",
        str(tmp_path / "v.gif"),
        env=env,
    )
    assert code == 0, err
    assert "--viewer: no display" in text
    assert "--video:" in text or "video:" in text


@pytest.mark.parametrize(
    "args, message",
    [
        (("nope",), "unknown scenario; shipped:"),
        (("trot", "--set", "duraton_s=1"), "duraton_s: unknown key"),
        (("trot", "--set", "duration_s=abc"), "duration_s: expected a number"),
        (("trot", "--set", "duration_s"), "expected KEY=VALUE"),
        (("trot", "--controller", "jumpy"), "--controller"),
        (("trot", "--robot", "go3"), "unknown robot"),
        (("missing.toml",), "no such file"),
        (("trot", "--out", "/proc/nope/x.mcap"), "/proc/nope/x.mcap"),
    ],
)
def test_bad_inputs_are_one_line_and_exit_2(args: tuple[str, ...], message: str) -> None:
    code, out, err = run("run", "scenario", *args, "--quiet")
    assert code == 2, (out, err)
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_no_scenario_given_is_a_usage_error() -> None:
    code, _, err = run("run", "scenario")
    assert code == 2 and "--list" in err


def test_a_full_disk_mid_run_is_one_line_and_keeps_the_log(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import errno
    import warnings

    from fistool.log.writer import McapSink

    real_flush = McapSink.flush
    calls = {"n": 0}

    def flush(self: McapSink) -> None:
        calls["n"] += 1
        if calls["n"] > 1:  # the disk fills after the first flush
            raise OSError(errno.ENOSPC, "No space left on device")
        real_flush(self)

    monkeypatch.setattr(McapSink, "flush", flush)
    out = tmp_path / "full.mcap"
    code, text, err = run("run", "scenario", "stand", "--set", "duration_s=3", "--out", str(out))
    assert code == 2
    errors = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "No space left on device" in errors[0] and str(out) in errors[0]
    assert "Traceback" not in err + text
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an unfinished log is what a killed run leaves
        log = read_log(out)
    # The first second was flushed before the disk filled (500 ticks a second).
    assert log.unfinished and log.summary is None and len(log.messages["/state"]) >= 500


def test_a_disk_error_while_writing_a_report_is_one_line(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import errno

    import fistool.analysis.report as report

    out = tmp_path / "s.mcap"
    assert run("run", "scenario", "stand", "--set", "duration_s=0.2", "--out", str(out))[0] == 0

    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "r" / "gait.png"))

    monkeypatch.setattr(report, "analyze_log", full)
    code, _, err = run("analyze", "log", str(out), "--out", str(tmp_path / "r"))
    assert code == 2
    assert err.count("\n") == 1 and "gait.png: No space left on device" in err
