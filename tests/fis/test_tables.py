"""Tables and per-tick queries against explicit Minkowski sums; utility properties."""

from __future__ import annotations

import numpy as np
import pytest

from fistool import (
    BACKWARD,
    FORWARD,
    FISParams,
    FISQuery,
    ParameterError,
    bundled_names,
    chebyshev_radius,
    combined_fis,
    load_robot,
    marginal_utility_explicit,
    precompute,
    touchdown_position,
    utility_profile,
    volume,
)
from fistool.fis import brake_propel_ratio, push_ratio
from fistool.geometry import contains

rng = np.random.default_rng(3)


@pytest.fixture(autouse=True)
def _fresh_rng() -> None:
    # Each test draws the same numbers whatever ran before it (pytest-xdist spreads tests
    # over workers in no fixed order).
    global rng
    rng = np.random.default_rng(3)


def test_table_volumes_equal_explicit_sums(go1_tables) -> None:  # type: ignore[no-untyped-def]
    T = go1_tables
    for l, leg in enumerate(T.legs[:2]):
        for d in (FORWARD, BACKWARD):
            P = T.pfis(leg, d)
            assert [volume(p) for p in P] == pytest.approx(list(T.volume[d, l]), rel=1e-9)


@pytest.mark.parametrize("trial", range(6))
def test_query_matches_explicit_sums(go1_tables, explicit_pfis, trial: int) -> None:  # type: ignore[no-untyped-def]
    T = go1_tables
    q = FISQuery(T)
    stance = rng.random(4) < 0.75
    stance[rng.integers(4)] = True
    x = rng.uniform(T.x[:, 0], T.x[:, -1])
    td = np.maximum(x, rng.uniform(T.x[:, 0], T.x[:, -1]))
    d = int(rng.integers(2))
    if d == BACKWARD:
        td = np.minimum(x, td)
    dt = rng.uniform(0.005, 0.05, size=4)
    impulse = rng.uniform([-50, 0], [50, 300])
    res = q.evaluate(stance, x, td, d, dt, impulse=impulse)
    legs = np.flatnonzero(stance)
    Ps = [explicit_pfis(T, l, x[l], d) for l in legs]
    assert res.marginal_utility[legs] == pytest.approx(
        marginal_utility_explicit(Ps, dt[legs]), abs=1e-9
    )
    for k, l in enumerate(legs):
        ref = volume(explicit_pfis(T, l, td[l], d))
        assert res.utility[l] == pytest.approx(volume(Ps[k]) / ref, rel=1e-9)
    assert np.all(np.isnan(res.utility[~stance]))
    C = combined_fis(Ps, dt[legs])
    assert res.combined_volume == pytest.approx(volume(C), rel=1e-9)
    assert res.margin_Ns == pytest.approx(chebyshev_radius(C, impulse), abs=1e-6)
    assert res.inside == bool(contains(C, impulse[None])[0])


def test_support_membership_equals_polygon_membership(go1_tables, explicit_pfis) -> None:  # type: ignore[no-untyped-def]
    T = go1_tables
    q = FISQuery(T)
    legs = np.array([0, 1, 3])
    x = np.array([0.05, -0.1, 0.2])
    dirs = np.zeros(3, dtype=np.int64)
    dt = np.full(3, 0.02)
    C = combined_fis([explicit_pfis(T, l, xl, 0) for l, xl in zip(legs, x, strict=True)], dt)
    lo, hi = C.min(axis=0), C.max(axis=0)
    pts = rng.uniform(lo - 10, hi + 10, size=(500, 2))
    inside = contains(C, pts)
    assert 50 < inside.sum() < 450
    got = np.array([q.margin(p, legs, x, dirs, dt) >= -1e-9 for p in pts])
    assert np.array_equal(got, inside)


def test_utility_is_one_at_touchdown_and_non_increasing(go1_tables) -> None:  # type: ignore[no-untyped-def]
    T = go1_tables
    for leg in T.legs:
        U = utility_profile(T, leg, "forward")  # touchdown at the front limit, moving back
        assert U[-1] == pytest.approx(1.0)
        assert np.all(np.diff(U) >= -1e-12)
        Ub = utility_profile(T, leg, "backward")
        assert Ub[0] == pytest.approx(1.0) and np.all(np.diff(Ub) <= 1e-12)
    q = FISQuery(T)
    x = T.x[:, 20].copy()
    res = q.evaluate(np.ones(4, bool), x, x, 0, 0.02)
    assert res.utility == pytest.approx(np.ones(4))
    # A foot ahead of where it landed (moving forward, the sweep runs to smaller x) would have
    # more than its touchdown FIS: U stays 1 (issue 15: a hexapod's U reached 7.75).
    ahead = q.evaluate(np.ones(4, bool), T.x[:, 25].copy(), x, 0, 0.02)
    assert ahead.utility == pytest.approx(np.ones(4))
    assert FISQuery(T).evaluate(np.ones(4, bool), T.x[:, 5].copy(), x, 0, 0.02).utility.max() < 1


def test_marginal_utility_single_leg_and_range(go1_tables) -> None:  # type: ignore[no-untyped-def]
    q = FISQuery(go1_tables)
    x = go1_tables.x[:, 10].copy()
    one = q.evaluate(np.array([False, True, False, False]), x, x, 0, 0.02)
    assert one.marginal_utility[1] == pytest.approx(1.0)
    for _ in range(20):
        st = rng.random(4) < 0.6
        if not st.any():
            continue
        r = q.evaluate(st, rng.uniform(go1_tables.x[:, 0], go1_tables.x[:, -1]), x, 0, 0.02)
        assert np.all((r.marginal_utility[st] >= 0) & (r.marginal_utility[st] <= 1))


def test_fis_area_scales_with_dt_squared(go1_tables) -> None:  # type: ignore[no-untyped-def]
    q = FISQuery(go1_tables)
    legs, x, d = np.arange(4), go1_tables.x[:, 15].copy(), np.zeros(4, dtype=np.int64)
    a1 = q.combined_volume(legs, x, d, np.full(4, 0.01))
    assert q.combined_volume(legs, x, d, np.full(4, 0.03)) == pytest.approx(9 * a1)


def test_tradeoff_ratios_and_touchdown(go1_tables) -> None:  # type: ignore[no-untyped-def]
    T = go1_tables
    bp = brake_propel_ratio(T, "forward")
    assert bp.shape == (4, T.n_nodes) and np.all(bp[np.isfinite(bp)] > 0)
    # Braking capability grows as the foot lands further ahead of the hip.
    assert bp[0, -1] > bp[0, T.n_nodes // 2]
    x_td = touchdown_position(T, "LF", 0.9, "forward")
    assert T.x[0, 0] <= x_td <= T.x[0, -1]
    i = np.searchsorted(T.x[0], x_td)
    assert min(abs(bp[0, i - 1] - 0.9), abs(bp[0, i] - 0.9)) < abs(bp[0, 0] - 0.9)
    assert push_ratio(T).shape == (4, T.n_nodes)


def test_touchdown_lies_in_the_half_of_the_sweep_a_stance_starts_from(go1) -> None:  # type: ignore[no-untyped-def]
    from fistool.robot.model import restrict_leg_motion

    # An injured hind right leg (+-0.3 rad about standing): its ratio reaches 0.5 only at the
    # degenerate rear end of its sweep, where the stance would be empty.
    robot = restrict_leg_motion(go1, "RH", 0.3)
    T = precompute(robot, FISParams(n_nodes=30, hip_height_m=robot.hip_height_m))
    x = T.x[T.leg_index("RH")]
    mid = 0.5 * (x[0] + x[-1])
    fwd = touchdown_position(T, "RH", 0.5, "forward")
    back = touchdown_position(T, "RH", 0.5, "backward")
    assert mid <= fwd <= x[-1] and x[0] <= back <= mid
    assert fwd - x[0] > 0.4 * (x[-1] - x[0])  # at least ~half a stance to sweep
    # A healthy leg's crossing already lies there: unchanged (go1: 0.041 m ahead of the hip).
    assert touchdown_position(T, "LF", 0.5, "forward") == pytest.approx(0.041, abs=2e-3)


def test_precompute_3d_and_2x2d(go1) -> None:  # type: ignore[no-untyped-def]
    T3 = precompute(go1, FISParams(n_nodes=6, dims=3))
    assert T3.volume.shape == (2, 4, 6) and np.all(T3.volume > 0)
    assert np.all(np.diff(T3.volume[FORWARD, 0]) > 0)
    assert T3.volume_pos[0, 0, -1] + T3.volume_neg[0, 0, -1] == pytest.approx(
        T3.volume[0, 0, -1], rel=1e-6
    )


@pytest.mark.parametrize("name", bundled_names())
def test_every_bundled_robot_precomputes(name: str) -> None:
    T = precompute(load_robot(name), FISParams(n_nodes=12))
    assert np.all(T.volume[FORWARD, :, -1] > 0)
    assert np.all(np.isfinite(T.mixed))
    assert T.legs == ("LF", "RF", "LH", "RH")


def test_friction_off_sets_contain_friction_sets(go1) -> None:  # type: ignore[no-untyped-def]
    a = precompute(go1, FISParams(n_nodes=8))
    b = precompute(go1, FISParams(n_nodes=8, friction=False))
    assert np.all(b.volume >= a.volume - 1e-6)


def test_sweep_limit_sets_the_tables_range_and_is_kept_in_the_file(go1, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from fistool.fis.io import load_tables, save_tables

    T = precompute(go1, FISParams(n_nodes=10, sweep_limit_frac=0.8))
    cap = 0.8 * go1.hip_height_m
    assert np.allclose(T.x[:, 0], -cap) and np.allclose(T.x[:, -1], cap)
    # The ratio-0.9 touchdown and the U = 0.15 lift-off straddle the hip in the capped sweep.
    x_td = touchdown_position(T, "LF", 0.9, "forward")
    A = T.volume[0, T.leg_index("LF")]
    x_lo = np.interp(0.15 * np.interp(x_td, T.x[0], A), A, T.x[0])
    assert x_td > 0 > x_lo and abs(x_td + x_lo) < 0.2 * (x_td - x_lo)
    path = save_tables(T, tmp_path / "t.npz")
    assert load_tables(path).params.sweep_limit_frac == 0.8
    with pytest.raises(ParameterError):
        FISParams(sweep_limit_frac=0.0)


def test_support_sum_equals_the_array_support(go1_tables) -> None:  # type: ignore[no-untyped-def]
    """The per-tick scalar path against the array path, with signed weights (FIS x_a -> x_b)."""
    q = FISQuery(go1_tables)
    x0, x1 = go1_tables.x[0, 0], go1_tables.x[0, -1]
    legs = np.array([0, 1, 3])
    xa = rng.uniform(x0, x1, 3)
    xb = xa - 0.05
    w = rng.uniform(0.01, 0.2, 3)
    d = np.zeros(3, dtype=np.int64)
    got = q.support_sum(
        [(int(l), float(a), float(k)) for l, a, k in zip(legs, xa, w, strict=True)]
        + [(int(l), float(b), -float(k)) for l, b, k in zip(legs, xb, w, strict=True)],
        0,
    )
    want = q.support(legs, xa, d, w) - q.support(legs, xb, d, w)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
