"""The utility scheduler's decision layers on hand-built situations (no simulator)."""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import pytest

from fistool.control.gait import GaitContext, LegStatus
from fistool.control.state import STANCE, SWING, Command, RobotState
from fistool.control.utility import (
    RULE_MARGINAL_HIGH,
    RULE_NEIGHBOUR,
    RULE_SWING,
    RULE_UTILITY_HIGH,
    RULE_WORKSPACE,
    RULE_YIELD,
    UtilityParams,
    UtilityScheduler,
    _partners,
    _support_miss,
)
from fistool.errors import ParameterError
from fistool.fis import FISParams, FISQuery, precompute
from fistool.fis.sets import BACKWARD, FORWARD
from fistool.robot import load_robot
from fistool.robot.model import restrict_leg_motion

# The layers on the 2D tables (areas): they do not depend on the measure, and the default
# model's 3D tables take seconds to build.
Params2 = functools.partial(UtilityParams, utility_dims=2)


@pytest.fixture(scope="module")
def go1():
    robot = load_robot("go1")
    tables = precompute(robot, FISParams(n_nodes=30, hip_height_m=robot.hip_height_m))
    return robot, tables


def _ctx(robot, foot_x, modes=None, v=(0.3, 0.0), t=1.0, since=None, surface=(0.0, 0.0)):
    """Feet at ``foot_x`` (relative to hips, m) under a level base at the origin."""
    hips = np.array([leg.hip_base for leg in robot.legs])
    feet = hips.copy()
    feet[:, 0] += foot_x
    feet[:, 1] += [leg.foot_offset_y for leg in robot.legs]
    feet[:, 2] = 0.0
    kin = SimpleNamespace(
        R_list=np.eye(3).tolist(),
        R=np.eye(3),
        foot_pos=feet,
        foot_vel=np.tile([*surface, 0.0], (len(feet), 1)),  # stance feet ride the surface
        hip_pos=hips,
        com=np.zeros(3),
        robot=robot,
    )
    state = RobotState(
        t,
        np.zeros(3),
        np.array([1.0, 0, 0, 0]),
        np.array([v[0], v[1], 0.0]),
        np.zeros(3),
        np.zeros(12),
        np.zeros(12),
        np.ones(4, bool),
    )
    modes = modes or [STANCE] * 4
    since = since or [0.0] * 4
    legs = [
        LegStatus(mode=m, since_s=s, liftoff_pos=feet[k].copy())
        for k, (m, s) in enumerate(zip(modes, since, strict=True))
    ]
    return GaitContext(
        state,
        kin,
        Command(),
        legs,
        np.zeros(3),
        np.array([*surface, 0.0]),
        0.25,
        0.3,
        robot.hip_height_m,
    )


def _settle(sched, ctx_fn, n=200):
    """Run the speed filter to steady state on a fixed situation."""
    out = []
    for i in range(n):
        ctx = ctx_fn(i * 0.002)
        out = sched.liftoffs(ctx)
    return out, ctx


def test_standing_still_never_steps(go1):
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    out, _ = _settle(s, lambda t: _ctx(robot, np.zeros(4), v=(0.0, 0.0), t=t))
    assert out == [] and all(u == pytest.approx(1.0) for u in s.U)


def test_the_next_support_is_the_stance_less_the_most_spent_leg_and_its_partners(go1):
    """What the controller sways towards (``next_support``): nothing while every leg is fresh;
    with LF spent and its diagonal partner landed with it, the other diagonal; with LF's
    partner landed apart, the three legs but LF."""
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    ctx = _settle(s, lambda t: _ctx(robot, np.zeros(4), v=(0.0, 0.0), t=t))[1]
    assert s.next_support(ctx) is None  # standing: U = 1
    names = robot.leg_names
    for since, left in (([0.0, 0.4, 0.4, 0.0], {"RF", "LH"}), ([0.0, 0.4, 0.4, 0.3], None)):
        s = UtilityScheduler(robot, tables, Params2(), 0.25)
        s._since[:] = since
        s.td_x[:] = s.td_nominal[FORWARD][0]
        x = np.array([-0.15, -0.05, -0.05, -0.12])  # LF the most spent
        # One tick of decisions (not settled: the legs would lift), then the support.
        ctx = _ctx(robot, x, t=1.0, since=since)
        s.liftoffs(ctx)
        nxt = s.next_support(ctx)
        assert np.argmin(s.U) == names.index("LF")
        want = left if left is not None else {"RF", "LH", "RH"}
        assert {names[k] for k in np.flatnonzero(nxt)} == want


def test_low_utility_lifts_a_diagonal_pair_never_neighbours(go1):
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    td = s.td_nominal[FORWARD][0]
    s._since[:] = 0.0  # touchdowns already seen at the nominal position
    s.td_x[:] = td
    out, ctx = _settle(s, lambda t: _ctx(robot, np.full(4, -0.2), t=t))
    assert all(u < 0.15 for u in s.U)
    lifted = {robot.leg_names[k] for k in out}
    assert lifted in ({"LF", "RH"}, {"RF", "LH"})  # two legs, not neighbours
    blocked = [k for k in range(4) if k not in out]
    assert all(s.rule[k] == RULE_NEIGHBOUR for k in blocked)


def test_high_utility_and_marginal_utility_keep_legs_in_stance(go1):
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(marginal_utility_threshold=0.7), 0.25)
    td = s.td_nominal[FORWARD][0]
    s._since[:] = 0.0
    s.td_x[:] = td
    _settle(s, lambda t: _ctx(robot, np.full(4, 0.1), t=t))
    assert all(r == RULE_UTILITY_HIGH for r in s.rule)
    # Two diagonal legs in stance, both spent: each is still needed (U* ~ 0.75 > 0.7).
    modes = [STANCE, SWING, SWING, STANCE]
    out, _ = _settle(s, lambda t: _ctx(robot, np.full(4, -0.2), modes=modes, t=t))
    assert out == [] and s.rule[0] == RULE_MARGINAL_HIGH and s.Us[0] > 0.7


def test_workspace_limit_plants_neighbours_past_mid_swing(go1):
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    s._since[:] = 0.0
    s.td_x[:] = 0.1
    x = np.array([s.x_min[0] + 0.005, 0.0, 0.0, 0.0])  # LF at its rear limit
    modes = [STANCE, SWING, SWING, STANCE]  # its neighbour RF swings (LH too)
    since = [0.0, 0.85, 0.95, 0.0]  # RF is at phase 0.6 at t = 1.0, LH at 0.2
    out, ctx = _settle(s, lambda t: _ctx(robot, x, modes=modes, t=1.0, since=since), n=5)
    assert s.plants(ctx) == (1,)  # RF plants; LH, which just lifted, finishes its swing
    assert 0 not in out
    # A capture step is never planted: the push that drags LF to its limit is what RF's
    # swing is catching (anymal_c standing, pushed at 45 deg: the catching foot was put down
    # mid-air and the body rolled over).
    s._caught[1] = True
    out, ctx = _settle(s, lambda t: _ctx(robot, x, modes=modes, t=1.0, since=since), n=5)
    assert s.plants(ctx) == () and 0 not in out


def test_a_stance_foot_not_yet_on_the_ground_is_no_support(go1):
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    td = s.td_nominal[FORWARD][0]
    s._since[:] = 0.0
    s.td_x[:] = td

    def ctx(t, landed):
        c = _ctx(robot, np.full(4, -0.2), t=t)
        c.legs[1].landed = landed  # RF's swing ran out of time without contact
        return c

    out, _ = _settle(s, lambda t: ctx(t, True))
    assert sorted(out) in ([0, 3], [1, 2])
    out, _ = _settle(s, lambda t: ctx(t, False))
    # RF counts as swinging: its neighbours LF and RH stay down, its diagonal partner LH lifts.
    assert out == [2]
    assert s.rule[0] == RULE_NEIGHBOUR and 3 not in out and np.isnan(s.U[1])


def test_the_capture_point_step_never_crosses_the_legs(go1):
    robot, tables = go1
    p = Params2(recovery=False, lateral_step_in_frac=0.5, lateral_step_out_frac=1.0)
    s = UtilityScheduler(robot, tables, p, 0.25)
    modes = [SWING, STANCE, STANCE, SWING]
    hip_y = [leg.hip_base[1] for leg in robot.legs]
    for vy, k, limit in ((-3.0, 0, -0.5), (3.0, 0, 1.0), (3.0, 3, -0.5), (-3.0, 3, 1.0)):
        # A large sideways velocity toward (or away from) leg k's side of the body.
        _settle(s, lambda t, vy=vy: _ctx(robot, np.zeros(4), v=(0.3, vy), modes=modes, t=t))
        c = _ctx(robot, np.zeros(4), v=(0.3, vy), modes=modes, since=[1.0] * 4, t=1.25)
        c.state.base_lin_vel[:] = [0.3, vy, 0.0]
        y = s.touchdown_target(c, k)[1]  # at the swing's end: no hip travel to add
        off = robot.legs[k].foot_offset_y
        side = np.sign(hip_y[k] + off)
        step = side * (y - hip_y[k] - off)
        assert step == pytest.approx(limit * s.half_width, abs=1e-9)
    # Inward, the foot stays on its own side of the centre line.
    lateral = [abs(h + leg.foot_offset_y) for h, leg in zip(hip_y, robot.legs, strict=True)]
    assert 0.5 * s.half_width < min(lateral)


def test_touchdown_follows_the_ratio_and_the_direction(go1):
    robot, tables = go1
    pure = Params2(recovery=False, sagittal_feedback_gain=0.0)  # the paper's pure rule
    s = UtilityScheduler(robot, tables, pure, 0.25)
    _settle(s, lambda t: _ctx(robot, np.zeros(4), v=(0.4, 0.0), t=t))
    ctx = _ctx(
        robot,
        np.zeros(4),
        v=(0.4, 0.0),
        modes=[SWING, STANCE, STANCE, SWING],
        since=[1.0] * 4,
        t=1.25,
    )
    tgt = s.touchdown_target(ctx, 0)
    hip = ctx.kin.hip_pos[0]
    assert tgt[0] - hip[0] == pytest.approx(s.td_nominal[FORWARD][0], abs=1e-9)
    assert s.td_nominal[FORWARD][0] > 0 > s.td_nominal[BACKWARD][0]
    # Moving backward over the feet: the backward-movement FIS places the foot behind.
    s2 = UtilityScheduler(robot, tables, pure, 0.25)
    _settle(s2, lambda t: _ctx(robot, np.zeros(4), v=(-0.4, 0.0), t=t))
    assert s2.direction == BACKWARD
    ctxb = _ctx(
        robot,
        np.zeros(4),
        v=(-0.4, 0.0),
        modes=[SWING, STANCE, STANCE, SWING],
        since=[1.0] * 4,
        t=1.25,
    )
    assert s2.touchdown_target(ctxb, 0)[0] - hip[0] < 0


def test_hind_legs_take_their_own_touchdown_ratio(go1):
    """go1's four legs have the same FIS, so only the ratio separates fore and hind touchdown."""
    from fistool.fis.utility import touchdown_position

    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(touchdown_ratio_hind=0.3), 0.25)
    for k, leg in enumerate(robot.leg_names):
        r = 0.3 if leg.endswith("H") else 0.5
        for d in (FORWARD, BACKWARD):
            assert s.touchdown_ratio[d][k] == r
            assert s.td_nominal[d][k] == pytest.approx(touchdown_position(tables, leg, r, d))
    lf, lh = robot.leg_names.index("LF"), robot.leg_names.index("LH")
    assert s.td_nominal[FORWARD][lh] < s.td_nominal[FORWARD][lf]  # less braking asked: further back
    same = UtilityScheduler(robot, tables, Params2(), 0.25)
    assert same.td_nominal[FORWARD][lh] == pytest.approx(same.td_nominal[FORWARD][lf])


def test_a_leg_that_brakes_less_takes_the_ratio_scaled_by_its_reach():
    """anymal_c's knee-forward hind legs reach a brake/propel ratio of 0.68 (the fore legs
    1.47) over the half of the sweep a forward stance starts from: their setpoint is the
    paper's ratio times 0.68 / 1.47, and they land just behind the hip, not 0.21 m ahead.
    Moving backward the roles swap. Identical legs (go1) keep the ratio itself."""
    from fistool.fis.utility import (
        attainable_ratio,
        brake_propel_ratio,
        leg_touchdown_ratios,
        touchdown_position,
    )

    robot = load_robot("anymal_c")
    tables = precompute(robot, FISParams(n_nodes=30, hip_height_m=robot.hip_height_m))
    names = robot.leg_names
    for d, strong, weak in ((FORWARD, "LF", "LH"), (BACKWARD, "LH", "LF")):
        # The reach is the profile's largest finite value over the stance's starting half.
        l = tables.leg_index(weak)
        x, r = tables.x[l], brake_propel_ratio(tables, d)[l]
        half = x >= x.mean() if d == FORWARD else x <= x.mean()
        assert attainable_ratio(tables, weak, d) == pytest.approx(r[half].max())
        reach = {leg: attainable_ratio(tables, leg, d) for leg in names}
        assert reach[weak] < 1 < reach[strong]
        ratios = dict(zip(names, leg_touchdown_ratios(tables, names, 0.5, d), strict=True))
        assert ratios[strong] == 0.5
        assert ratios[weak] == pytest.approx(0.5 * reach[weak] / reach[strong])
        assert 0.2 < ratios[weak] < 0.3
        s = UtilityScheduler(robot, tables, Params2(), 0.25)
        k = names.index(weak)
        assert s.td_nominal[d][k] == pytest.approx(
            touchdown_position(tables, weak, ratios[weak], d)
        )
        assert abs(s.td_nominal[d][k]) < 0.06  # under the hip, not at 87 % of the range
        assert abs(touchdown_position(tables, weak, 0.5, d)) > 0.2
    go1 = load_robot("go1")
    t1 = precompute(go1, FISParams(n_nodes=30, hip_height_m=go1.hip_height_m))
    assert leg_touchdown_ratios(t1, go1.leg_names, 0.5) == [0.5] * 4


def test_an_injured_legs_short_sweep_does_not_set_the_healthy_legs_touchdown(go1):
    """go1's hind right leg restricted to +-0.3 rad about standing sweeps 0.16 m of the
    healthy legs' 0.58 and reaches a brake/propel ratio of 1.57 there (1.14 healthy): it is no
    reference, and the healthy legs land where they do uninjured. anymal_c's injured hind leg
    reaches less than its fore legs and is scaled by them as its healthy hind legs are."""
    from fistool.fis.utility import attainable_ratio, leg_touchdown_ratios
    from fistool.robot import restrict_leg_motion

    robot, tables = go1
    hurt = restrict_leg_motion(robot, "RH", 0.3)
    t_hurt = precompute(hurt, FISParams(n_nodes=30, hip_height_m=robot.hip_height_m))
    names = robot.leg_names
    assert attainable_ratio(t_hurt, "RH") > 1.3 * attainable_ratio(t_hurt, "LF")
    assert np.ptp(t_hurt.x[t_hurt.leg_index("RH")]) < 0.5 * np.ptp(t_hurt.x[0])
    assert leg_touchdown_ratios(t_hurt, names, 0.5) == [0.5] * 4
    healthy = UtilityScheduler(robot, tables, Params2(), 0.25).td_nominal[FORWARD]
    injured = UtilityScheduler(hurt, t_hurt, Params2(), 0.25).td_nominal[FORWARD]
    assert injured[:3] == pytest.approx(healthy[:3], abs=1e-9)
    assert injured[3] < healthy[3] - 0.03  # the injured leg lands within its own range
    anymal = load_robot("anymal_c")
    a_hurt = restrict_leg_motion(anymal, "RH", 0.3)
    t_a = precompute(a_hurt, FISParams(n_nodes=30, hip_height_m=anymal.hip_height_m))
    reach = [attainable_ratio(t_a, leg) for leg in anymal.leg_names]
    assert reach[3] < reach[0]
    ratios = leg_touchdown_ratios(t_a, anymal.leg_names, 0.5)
    assert ratios[:2] == [0.5, 0.5]
    assert ratios[3] == pytest.approx(0.5 * reach[3] / reach[0])


def test_push_recovery_moves_the_foot_to_make_the_impulse_feasible(go1):
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    _settle(s, lambda t: _ctx(robot, np.zeros(4), v=(0.3, 0.0), t=t))
    s.td_x[:] = 0.1
    modes = [SWING, STANCE, STANCE, SWING]
    calm = _ctx(
        robot, np.array([0.0, 0.05, 0.05, 0.0]), v=(0.3, 0.0), modes=modes, since=[1.0] * 4, t=1.1
    )
    s.touchdown_target(calm, 0)
    rec = s.recovery_record(0)
    assert rec["feasible"] == 1 and rec["touchdown_x_m"] == pytest.approx(rec["nominal_x_m"])
    # A hard forward shove: braking impulse m * 2 m/s must come from the stance legs and the new foot.
    shoved = _ctx(
        robot, np.array([0.0, 0.05, 0.05, 0.0]), v=(2.3, 0.0), modes=modes, since=[1.0] * 4, t=1.1
    )
    s.touchdown_target(shoved, 0)
    rec = s.recovery_record(0)
    assert rec["impulse_x_Ns"] == pytest.approx(-robot.mass_kg * 2.3, rel=1e-6)
    assert rec["touchdown_x_m"] != pytest.approx(rec["nominal_x_m"]) or not rec["feasible"]


def test_bad_thresholds_are_named():
    with pytest.raises(ParameterError, match="marginal_utility_threshold"):
        UtilityParams(marginal_utility_threshold=1.5)
    with pytest.raises(ParameterError, match="touchdown_ratio"):
        UtilityParams(touchdown_ratio=0.0)
    with pytest.raises(ParameterError, match="touchdown_ratio_hind"):
        UtilityParams(touchdown_ratio_hind=-1.0)
    with pytest.raises(ParameterError, match="lateral_step_in_frac"):
        UtilityParams(lateral_step_in_frac=-0.1)


def test_the_compiled_table_lookup_matches_numpy_interp():
    from fistool.control.utility import _interp

    rng = np.random.default_rng(3)
    for _ in range(50):
        xp = np.cumsum(rng.uniform(0.0, 1.0, 30))  # increasing, with some flat steps below
        xp[5] = xp[4]
        fp = rng.normal(size=30)
        for x in rng.uniform(xp[0] - 1, xp[-1] + 1, 20):
            assert _interp(x, xp, fp, False) == pytest.approx(np.interp(x, xp, fp))
            # Reversed tables: a decreasing profile looked up backward, as for backward motion.
            xr, fr = xp[::-1].copy(), fp[::-1].copy()
            assert _interp(x, xr, fr, True) == pytest.approx(np.interp(x, xp, fp))


def test_the_compiled_kernels_decide_as_their_python_source(go1, monkeypatch):
    """numba compiles the same source; its typing must not change a decision (integer vs float
    arithmetic, NaN comparisons): run random ticks through both and compare everything."""
    import fistool.control.utility.scheduler as ut

    robot, tables = go1
    rng = np.random.default_rng(7)
    ticks = []
    for i in range(300):
        modes = [SWING if rng.random() < 0.3 else STANCE for _ in range(4)]
        ticks.append(
            (
                rng.uniform(-0.25, 0.25, 4),
                modes,
                (rng.uniform(-0.6, 0.8), rng.uniform(-0.4, 0.4)),
                1.0 + 0.002 * i,
                [1.0 + 0.2 * (i // 100)] * 4,
            )
        )

    def run():
        s = UtilityScheduler(robot, tables, Params2(), 0.25)
        out = []
        for x, modes, v, t, since in ticks:
            c = _ctx(robot, x, modes=modes, v=v, t=t, since=since)
            lifted = s.liftoffs(c)
            targets = [s.touchdown_target(c, k) for k in range(4) if c.legs[k].mode == SWING]
            out.append((lifted, s.plants(c), s.rule.copy(), s.U.copy(), s.Us.copy(), targets))
        return out

    compiled = run()
    # The kernels in Python, on the same arrays (the fields of the scheduler's KernelData).
    from fistool.control.utility.onset import _liftoffs_tick
    from fistool.control.utility.structs import kernel_args
    from fistool.control.utility.touchdown import _touchdown_tick

    for name, kernel in (("liftoffs_tick", _liftoffs_tick), ("touchdown_tick", _touchdown_tick)):
        monkeypatch.setattr(
            ut, name, lambda d, *tick, k=kernel: k.py_func(*kernel_args(d, k), *tick)
        )
    python = run()
    assert sum(len(a[0]) for a in compiled) > 20  # lift-offs were decided, not only holds
    for a, b in zip(compiled, python, strict=True):
        assert a[0] == b[0] and a[1] == b[1] and (a[2] == b[2]).all()
        np.testing.assert_allclose(a[3], b[3], atol=1e-12)
        np.testing.assert_allclose(a[4], b[4], atol=1e-12)
        for ta, tb in zip(a[5], b[5], strict=True):
            np.testing.assert_allclose(ta, tb, atol=1e-12)


def test_a_threshold_above_the_robots_u_star_band_is_reported(go1):
    # go1's legs are identical: with three legs down a leg at U = 0.15 has U* of at most
    # 1 - (2/3)^2 = 0.556 while the other two are not past U_bar, so U*_bar 0.7 holds it there
    # only when they are, and the user is told.
    robot, tables = go1
    high = UtilityScheduler(robot, tables, Params2(marginal_utility_threshold=0.7), 0.25)
    assert len(high.notes) == 1 and "0.56" in high.notes[0] and "go1" in high.notes[0]
    low = UtilityScheduler(robot, tables, Params2(marginal_utility_threshold=0.5), 0.25)
    assert low.notes == []


@pytest.fixture(scope="module")
def go1_3d(go1):  # type: ignore[no-untyped-def]
    robot, _ = go1
    return precompute(robot, FISParams(n_nodes=16, hip_height_m=robot.hip_height_m, dims=3))


def _layer_2_case(go1, go1_3d, threshold, others_spent, dims, gain=0.0):  # type: ignore[no-untyped-def]
    """RF swings; its neighbours LF and RH stand; LH, the diagonal, is spent (U = 0.12), and
    LF and RH are spent too or fresh (just landed): the scheduler after it settled."""
    from fistool.fis.threshold import utility_position

    robot, tables = go1
    modes = [STANCE, SWING, STANCE, STANCE]  # LF, RF, LH, RH
    lh = robot.leg_names.index("LH")
    p = UtilityParams(marginal_utility_threshold=threshold, utility_dims=dims, attitude_gain=gain)
    s = UtilityScheduler(robot, tables, p, 0.25, go1_3d if dims == 3 else None)
    td = float(s.td_nominal[FORWARD][0])
    s._since[:] = 0.0
    s.td_x[:] = td
    q = FISQuery(s.utility_tables)
    spent = utility_position(q, 0, td, 0.12, FORWARD)  # U = 0.12 < U_bar
    x = np.full(4, spent if others_spent else td)
    x[lh] = spent
    _settle(s, lambda t: _ctx(robot, x, modes=modes, t=t))
    return s


def test_3d_volumes_put_the_papers_thresholds_where_layer_2_decides(go1, go1_3d):  # type: ignore[no-untyped-def]
    """Sec. IV-A: a lower U*_bar lets a leg swing only while the other legs contribute much of
    the FIS (:func:`_layer_2_case`, the paper's rule alone).

    With volumes, U*_bar 0.6 holds LH while LF and RH are spent too and releases it while they
    are fresh, and 0.8 releases it either way; with areas the same legs' U* stays below 0.6.
    (Under the attitude term the trailing support lifts LH anyway: the next test.)"""
    lh = go1[0].leg_names.index("LH")

    def decide(threshold: float, others_spent: bool, dims: int) -> UtilityScheduler:
        return _layer_2_case(go1, go1_3d, threshold, others_spent, dims)

    held = decide(0.6, True, 3)
    assert held.U[lh] == pytest.approx(0.12, abs=0.01)
    assert held.rule[lh] == RULE_MARGINAL_HIGH and 0.6 < held.Us[lh] < 0.8
    assert decide(0.6, False, 3).rule[lh] == RULE_SWING  # neighbours fresh: U* ~ 0.5
    assert decide(0.8, True, 3).rule[lh] == RULE_SWING
    flat = decide(0.6, True, 2)
    assert flat.rule[lh] == RULE_SWING and flat.Us[lh] < 0.6


def test_layer_2_does_not_hold_a_leg_the_attitude_term_lifts_sooner(go1, go1_3d):  # type: ignore[no-untyped-def]
    """The situation layer 2 decides above (U*_bar 0.6, every stance leg spent, feet behind
    their hips): the support LH would leave trails the CoM, so the attitude term raises its
    U_bar, and waiting for U* would only let the body run on past that support."""
    lh = go1[0].leg_names.index("LH")
    paper = _layer_2_case(go1, go1_3d, 0.6, True, 3)
    att = _layer_2_case(go1, go1_3d, 0.6, True, 3, gain=1.0)
    assert paper.rule[lh] == RULE_MARGINAL_HIGH
    assert att.miss[lh] > 0 and att.u_bar_k[lh] > 0.15
    assert att.Us[lh] == pytest.approx(paper.Us[lh]) and att.Us[lh] > 0.6
    assert att.rule[lh] == RULE_SWING


def test_3d_utilities_need_their_tables(go1, go1_3d):  # type: ignore[no-untyped-def]
    robot, tables = go1
    with pytest.raises(ParameterError, match="utility_tables"):
        UtilityScheduler(robot, tables, UtilityParams(utility_dims=3), 0.25)
    with pytest.raises(ParameterError, match="utility_tables"):
        UtilityScheduler(robot, tables, UtilityParams(utility_dims=2), 0.25, go1_3d)
    with pytest.raises(ParameterError, match="utility_dims"):
        UtilityParams(utility_dims=4)


def _miss(feet, k=None, since=None, heading=0.0, shift=0.0, together=0.05):
    """``_support_miss`` for feet given in the heading frame (rotated by ``heading`` into the
    world), leg ``k`` lifting (none of them without ``k``), no neighbours."""
    n = len(feet)
    since = np.array(since if since is not None else range(n), dtype=float)
    partner = _partners(since, np.full((n, 1), -1), together)
    partner = partner[k] if k is not None else np.zeros(n, dtype=bool)
    feet = np.array([[x, y, 0.0] for x, y in feet])
    c, s = np.cos(heading), np.sin(heading)
    R = np.array([[c, -s], [s, c]])
    feet[:, :2] = feet[:, :2] @ R.T
    return _support_miss(partner, np.ones(n, dtype=bool), feet, np.zeros(3), c, s, shift)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.0])
def test_support_miss_of_a_diagonal_pair_is_where_its_line_crosses_the_heading(heading):
    # LF and RH 0.2 m fore/aft, 0.1 m to the side: the line passes through the CoM.
    pair = [(0.2, 0.1), (-0.2, -0.1)]
    assert _miss(pair, heading=heading) == pytest.approx(0.0, abs=1e-12)
    # Both feet 0.05 m back: the support trails the CoM by 0.05 m (lift sooner: > 0) ...
    assert _miss([(0.15, 0.1), (-0.25, -0.1)], heading=heading) == pytest.approx(0.05)
    # ... and as much by the feet moving 0.05 m back until mid-swing.
    assert _miss(pair, heading=heading, shift=0.05) == pytest.approx(0.05)
    # Feet ahead: the support leads (wait: < 0); skewed pair: its crossing, not its centroid.
    assert _miss([(0.3, 0.1), (-0.1, -0.1)], heading=heading) == pytest.approx(-0.1)
    assert _miss([(0.3, 0.1), (-0.2, -0.3)], heading=heading) == pytest.approx(
        -(0.3 - 0.5 * 0.1 / 0.4)
    )


def test_support_miss_zero_when_the_support_holds_the_com_or_timing_cannot_help():
    # A triangle around the CoM; the same triangle 0.3 m back misses it by its front edge.
    tri = [(0.2, 0.1), (-0.2, 0.1), (0.0, -0.2)]
    assert _miss(tri) == 0.0
    back = [(x - 0.3, y) for x, y in tri]
    # The heading line crosses the edges from (-0.1, 0.1) and (-0.5, 0.1) to (-0.3, -0.2):
    # at s = -0.1 - 0.2 * 0.1 / 0.3 and at -0.5 + 0.2 * 0.1 / 0.3; the nearer is the front one.
    assert _miss(back) == pytest.approx(0.1 + 0.2 / 3)
    # Both feet on one side (a pace's support): no fore-aft timing brings it under the CoM.
    assert _miss([(0.2, 0.1), (-0.2, 0.1)]) == 0.0
    assert _miss([(0.2, 0.1)]) == 0.0


def test_support_miss_leaves_out_the_leg_and_the_legs_that_landed_with_it():
    # Four feet of a trot; LF (k = 0) and RH (3) landed together at t = 0, RF and LH at 0.3 s.
    feet = [(0.1, 0.1), (0.1, -0.1), (-0.3, 0.1), (-0.3, -0.1)]
    since = [0.0, 0.3, 0.3, 0.0]
    # Left are RF (0.1, -0.1) and LH (-0.3, 0.1): their line crosses the heading at s = -0.1.
    assert _miss(feet, k=0, since=since) == pytest.approx(0.1)
    # With all four counted as one landing, nothing is left to miss the CoM.
    assert _miss(feet, k=0, since=[0.0] * 4) == 0.0


def _trot(robot, s, lf_rh_x, rf_lh_x):
    """A trot with four feet down: LF and RH landed at t = 0 (the nominal touchdown) and are
    now at ``lf_rh_x`` relative to their hips, RF and LH landed at t = 0.4 s, now at
    ``rf_lh_x``; the body at 0.3 m/s."""
    since = [0.0, 0.4, 0.4, 0.0]
    s._since[:] = since
    s.td_x[:] = s.td_nominal[FORWARD][0]
    x = np.array([lf_rh_x, rf_lh_x, rf_lh_x, lf_rh_x])
    return _settle(s, lambda t: _ctx(robot, x, t=1.0 + t, since=since))[0]


def _x_at_utility(tables, leg, td_x, u):
    """Foot x where a stance from ``td_x`` has utility ``u`` (eq. 7, forward), by numpy."""
    l = tables.leg_index(leg)
    V, xn = tables.volume[FORWARD, l], tables.x[l]
    return float(np.interp(u * np.interp(td_x, xn, V), V, xn))


@pytest.mark.parametrize(
    "swing_s, t_left_s, scale", [(0.25, 1.0, 1.0), (0.25, 0.2, 0.8), (0.4, 0.2, 0.65)]
)
def test_a_swing_lasts_no_longer_than_the_support_it_leaves_can_carry(
    go1, swing_s, t_left_s, scale
):
    # LF and RH are spent and lift; RF and LH, left in stance, reach U_bar (where they would
    # lift) t_left_s from now at 0.3 m/s: the swing lasts that long, a whole swing at most and
    # capture_swing_frac (0.65) at least. No capture step here (layer 0 has its own 0.65).
    robot, tables = go1
    td = float(UtilityScheduler(robot, tables, Params2(), swing_s).td_nominal[FORWARD][1])
    x_left = min(_x_at_utility(tables, "RF", td, 0.15) + 0.3 * t_left_s, td)
    for on, expect in ((True, scale), (False, 1.0)):
        p = Params2(attitude_gain=0.0, swing_within_support=on)
        s = UtilityScheduler(robot, tables, p, swing_s)
        assert sorted(_trot(robot, s, -0.2, x_left)) == [0, 3]
        assert not s._caught.any()
        assert s.swing_scale.tolist() == pytest.approx([expect, 1.0, 1.0, expect], abs=0.01)


def test_a_swing_from_a_support_that_has_just_landed_is_whole(go1):
    # A trot's exchange: RF and LH have just landed, and reach U_bar in about half of this
    # 0.4 s swing (0.21 s at 0.3 m/s): LF and RH swing whole all the same.
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(attitude_gain=0.0), 0.4)
    td = float(s.td_nominal[FORWARD][1])
    s.td_x[:] = td
    x = np.array([-0.2, -0.07, -0.07, -0.2])
    since = [0.0, 0.95, 0.95, 0.0]
    s._since[:] = since
    # 0.1 s of ticks: RF and LH stay within half a swing (0.2 s) of their touchdown.
    out = _settle(s, lambda t: _ctx(robot, x, t=1.0 + t, since=since), n=50)[0]
    assert sorted(out) == [0, 3]
    assert not s._caught.any()
    assert s.swing_scale.tolist() == [1.0] * 4


def _ctx_at(robot, x, since, t):
    return _ctx(robot, x, v=(0.4, 0.0), t=1.0 + t, since=since)


def test_a_swing_ends_before_an_injured_support_leg_runs_out_of_workspace(go1):
    # Fig. 8's injured leg: go1's RH restricted to +-0.2 rad sweeps -0.056..0.048 m, its layer-4
    # limit 0.008 m inside that. RF and LH are spent and lift while RH has just landed at 0.032 m
    # and LF stands mid-stance, at 0.4 m/s: RH reaches its limit in (0.032 + 0.048) / 0.4 =
    # 0.2 s, and layer 4 would then plant RF and LH wherever they are (go1 landed them behind
    # its hips, the CoM ahead of the diagonal left, and pitched 4x the clocked trot). The swing
    # lasts 0.2 s of its 0.25 s, though RH's support is fresh. The healthy robot swings whole.
    healthy, _ = go1
    injured = restrict_leg_motion(healthy, "RH", 0.2)
    tables_i = precompute(injured, FISParams(n_nodes=30, hip_height_m=injured.hip_height_m))
    l = tables_i.leg_index("RH")
    lim = float(tables_i.x[l, 0]) + 0.08 * float(tables_i.x[l, -1] - tables_i.x[l, 0])
    x = np.array([0.0, -0.2, -0.2, lim + 0.08])
    since = [0.0, 0.4, 0.4, 0.98]
    for robot, tables, expect in ((injured, tables_i, 0.8), (healthy, go1[1], 1.0)):
        s = UtilityScheduler(robot, tables, Params2(attitude_gain=0.0), 0.25)
        s._since[:] = since
        s.td_x[:] = s.td_nominal[FORWARD][1]
        ctx_fn = functools.partial(_ctx_at, robot, x, since)
        out = _settle(s, ctx_fn, n=50)[0]
        assert sorted(out) == [1, 2]
        assert s.swing_scale.tolist() == pytest.approx([1.0, expect, expect, 1.0], abs=0.01)


def test_a_swing_from_a_support_at_rest_is_whole(go1):
    # Feet that do not move under their hips (standing) carry any swing.
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(attitude_gain=0.0), 0.25)
    s._since[:] = [0.0, 0.4, 0.4, 0.0]
    s.td_x[:] = s.td_nominal[FORWARD][0]
    x = np.array([-0.2, -0.05, -0.05, -0.2])
    ctx_fn = lambda t: _ctx(robot, x, v=(0.0, 0.0), t=1.0 + t, since=[0.0, 0.4, 0.4, 0.0])  # noqa: E731
    assert sorted(_settle(s, ctx_fn)[0]) == [0, 3]
    assert s.swing_scale.tolist() == [1.0] * 4


def test_attitude_term_lifts_sooner_when_the_support_left_would_trail(go1):
    robot, tables = go1
    paper = UtilityScheduler(robot, tables, Params2(attitude_gain=0.0), 0.25)
    att = UtilityScheduler(robot, tables, Params2(), 0.25)
    assert _trot(robot, paper, -0.1, -0.03) == []
    assert paper.U[0] > 0.15 and paper.rule[0] == RULE_UTILITY_HIGH
    # RF and LH, left in stance, would trail the CoM at mid-swing by 0.03 m + 0.3 m/s x
    # 0.125 s: LF's U_bar rises past its U, and the diagonal pair lifts now.
    assert sorted(_trot(robot, att, -0.1, -0.03)) == [0, 3]
    assert att.miss[0] == pytest.approx(0.03 + 0.3 * 0.125, abs=2e-3)
    assert att.u_bar_k[0] > att.U[0] == pytest.approx(paper.U[0])


def test_attitude_term_waits_when_the_support_left_would_lead(go1):
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    td = s.td_nominal[FORWARD][0]
    # LF and RH spent (U < U_bar), RF and LH just landed 0.12 m ahead of their hips.
    s._since[:] = [0.0, 0.4, 0.4, 0.0]
    s.td_x[:] = td
    x = np.array([-0.2, 0.12, 0.12, -0.2])
    _settle(s, lambda t: _ctx(robot, x, t=1.0 + t, since=[0.0, 0.4, 0.4, 0.0]))
    assert s.U[0] < 0.15 and s.miss[0] < 0 and s.u_bar_k[0] < s.U[0]
    assert s.rule[0] == RULE_UTILITY_HIGH


def test_when_layer_2_holds_every_spent_leg_the_least_needed_lifts(go1):
    robot, tables = go1
    # U*_bar 0.3 is below the U* of each of four legs in a square stance (1 - (3/4)^2 with
    # areas): the paper's layer 2 would hold all four, and nothing would lift until layer 4.
    # The paper's layer 2 alone (under the attitude term these spent feet, behind the CoM,
    # would lift by it).
    p = Params2(marginal_utility_threshold=0.3, attitude_gain=0.0)
    s = UtilityScheduler(robot, tables, p, 0.25)
    s._since[:] = 0.0
    s.td_x[:] = s.td_nominal[FORWARD][0]
    x = np.array([-0.2, -0.2, -0.2, -0.19])  # all spent; RH a little fresher
    out, _ = _settle(s, lambda t: _ctx(robot, x, t=t), n=5)
    assert len(out) == 1 and all(u < 0.15 for u in s.U) and all(us > 0.3 for us in s.Us)
    (k,) = out
    assert s.rule[k] == RULE_YIELD and s.Us[k] == min(s.Us)
    assert all(s.rule[j] == RULE_MARGINAL_HIGH for j in range(4) if j != k)
    # With a leg in swing (lifted a while ago), layer 2 keeps holding (that swing is what it
    # waits for).
    modes = [STANCE] * 4
    modes[k] = SWING
    s2 = UtilityScheduler(robot, tables, p, 0.25)
    s2._since[:] = 0.0
    s2.td_x[:] = s2.td_nominal[FORWARD][0]
    out, _ = _settle(s2, lambda t: _ctx(robot, x, modes=modes, t=1.0 + t), n=5)
    assert out == [] and RULE_YIELD not in s2.rule


@pytest.mark.parametrize("gain", [0.0, 1.0])
def test_under_the_attitude_term_a_diagonal_partner_lifts_with_its_leg(go1, gain):
    robot, tables = go1
    # Four spent feet that landed together. With U*_bar 0.5 (areas) LF may lift (U* of one of
    # four equal legs: 1 - (3/4)^2 = 0.44), and once it swings RH's U* is 1 - (2/3)^2 = 0.56.
    s = UtilityScheduler(
        robot, tables, Params2(marginal_utility_threshold=0.5, attitude_gain=gain), 0.25
    )
    s._since[:] = 0.0
    s.td_x[:] = s.td_nominal[FORWARD][0]
    out, _ = _settle(s, lambda t: _ctx(robot, np.full(4, -0.2), t=t), n=3)
    if gain == 0.0:
        # The paper's layer 2 judges RH alone, without LF, and holds it: the pair splits.
        assert out == [0] and s.rule[3] == RULE_MARGINAL_HIGH and s.Us[3] > 0.5
    else:
        assert sorted(out) == [0, 3] and s.rule[3] == RULE_SWING
    assert s.rule[1] == s.rule[2] == RULE_MARGINAL_HIGH  # LF's neighbours: needed now


def test_partners_form_a_support_no_two_of_which_neighbour() -> None:
    # From a square stance every leg landed together: a hexapod's leg takes its tripod, not
    # every leg it does not neighbour (L1 does not neighbour R3, but R3 neighbours L3).
    from fistool.control.utility.onset import _partners

    names = ["L1", "L2", "L3", "R1", "R2", "R3"]
    nbrs = {"L1": "L2 R1", "L2": "L1 L3 R2", "L3": "L2 R3", "R1": "R2 L1", "R2": "R1 R3 L2"}
    nbrs["R3"] = "R2 L3"
    nb = np.full((6, 3), -1, dtype=np.int64)
    for k, leg in enumerate(names):
        for i, m in enumerate(nbrs[leg].split()):
            nb[k, i] = names.index(m)
    for since in (np.zeros(6), np.array([0.0, 0.3, 0.0, 0.3, 0.0, 0.3])):
        P = _partners(since, nb, 0.075)
        got = {tuple(n for j, n in enumerate(names) if P[k, j]) for k in range(6)}
        assert got == {("L1", "L3", "R2"), ("L2", "R1", "R3")}
    # A leg landed late is no partner; a quadruped's diagonal is its only one.
    P = _partners(np.array([0.0, 0.0, 0.0, 0.0, 0.2, 0.0]), nb, 0.075)
    assert [n for j, n in enumerate(names) if P[0, j]] == ["L1", "L3"]
    quad = np.array([[1, 2], [0, 3], [0, 3], [1, 2]], dtype=np.int64)
    assert _partners(np.zeros(4), quad, 0.075).astype(int).tolist() == [
        [1, 0, 0, 1],
        [0, 1, 1, 0],
        [0, 1, 1, 0],
        [1, 0, 0, 1],
    ]


def test_the_kernels_take_their_argument_groups_in_the_groups_order() -> None:
    # The scheduler calls kernel(*tables, *legs, params, state, *decisions, ...): a kernel
    # whose parameters drifted from its groups' fields would read one array as another.
    import inspect

    from fistool.control.utility.onset import _liftoffs_tick
    from fistool.control.utility.structs import (
        Decisions,
        LegGeometry,
        SweepTables,
        Tick,
        UtilityTables,
    )
    from fistool.control.utility.touchdown import _touchdown_tick

    def params(kernel):
        return list(inspect.signature(kernel.py_func).parameters)

    shared = [*LegGeometry._fields, "prm", "state", *Decisions._fields]
    assert params(_liftoffs_tick) == [*UtilityTables._fields, *shared, *Tick._fields, "out"]
    assert params(_touchdown_tick)[: len(SweepTables._fields) + len(shared)] == [
        *SweepTables._fields,
        *shared,
    ]


def test_kernel_data_hands_each_group_back_in_its_order(go1) -> None:
    # The wrappers pass a KernelData's groups on with *group(d): each must give its NamedTuple's
    # fields in order, the very arrays the scheduler holds.
    from fistool.control.utility.structs import (
        decisions,
        leg_geometry,
        sweep_tables,
        utility_tables,
    )

    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    for get, group in (
        (utility_tables, s._ut),
        (sweep_tables, s._sw),
        (leg_geometry, s._legs),
        (decisions, s._dec),
    ):
        got = get(s._kd)
        assert len(got) == len(group)
        for name, a, b in zip(type(group)._fields, got, group, strict=True):
            if isinstance(b, np.ndarray):
                assert np.shares_memory(a, b) and a.shape == b.shape, name
            else:
                assert a == b, name


def test_tick_params_name_every_field_once() -> None:
    from fistool.control.utility.structs import TICK_PARAMS, tick_params

    values = {k: 0.0 for k in TICK_PARAMS.names}
    assert tick_params(**values).shape == (1,)
    with pytest.raises(TypeError, match="missing \\['u_bar'\\]"):
        tick_params(**{k: v for k, v in values.items() if k != "u_bar"})
    with pytest.raises(TypeError, match="unknown \\['u_barr'\\]"):
        tick_params(**values, u_barr=0.1)


def test_the_targets_of_all_swinging_legs_at_once_equal_each_legs_own(go1):
    # The controller asks for every swing's target in one call (touchdown_targets); it must
    # give what touchdown_target gives leg by leg, and leave stance and planted legs alone.
    robot, tables = go1
    s = UtilityScheduler(robot, tables, Params2(), 0.25)
    modes = [SWING, STANCE, SWING, SWING]
    since = [0.9, 0.0, 0.95, 0.97]

    def ctx(t):
        c = _ctx(robot, np.full(4, -0.1), v=(0.4, 0.15), modes=modes, t=t, since=since)
        c.legs[3].plant = True
        return c

    _, c = _settle(s, ctx, n=20)
    own = {k: s.touchdown_target(c, k) for k in (0, 2)}
    assert not np.allclose(own[0], own[2])  # two different swings
    out = np.full((4, 3), np.nan)
    s.touchdown_targets(c, out)
    for k, target in own.items():
        np.testing.assert_array_equal(out[k], target)
    assert np.isnan(out[[1, 3]]).all()


def test_a_push_ends_the_swings_under_way_at_the_capture_swing():
    # A capture point beyond capture_hasten_frac stance half-widths ends the swings under way
    # at capture_swing_frac of a swing (at once if past it); a smaller one, a stance leg and
    # a rule switched off (0) change nothing.
    from fistool.control.utility.onset import _hasten_swings
    from fistool.control.utility.structs import TICK_PARAMS

    par = np.zeros(1, dtype=TICK_PARAMS)
    par[0]["capture_hasten_frac"], par[0]["half_width_m"] = 1.0, 0.1
    par[0]["hip_height_m"], par[0]["swing_time_s"], par[0]["capture_swing_frac"] = 0.25, 0.2, 0.65
    omega = np.sqrt(9.81 / 0.25)
    swing = np.array([True, True, False, True])
    since = np.array([0.95, 0.84, 0.0, 0.99])  # at t = 1: 0.25, 0.8 and 0.05 of a swing done

    def hasten(v_err: float, frac: float = 1.0) -> list[float]:
        par[0]["capture_hasten_frac"] = frac
        scale = np.array([1.0, 1.0, 1.0, 0.5])
        _hasten_swings(par[0], 1.0, abs(v_err) / omega, swing, since, scale)
        return scale.tolist()

    assert hasten(0.9 * 0.1 * omega) == [1.0, 1.0, 1.0, 0.5]  # inside: nothing moves
    # Leg 0 to the capture swing, leg 1 (past it) ends now, leg 2 stands, leg 3's is shorter.
    assert hasten(1.1 * 0.1 * omega) == pytest.approx([0.65, 0.8, 1.0, 0.5], abs=1e-12)
    assert hasten(5.0, frac=0.0) == [1.0, 1.0, 1.0, 0.5]


def _ctx_lateral(robot, dy, t, since, v=(0.0, 0.0)):
    """:func:`_ctx` standing, each foot moved ``dy[k]`` (m) across from its place."""
    ctx = _ctx(robot, np.zeros(4), v=v, t=t, since=since)
    ctx.kin.foot_pos[:, 1] += dy
    return ctx


def test_a_foot_out_to_the_side_lifts_at_its_lateral_workspace_limit(go1):
    # Standing still nothing lifts (the sweep's U stays 1), until a foot that has carried the
    # body for a swing lies more than lateral_workspace_frac stance half-widths across from
    # its place (a push left it there); not one that has just landed, nor while the body
    # still moves (its capture point beyond a tenth of a half-width), nor with the rule off.
    robot, tables = go1
    half = robot.stance_half_width_m
    dy = np.array([0.0, -0.6 * half, 0.0, 0.0])  # RF out to the right
    omega = np.sqrt(9.81 / robot.hip_height_m)

    def lifts(frac, since_rf, dy=dy, vy=0.0):
        s = UtilityScheduler(robot, tables, Params2(lateral_workspace_frac=frac), 0.25)
        since = [0.0, since_rf, 0.0, 0.0]
        ctx = lambda t: _ctx_lateral(robot, dy, 1.0 + t, since, v=(0.0, vy))  # noqa: E731
        out, _ = _settle(s, ctx, n=5)
        return out, s.rule.tolist()

    out, rule = lifts(0.5, 0.0)
    assert out == [1] and rule[1] == RULE_WORKSPACE
    assert lifts(0.5, 0.95)[0] == []  # landed 0.05 s ago: it carries the body first
    assert lifts(0.0, 0.0)[0] == []  # the rule off
    assert lifts(0.5, 0.0, dy=0.4 * dy / 0.6)[0] == []  # 0.4 half-widths: inside
    assert lifts(0.5, 0.0, vy=0.09 * half * omega)[0] == [1]  # all but at rest
    assert lifts(0.5, 0.0, vy=0.11 * half * omega)[0] == []  # moving: the capture layer's
