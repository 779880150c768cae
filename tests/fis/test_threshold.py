"""Where U*_bar can decide: the band of U* at U = U_bar, against explicit Minkowski sums and
the closed form for identical legs."""

from __future__ import annotations

import pytest

from fistool import (
    FISParams,
    FISQuery,
    ParameterError,
    load_robot,
    marginal_utility_explicit,
    precompute,
    touchdown_position,
    volume,
)
from fistool.fis.threshold import BAND_KEYS, marginal_utility_band, utility_position


def neighbours(robot):  # type: ignore[no-untyped-def]
    return {leg.name: leg.neighbours for leg in robot.legs}


@pytest.fixture(scope="module")
def anymal_c():  # type: ignore[no-untyped-def]
    robot = load_robot("anymal_c")
    return robot, precompute(robot, FISParams(n_nodes=20))


def test_identical_legs_follow_the_closed_form(go1, go1_tables) -> None:  # type: ignore[no-untyped-def]
    # go1's four legs have the same sagittal FIS; k copies of a convex set sum to k times it,
    # so with all legs at the same U the areas go as k^2.
    band = marginal_utility_band(go1_tables, neighbours(go1))
    for row in band.values():
        assert row["three_spent"] == pytest.approx(1 - (2 / 3) ** 2, abs=1e-6)
        assert row["pair_spent"] == pytest.approx(0.75, abs=1e-6)


@pytest.mark.parametrize("direction", ["forward", "backward"])
def test_band_equals_explicit_sums(anymal_c, explicit_pfis, direction: str) -> None:  # type: ignore[no-untyped-def]
    robot, T = anymal_c
    d = 0 if direction == "forward" else 1
    q = FISQuery(T)
    band = marginal_utility_band(T, neighbours(robot), 0.15, 0.9, direction)
    td = [touchdown_position(T, leg, 0.9, d) for leg in T.legs]
    spent = [utility_position(q, l, td[l], 0.15, d) for l in range(4)]
    for l, leg in enumerate(T.legs):
        # The candidate's foot is where its U (explicit areas) is 0.15.
        ref = volume(explicit_pfis(T, l, td[l], d))
        assert volume(explicit_pfis(T, l, spent[l], d)) / ref == pytest.approx(0.15, abs=1e-9)
        three = [l] + [T.legs.index(n) for n in robot.legs[robot.leg_names.index(leg)].neighbours]
        fresh = [explicit_pfis(T, l, spent[l], d)] + [
            explicit_pfis(T, k, td[k], d) for k in three[1:]
        ]
        tired = [explicit_pfis(T, k, spent[k], d) for k in three]
        assert band[leg]["three_fresh"] == pytest.approx(
            marginal_utility_explicit(fresh, 1.0)[0], abs=1e-9
        )
        assert band[leg]["three_spent"] == pytest.approx(
            marginal_utility_explicit(tired, 1.0)[0], abs=1e-9
        )


def test_band_is_ordered_and_in_range(anymal_c) -> None:  # type: ignore[no-untyped-def]
    # More legs with more FIS left make any one leg matter less.
    robot, T = anymal_c
    for row in marginal_utility_band(T, neighbours(robot)).values():
        assert set(row) == set(BAND_KEYS)
        v = [row["four_fresh"], row["three_fresh"], row["three_spent"], row["pair_spent"]]
        assert 0 < v[0] < v[1] < v[2] < v[3] < 1


def test_utility_position_clamps_to_the_sweep(go1_tables) -> None:  # type: ignore[no-untyped-def]
    q = FISQuery(go1_tables)
    td = touchdown_position(go1_tables, "LF", 0.9)
    assert utility_position(q, 0, td, 1e-12, 0) == go1_tables.x[0, 0]
    assert utility_position(q, 0, td, 1.0, 0) == pytest.approx(td, abs=1e-9)


def test_band_rejects_bad_input(go1, go1_tables, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ParameterError, match="utility_threshold"):
        marginal_utility_band(go1_tables, neighbours(go1), utility_threshold=1.0)
    with pytest.raises(ParameterError, match="neighbours"):
        marginal_utility_band(go1_tables, {"LF": ("XX",)})
    with pytest.raises(ParameterError, match="touchdown_x_m"):
        marginal_utility_band(go1_tables, neighbours(go1), touchdown_x_m={"XX": 0.0})
    # 3D tables too large for their mixed volumes cannot answer (the message names the nodes).
    import fistool.fis.tables as tables_module

    monkeypatch.setattr(tables_module, "MAX_MIXED_3D", 20)
    with pytest.raises(ParameterError, match="nodes"):
        marginal_utility_band(precompute(go1, FISParams(n_nodes=6, dims=3)), neighbours(go1))
