"""Grid expansion, without simulation: names unique, every axis used, each mistake named."""

from __future__ import annotations

import itertools
import tomllib
from pathlib import Path

import pytest

from fistool.analysis.grid import Grid, expand_grid, format_value
from fistool.analysis.suite import load_suite
from fistool.config import from_dict
from fistool.errors import ScenarioError

PUSH = "pushes=[{t_s=6.0, direction_deg={direction_deg}, impulse_Ns_per_kg={impulse_Ns_per_kg}}]"


def _grid(**kw: object) -> Grid:
    base: dict[str, object] = {
        "name": "p-{robot}-{controller}-{direction_deg}-{impulse_Ns_per_kg}-s{seed}",
        "scenario": "push-forward",
        "robot": ["anymal_c", "go1"],
        "controller": ["utility", "baseline-trot"],
        "axes": {"direction_deg": [0, 90, 180], "impulse_Ns_per_kg": [0.5, 1.0], "seed": [0, 1]},
        "set": [PUSH],
        "expect": ["fell = false"],
    }
    base.update(kw)
    return from_dict(Grid, base, "g.toml", "grids.0")


def test_a_grid_is_the_product_of_its_axes_with_each_value_in_place() -> None:
    pts = expand_grid(_grid(), "g.toml", "grids.0")
    assert len(pts) == 2 * 2 * 3 * 2 * 2
    assert len({p.name for p in pts}) == len(pts)
    want = set(
        itertools.product(
            ["anymal_c", "go1"], ["utility", "baseline-trot"], [0, 90, 180], [0.5, 1.0], [0, 1]
        )
    )
    got = {
        (p.robot, p.controller, p.axes["direction_deg"], p.axes["impulse_Ns_per_kg"], p.seed)
        for p in pts
    }
    assert got == want
    p = next(p for p in pts if p.name == "p-go1-utility-90-1.0-s1")
    assert p.scenario == "push-forward" and p.seed == 1
    assert p.set == (
        "pushes=[{t_s=6.0, direction_deg=90, impulse_Ns_per_kg=1.0}]",
    )  # the inline table's own braces are left alone
    assert p.axes == {
        "scenario": "push-forward",
        "robot": "go1",
        "controller": "utility",
        "direction_deg": 90,
        "impulse_Ns_per_kg": 1.0,
        "seed": 1,
    }


def test_values_are_written_as_toml_writes_them() -> None:
    assert [format_value(v) for v in (1, 1.0, 0.55, 1e-5, True, "go1")] == [
        "1",
        "1.0",
        "0.55",
        "1e-05",
        "true",
        "go1",
    ]
    for v in (0.1, 2.5, 1e-5, 3):  # what --set reads back is the value itself
        assert tomllib.loads(f"x = {format_value(v)}")["x"] == v


@pytest.mark.parametrize(
    "change, key, message",
    [
        (
            {"name": "p-{robot}-{controller}-{direction_deg}-s{seed}"},
            "grids.0.name",
            "'impulse_Ns_per_kg' has 2 values but is not in the name",
        ),
        (
            {"set": ["duration_s=1"]},
            "grids.0.axes.direction_deg",
            "is not used: put {direction_deg} in set",
        ),
        (
            {"set": [PUSH, "duration_s={duration}"]},
            "grids.0.set",
            "{duration} is not an axis of this grid",
        ),
        ({"name": "p-{robt}"}, "grids.0.name", "{robt} is not an axis"),
        (
            {"axes": {"direction_deg": [], "impulse_Ns_per_kg": [1.0], "seed": [0]}},
            "grids.0.axes.direction_deg",
            "non-empty array",
        ),
        (
            {"axes": {"direction_deg": [0, 0], "impulse_Ns_per_kg": [1.0], "seed": [0]}},
            "grids.0.axes.direction_deg",
            "repeated values",
        ),
        (
            {"axes": {"direction_deg": [0], "impulse_Ns_per_kg": [[1.0]], "seed": [0]}},
            "grids.0.axes.impulse_Ns_per_kg[0]",
            "a number, string or boolean",
        ),
        (
            {"axes": {"direction_deg": [0], "impulse_Ns_per_kg": [1.0], "seed": [-1]}},
            "grids.0.axes.seed",
            "seeds are integers",
        ),
        (
            {"axes": {"robot": ["go1"], "direction_deg": [0], "impulse_Ns_per_kg": [1.0]}},
            "grids.0.axes.robot",
            "give robot as the grid's own key",
        ),
        ({"axes": [1, 2]}, "grids.0.axes", "a table of arrays"),
        ({"robot": []}, "grids.0.robot", "an empty array"),
        (
            {
                "axes": {
                    "direction_deg": list(range(360)),
                    "impulse_Ns_per_kg": [float(i) for i in range(80)],
                    "seed": [0, 1],
                }
            },
            "grids.0",
            "at most 100000 in one grid",
        ),
    ],
)
def test_each_grid_mistake_names_the_grid_and_the_axis(change, key, message) -> None:
    with pytest.raises(ScenarioError) as err:
        expand_grid(_grid(**change), "g.toml", "grids.0")
    assert err.value.key == key and message in str(err.value), str(err.value)


def test_suite_files_report_grid_errors_as_one_line(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text(
        'suite = "s"\n[[grids]]\nname = "a-{seed}"\nscenario = "stand"\n'
        'axes = { seed = [0, 1], speed = [1, 2] }\nset = ["duration_s=1"]\n'
    )
    with pytest.raises(ScenarioError) as err:
        load_suite(str(f))
    assert str(err.value) == (
        f"{f}: grids.0.name: axis 'speed' has 2 values but is not in the name: add {{speed}} so every run's name is its own"
    )
    # Two grids that give the same name, and a name that cannot be a file name.
    f.write_text(
        'suite = "s"\n[[grids]]\nname = "a-{seed}"\nscenario = "stand"\nseed = [0, 1]\n'
        '[[runs]]\nname = "a-1"\nscenario = "stand"\n'
    )
    with pytest.raises(ScenarioError, match="names must be unique; repeated: a-1"):
        load_suite(str(f))
    f.write_text('suite = "s"\n[[grids]]\nname = "a/{seed}"\nscenario = "stand"\nseed = [0, 1]\n')
    with pytest.raises(ScenarioError, match=r"grids.0.name: 'a/0': a run's name names its files"):
        load_suite(str(f))
    # A bad scenario inside a grid names the grid and the run.
    f.write_text(
        'suite = "s"\n[[grids]]\nname = "a-{seed}"\nscenario = "stand"\nseed = [0, 1]\nset = ["duraton_s=1"]\n'
    )
    with pytest.raises(ScenarioError, match=r"grids.0 \(a-0\).*duraton_s"):
        load_suite(str(f))


def test_the_shipped_grids_expand_to_their_documented_runs() -> None:
    plan = load_suite("push-sweep")
    assert len(plan.runs) == 2 * 2 * 2 * 8 * 6 * 3  # walking/standing x robots x ctrl x ...
    assert set(plan.grid_of.values()) == {"walking 0.3 m/s", "standing"}
    plan = load_suite("gait-grid")
    assert sorted(r.name for r in plan.runs) == sorted(
        [f"mu{m}-go1" for m in (0.6, 0.65, 0.7, 0.75, 0.8)]
        + ["mu0.6-go1-paper-onset", "mu0.7-go1-paper-onset"]
        + ["mu0.6-go1-areas", "mu0.8-go1-areas"]
        + [f"mu{m}-anymal_c" for m in (0.6, 0.7, 0.8)]
    )
    # Only the paper's onset rule (the ablation) is expected to give three beats anywhere.
    three_beat = {r.name for r in plan.runs if any("three-beat" in e for e in r.expect)}
    assert three_beat == {"mu0.6-go1-paper-onset", "mu0.7-go1-paper-onset"}
    assert {r.name for r in plan.runs if "controller.utility.attitude_gain=0.0" in r.set} == {
        "mu0.6-go1-paper-onset",
        "mu0.7-go1-paper-onset",
    }
