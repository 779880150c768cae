"""Scenario files: every shipped one loads; every bad input is named."""

from __future__ import annotations

import pytest

from fistool.errors import ScenarioError
from fistool.sim.scenario import (
    Scenario,
    find_scenario,
    list_scenarios,
    load_scenario,
)

SHIPPED = {"stand", "trot", "treadmill-trot", "speed-ramp"}


def test_shipped_scenarios_are_listed_and_load():
    names = {n for n, _ in list_scenarios()}
    assert SHIPPED <= names
    for n, desc in list_scenarios():
        sc, text, _ = load_scenario(n)
        assert isinstance(sc, Scenario) and sc.name == n and desc and text


def test_overrides_reach_nested_tables_and_shortcuts_win():
    sc, _, _ = load_scenario(
        "trot",
        ["duration=2.5", "controller.swing_time_s=0.3", "controller.balance.kp_height=90"],
        robot="anymal_c",
        controller="baseline-walk",
        seed=7,
    )
    assert sc.duration_s == 2.5
    assert sc.controller.swing_time_s == 0.3 and sc.controller.balance.kp_height == 90
    assert sc.robot == "anymal_c" and sc.controller.kind == "baseline-walk" and sc.seed == 7


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize(
    "text, key, expected",
    [
        ("duraton_s = 3", "duraton_s", "unknown key"),
        ('duration_s = "long"', "duration_s", "expected a number"),
        ("[controller]\nkind = 3", "controller.kind", "expected a string"),
        ('[controller]\nkind = "jump"', "controller", "one of stand, baseline-trot"),
        ("[controller]\nswing_tme_s = 0.3", "controller.swing_tme_s", "unknown key"),
        ("[[command]]\nvx_mps = 0.5", "command[0]", "t_s"),
        ("[[command]]\nt_s = 1\n[[command]]\nt_s = 0.5", "command", "time order"),
        ("[world]\nbelts = [{ x_range_m = [1, 0] }]", "world.belts.x_range_m", "low < high"),
        ("[world]\nboards = [{ under_legs = ['XX'] }]", "world.boards.under_legs", "unknown leg"),
        ("[injury]\nleg = 'RH'\nhalf_range_rad = -1", "injury.half_range_rad", "> 0"),
        ("[rates]\ncontrol_hz = 400\nphysics_hz = 1000", "rates", "integer multiple"),
        ("[[pushes]]\nt_s = 1\nimpulse_Ns = [1, 2]", "pushes[0].impulse_Ns", "array of 3"),
        ("duration_s = 0", "duration_s", "> 0"),
        ("duration_s = = 3", "", "TOML syntax error"),
        ("suite = 'x'", "suite", "suite file"),
    ],
)
def test_bad_scenarios_fail_naming_file_key_and_type(tmp_path, text, key, expected):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert path in msg and expected in msg
    assert key in msg


def test_bad_set_and_unknown_names():
    with pytest.raises(ScenarioError, match="KEY=VALUE"):
        load_scenario("trot", ["duration_s"])
    with pytest.raises(ScenarioError, match="unknown key"):
        load_scenario("trot", ["controler.kind=stand"])
    with pytest.raises(ScenarioError, match="unknown scenario; shipped: .*trot"):
        find_scenario("no-such-scenario")
    with pytest.raises(ScenarioError, match="no such file"):
        find_scenario("missing.toml")
    with pytest.raises(ScenarioError, match="--controller"):
        load_scenario("trot", controller="utility-but-wrong")


def test_relative_urdf_paths_resolve_against_the_scenario_file(tmp_path, quad_urdf):
    sub = tmp_path / "scenarios"
    sub.mkdir()
    path = _write(sub, f'robot = "../{quad_urdf.name}"\n')
    sc, _, _ = load_scenario(path)
    assert sc.robot == str(quad_urdf.resolve())
