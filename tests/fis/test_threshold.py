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
        assert row["nbrs_spent"] == pytest.approx(1 - (2 / 3) ** 2, abs=1e-6)
        assert row["partners_spent"] == pytest.approx(0.75, abs=1e-6)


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
        assert band[leg]["nbrs_fresh"] == pytest.approx(
            marginal_utility_explicit(fresh, 1.0)[0], abs=1e-9
        )
        assert band[leg]["nbrs_spent"] == pytest.approx(
            marginal_utility_explicit(tired, 1.0)[0], abs=1e-9
        )


def test_band_is_ordered_and_in_range(anymal_c) -> None:  # type: ignore[no-untyped-def]
    # More legs with more FIS left make any one leg matter less.
    robot, T = anymal_c
    for row in marginal_utility_band(T, neighbours(robot)).values():
        assert set(row) == set(BAND_KEYS)
        v = [row["all_fresh"], row["nbrs_fresh"], row["nbrs_spent"], row["partners_spent"]]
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


def test_a_hexapods_band_uses_its_tripods_and_names_them(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from fistool.fis.threshold import format_band, partner_set
    from tests.robots import HEXAPOD, legged_urdf

    urdf = tmp_path / "hex.urdf"
    urdf.write_text(legged_urdf(HEXAPOD))
    robot = load_robot(urdf)
    nb = neighbours(robot)
    assert nb["L2"] == ("L1", "L3", "R2")
    tripods = {partner_set(robot.leg_names, nb, leg) for leg in robot.leg_names}
    assert tripods == {("L1", "L3", "R2"), ("L2", "R1", "R3")}
    band = marginal_utility_band(precompute(robot, FISParams(n_nodes=12)), nb)
    # Six identical legs: a tripod at U_bar sums three copies (1 - (2/3)^2); a middle leg and
    # its three neighbours four (1 - (3/4)^2); fresh neighbours leave it less.
    for leg, row in band.items():
        assert row["partners_spent"] == pytest.approx(1 - (2 / 3) ** 2, abs=1e-6)
        k = 1 + len(nb[leg])
        assert row["nbrs_spent"] == pytest.approx(1 - ((k - 1) / k) ** 2, abs=1e-6)
        assert 0 < row["all_fresh"] < row["nbrs_fresh"] < row["nbrs_spent"]
    sizes = {leg: (1 + len(nb[leg]), 3) for leg in nb}
    header = format_band(band, group_sizes=sizes).splitlines()[3]
    assert "6 legs, fresh" in header and "tripod, spent" in header and "nan" not in header
