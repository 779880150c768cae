"""U and U* from 3D FIS volumes: the mixed-volume tables against explicit 3D Minkowski sums."""

from __future__ import annotations

import numpy as np
import pytest

from fistool import FISParams, FISQuery, ParameterError, load_robot, precompute
from fistool.fis.sets import volume
from fistool.fis.threshold import marginal_utility_band
from fistool.fis.utility import marginal_utility_explicit

NODES = 8


@pytest.fixture(scope="module")
def anymal_c_3d():  # type: ignore[no-untyped-def]
    robot = load_robot("anymal_c")
    return robot, precompute(robot, FISParams(n_nodes=NODES, dims=3))


def test_node_volumes_from_the_tensor_equal_the_explicit_sums(anymal_c_3d) -> None:  # type: ignore[no-untyped-def]
    _, T = anymal_c_3d
    q = FISQuery(T)
    for d in (0, 1):
        for l in range(len(T.legs)):
            v = [q.volume(l, float(T.x[l, i]), d) for i in range(NODES)]
            np.testing.assert_allclose(v, T.volume[d, l], rtol=1e-9)


@pytest.mark.parametrize("direction", [0, 1])
def test_u_and_u_star_equal_explicit_sums(anymal_c_3d, explicit_pfis, direction: int) -> None:  # type: ignore[no-untyped-def]
    _, T = anymal_c_3d
    q = FISQuery(T)
    rng = np.random.default_rng(11)
    for _ in range(4):
        stance = rng.random(4) < 0.8
        stance[rng.integers(4)] = True
        x = rng.uniform(T.x[:, 0], T.x[:, -1])
        td = np.where(direction == 0, T.x[:, -1], T.x[:, 0]) - rng.uniform(0, 0.05, 4) * (
            1 if direction == 0 else -1
        )
        dt = rng.uniform(0.01, 0.03, 4)
        res = q.evaluate(stance, x, td, direction, dt)
        legs = np.flatnonzero(stance)
        P = [explicit_pfis(T, l, x[l], direction) for l in legs]
        np.testing.assert_allclose(
            res.marginal_utility[legs], marginal_utility_explicit(P, dt[legs]), atol=1e-9
        )
        # U is the explicit volume ratio, bounded by 1 (a foot ahead of its touchdown point).
        for k, l in enumerate(legs):
            ref = volume(explicit_pfis(T, l, td[l], direction))
            assert res.utility[l] == pytest.approx(min(volume(P[k]) / ref, 1.0), rel=1e-9)
        assert np.isnan(res.utility[~stance]).all()


def test_identical_legs_follow_the_cubic_closed_form(go1) -> None:  # type: ignore[no-untyped-def]
    # k copies of a convex set sum to k times it, whose volume is k^3 times its own. go1's legs
    # on one side have the same 3D FIS; a left and a right leg are mirror images in Fy, which
    # are not translates of each other, so the four-leg values are not a closed form.
    T = precompute(go1, FISParams(n_nodes=NODES, dims=3))
    same_side = marginal_utility_band(T, {"LF": ["LH"], "LH": ["LF"]})
    for leg in ("LF", "LH"):
        assert same_side[leg]["nbrs_spent"] == pytest.approx(1 - (1 / 2) ** 3, abs=1e-6)
    band = marginal_utility_band(T, {leg.name: leg.neighbours for leg in go1.legs})
    for row in band.values():
        assert row["all_fresh"] < row["nbrs_fresh"] < row["nbrs_spent"] < row["partners_spent"]
        assert row["nbrs_spent"] == pytest.approx(1 - (2 / 3) ** 3, abs=0.01)


def test_3d_queries_refuse_what_needs_the_sagittal_tables(anymal_c_3d, go1, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    _, T = anymal_c_3d
    q = FISQuery(T)
    with pytest.raises(ParameterError, match="dims"):
        q.evaluate(np.ones(4, bool), T.x[:, 3], T.x[:, -1], 0, 0.01, impulse=np.zeros(2))
    with pytest.raises(ParameterError, match="dims"):
        q.support(np.arange(4), T.x[:, 3], np.zeros(4, dtype=np.int64), np.full(4, 0.01))
    # Too many nodes for the mixed-volume tensor (the limit lowered so the test stays small):
    # the tables still hold the volumes, the per-tick query says how many nodes it takes.
    import fistool.fis.tables as tables_module

    monkeypatch.setattr(tables_module, "MAX_MIXED_3D", 20)
    big = precompute(go1, FISParams(n_nodes=6, dims=3))
    assert big.mixed.size == 0 and big.volume.shape == (2, 4, 6)
    with pytest.raises(ParameterError, match="nodes per leg for per-tick 3D queries"):
        FISQuery(big)
