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
