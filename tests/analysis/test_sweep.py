"""Sweep results as data: flattening, the push tables and maps, from runs built by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fistool.analysis.sweep import (
    analyze_sweep,
    flatten,
    largest_recovered,
    push_recovered,
    push_table,
    read_results,
    results_frame,
    write_results,
)
from fistool.errors import FistoolError


def _summary(fell: bool, recovered: bool) -> dict:
    return {
        "scenario": "push-forward",
        "robot": "go1",
        "fell": fell,
        "steps": {"LF": 3, "RF": 4},
        "segments": [{"gait": "stand"}, {"gait": "trot", "beats": 2}],
        "recoveries": [
            {"kind": "belt start", "recovered": True},
            {"kind": "push", "recovered": recovered},
        ],
        "notes": ["a note"],
    }


def test_flatten_names_paths_as_expectations_read_them() -> None:
    flat = flatten(_summary(False, True))
    assert flat["steps.LF"] == 3 and flat["segments.1.gait"] == "trot"
    assert flat["recoveries.1.recovered"] is True and flat["notes.0"] == "a note"


def test_a_push_counts_as_recovered_only_without_a_fall() -> None:
    assert push_recovered(_summary(False, True)) is True
    assert push_recovered(_summary(True, True)) is False
    assert push_recovered(_summary(False, False)) is False
    assert push_recovered({"fell": False, "recoveries": []}) is None
    assert push_recovered(None) is None


def _runs() -> tuple[list[dict], dict[str, dict]]:
    """utility recovers everything up to 1.0 N s/kg at 0 deg and only 0.5 at 90 deg (one seed
    of two fails at 1.0); baseline recovers 0.5 at 0 deg, and nothing at 90 deg."""
    ok = {
        ("utility", 0, 0.5): (True, True),
        ("utility", 0, 1.0): (True, True),
        ("utility", 0, 1.5): (False, False),
        ("utility", 90, 0.5): (True, True),
        ("utility", 90, 1.0): (True, False),
        ("utility", 90, 1.5): (True, False),  # above a failed impulse: not counted
        ("baseline-trot", 0, 0.5): (True, True),
        ("baseline-trot", 0, 1.0): (False, True),
        ("baseline-trot", 0, 1.5): (False, False),
        ("baseline-trot", 90, 0.5): (False, False),
        ("baseline-trot", 90, 1.0): (False, False),
        ("baseline-trot", 90, 1.5): (False, False),
    }
    runs, axes = [], {}
    for (c, d, j), seeds in ok.items():
        for s, rec in enumerate(seeds):
            name = f"{c}-{d}-{j}-s{s}"
            summ = {**_summary(not rec, rec), "controller": c, "seed": s}
            runs.append({"name": name, "summary": summ, "error": None, "wall_s": 1.0})
            axes[name] = {"controller": c, "direction_deg": d, "impulse_Ns_per_kg": j, "seed": s}
    runs.append({"name": "broken", "summary": None, "error": "KilledWorker: x", "wall_s": 0.0})
    return runs, axes


def test_push_tables_count_seeds_and_the_largest_impulse_all_recovered(tmp_path: Path) -> None:
    runs, axes = _runs()
    df = results_frame(runs, axes, dict.fromkeys(axes, "walk"), {})
    assert len(df) == 25 and df.loc[df["name"] == "broken", "error"].item() == "KilledWorker: x"
    # Without expectations a run passes when it ran, whether it fell or not.
    assert df.loc[df["name"] != "broken", "passed"].all()
    assert not df.loc[df["name"] == "broken", "passed"].item()
    t = push_table(df)
    frac = {
        (r["controller"], r["axis.direction_deg"], r["axis.impulse_Ns_per_kg"]): r["fraction"]
        for _, r in t.iterrows()
    }
    assert frac[("utility", 90, 1.0)] == 0.5 and frac[("utility", 0, 1.0)] == 1.0
    best = {
        (r["controller"], r["axis.direction_deg"]): r["largest_Ns_per_kg"]
        for _, r in largest_recovered(t).iterrows()
    }
    assert best == {
        ("utility", 0): 1.0,
        ("utility", 90): 0.5,
        ("baseline-trot", 0): 0.5,
        ("baseline-trot", 90): 0.0,
    }
    # Through parquet and back, and the maps from it.
    write_results(df, tmp_path)
    back = read_results(tmp_path)

    def same(d: pd.DataFrame) -> pd.DataFrame:  # a missing value may come back as NaN
        return d.astype(object).where(d.notna(), None)

    pd.testing.assert_frame_equal(same(back), same(df))
    files, md = analyze_sweep(tmp_path)
    names = sorted(f.name for f in files)
    assert names == ["push-map-go1-walk.png", "tables.md"]
    assert "| utility | 1 | 0.5 |" in md and "| baseline-trot | 0.5 | 0 |" in md


def test_analyze_sweep_names_a_folder_without_results(tmp_path: Path) -> None:
    with pytest.raises(FistoolError, match="no results.parquet here"):
        analyze_sweep(tmp_path)
    (tmp_path / "results.parquet").write_text("not parquet")
    with pytest.raises(FistoolError, match="not a readable parquet file"):
        analyze_sweep(tmp_path)


def test_controllers_side_by_side_on_the_same_runs() -> None:
    from fistool.analysis.sweep import controller_table, controller_table_md

    runs = []
    for c, roll, fell in (("baseline-trot", 0.05, False), ("utility", 0.30, True)):
        for s in range(2):
            summ = {
                "scenario": "leash",
                "robot": "go1",
                "controller": c,
                "seed": s,
                "fell": fell and s == 0,
                "attitude": {"roll_p95_rad": roll + 0.01 * s, "pitch_p95_rad": 0.02},
            }
            runs.append({"name": f"{c}-{s}", "summary": summ, "error": None})
    df = results_frame(runs, {}, dict.fromkeys((r["name"] for r in runs), "duel"), {})
    t = controller_table(df).set_index("controller")
    assert t.loc["utility", "falls"] == 1 and t.loc["baseline-trot", "falls"] == 0
    assert t.loc["utility", "attitude.roll_p95_rad"] == pytest.approx(0.305)
    assert t.loc["utility", "attitude.roll_p95_rad/first"] == pytest.approx(0.305 / 0.055)
    assert t.loc["utility", "attitude.pitch_p95_rad/first"] == pytest.approx(1.0)
    md = controller_table_md(df)
    assert "| go1 | leash | 0/2 | 0.055 | 0.020 | 1/2 | 0.305 | 0.020 | 5.55x, 1.00x |" in md
    # One controller only: nothing to set side by side.
    assert controller_table(df[df["controller"] == "utility"]).empty


def test_a_scenario_only_one_controller_ran_has_no_ratio() -> None:
    # The robustness suite runs some scenarios with the utility controller alone: its row must
    # say so, not compare the controller with itself (1.00x).
    from fistool.analysis.sweep import controller_table, controller_table_md

    runs = []
    for sc, c in (("trot", "baseline-trot"), ("trot", "utility"), ("leash", "utility")):
        summ = {
            "scenario": sc,
            "robot": "go1",
            "controller": c,
            "seed": 0,
            "fell": False,
            "attitude": {"roll_p95_rad": 0.01, "pitch_p95_rad": 0.02},
        }
        runs.append({"name": f"{sc}-{c}", "summary": summ, "error": None})
    df = results_frame(runs, {}, dict.fromkeys((r["name"] for r in runs), "g"), {})
    t = controller_table(df).set_index(["scenario", "controller"])
    assert t.loc[("trot", "utility"), "attitude.roll_p95_rad/first"] == pytest.approx(1.0)
    assert np.isnan(t.loc[("leash", "utility"), "attitude.roll_p95_rad/first"])
    md = controller_table_md(df)
    assert "| go1 | leash | - | - | - | 0/1 | 0.010 | 0.020 | - |" in md
    assert "| go1 | trot | 0/1 | 0.010 | 0.020 | 0/1 | 0.010 | 0.020 | 1.00x, 1.00x |" in md


def test_an_expectation_shows_what_it_found_as_a_person_reads_it() -> None:
    from fistool.analysis.suite import parse_expectation

    summary = {
        "stance_s": {"RH": {"mean": 0.3833617021276593}},
        "fell": False,
        "segments": [{"gait": "trot"}],
    }
    e = parse_expectation("stance_s.RH.mean <= 0.35", "suite.toml", "expect")
    assert e.check(summary) == (False, "0.3834")
    assert parse_expectation("fell = false", "s", "e").check(summary) == (True, "False")
    assert parse_expectation("segments.0.gait = 'trot'", "s", "e").check(summary) == (
        True,
        "'trot'",
    )
