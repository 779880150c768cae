"""One robot override mechanism everywhere: --override on precompute, run scenario and report,
and robot_override in scenario and suite files (relative to the file)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from fistool.cli import main
from fistool.log.reader import read_log
from tests.conftest import QUAD, make_urdf

JOINTS = [f"{p}_{j}" for p, _, _ in QUAD for j in ("haa", "hfe", "kfe")]


@pytest.fixture
def no_effort(tmp_path: Path) -> tuple[Path, Path]:
    """A URDF that states no effort limits, and the override that gives them."""
    urdf = tmp_path / "robots" / "box.urdf"
    urdf.parent.mkdir()
    urdf.write_text(make_urdf(QUAD, abduction=True, effort=None))
    ov = tmp_path / "robots" / "box.toml"
    ov.write_text("[torque_limits_Nm]\n" + "".join(f"{j} = 20.0\n" for j in JOINTS))
    return urdf, ov


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, list(args))
    return r.exit_code, r.stdout, r.stderr


def test_run_scenario_takes_the_override_the_precompute_error_asks_for(tmp_path, no_effort):
    urdf, ov = no_effort
    out = tmp_path / "r.mcap"
    base = ["run", "scenario", "stand", "--robot", str(urdf), "--set", "duration_s=0.2", "--quiet"]
    code, _, err = run(*base, "--out", str(out))
    assert code == 2 and "no or zero effort" in err and "--override" in err
    code, text, err = run(*base, "--override", str(ov), "--out", str(out))
    assert code == 0, err
    log = read_log(out)
    assert log.meta["robot_override_text"] == ov.read_text()
    assert log.meta["params"]["robot_override"] == str(ov.resolve())


def test_a_scenario_file_names_its_override_relative_to_itself(tmp_path, no_effort):
    scen = tmp_path / "robots" / "s.toml"
    scen.write_text('robot = "box.urdf"\nrobot_override = "box.toml"\nduration_s = 0.2\n')
    code, _, err = run("run", "scenario", str(scen), "--quiet", "--out", str(tmp_path / "s.mcap"))
    assert code == 0, err


def test_a_suite_gives_every_run_its_override(tmp_path, no_effort):
    urdf, ov = no_effort
    suite = tmp_path / "robots" / "suite.toml"
    suite.write_text(
        'suite = "box"\nrobot_override = "box.toml"\n'
        '[[runs]]\nname = "stand"\nscenario = "stand"\nrobot = "' + str(urdf) + '"\n'
        'set = ["duration_s=0.3"]\nexpect = ["fell = false"]\n'
    )
    code, text, err = run("report", str(suite), "--out", str(tmp_path / "rep"), "--jobs", "1")
    assert code == 0, (text, err)
    res = json.loads((tmp_path / "rep" / "results.json").read_text())
    assert res["passed"] is True
    # --override on the command line stands for every run instead.
    suite.write_text(suite.read_text().replace('robot_override = "box.toml"\n', ""))
    code, _, err = run("report", str(suite), "--out", str(tmp_path / "rep2"))
    assert code == 2 and "no or zero effort" in err
    code, _, err = run("report", str(suite), "--override", str(ov), "--out", str(tmp_path / "rep3"))
    assert code == 0, err


def test_a_bad_override_is_one_line_naming_it(tmp_path, no_effort):
    urdf, ov = no_effort
    ov.write_text("[torque_limits_Nm]\nFL_haa = -3\n")
    code, _, err = run("run", "scenario", "stand", "--robot", str(urdf), "--override", str(ov))
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"error: --override {ov}: robot_override: {ov}: torque_limits_Nm.FL_haa")
    scen = tmp_path / "robots" / "s.toml"
    scen.write_text('robot = "box.urdf"\nrobot_override = "missing.toml"\n')
    code, _, err = run("run", "scenario", str(scen))
    assert code == 2 and "missing.toml: override file not found" in err and str(scen) in err
