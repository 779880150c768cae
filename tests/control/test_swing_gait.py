"""Swing reference, clocked schedules and Raibert placement on closed-form cases."""

from __future__ import annotations

import numpy as np
import pytest

from fistool.control.controller import Controller, ControllerParams
from fistool.control.gait import GaitContext, LegStatus, raibert_target
from fistool.control.kinematics import Kinematics
from fistool.control.state import STANCE, SWING, Command
from fistool.control.swing import swing_reference
from fistool.errors import ParameterError
from fistool.robot import load_robot
from tests.control.standing import standing_state


def test_swing_reference_endpoints_apex_and_velocity():
    p0, p1 = np.array([0.0, 0.1, 0.02]), np.array([0.2, 0.12, 0.02])
    T, h = 0.25, 0.06
    p, v = swing_reference(p0, p1, 0.0, h, T)
    np.testing.assert_allclose(p, p0)
    np.testing.assert_allclose(v, 0, atol=1e-12)
    p, v = swing_reference(p0, p1, 1.0, h, T)
    np.testing.assert_allclose(p, p1)
    np.testing.assert_allclose(v, 0, atol=1e-12)
    p, _ = swing_reference(p0, p1, 0.5, h, T)
    np.testing.assert_allclose(p, [0.1, 0.11, 0.02 + h])
    for ph in (0.1, 0.37, 0.8):  # velocity is the derivative of position
        eps = 1e-6
        a, _ = swing_reference(p0, p1, ph - eps, h, T)
        b, _ = swing_reference(p0, p1, ph + eps, h, T)
        _, v = swing_reference(p0, p1, ph, h, T)
        np.testing.assert_allclose(v, (np.array(b) - a) / (2 * eps * T), rtol=1e-5, atol=1e-8)


_state = standing_state


@pytest.fixture(scope="module")
def go1():
    return load_robot("go1")


@pytest.mark.parametrize(
    "kind, order",
    [
        ("baseline-trot", [{"LF", "RH"}, {"RF", "LH"}]),
        ("baseline-walk", [{"LH"}, {"LF"}, {"RH"}, {"RF"}]),
    ],
)
def test_clocked_schedules_lift_legs_in_their_order(go1, kind, order):
    _lift_order(go1, kind, order)


def _lift_order(robot, kind, order, ticks=800):
    c = Controller(robot, ControllerParams(kind=kind, start_delay_s=0.0))
    s = _state(robot)
    c.reset(s)
    events = []
    for i in range(1, ticks):
        s.t_s = i * 0.002
        before = [st.mode for st in c.legs]
        c.step(s, Command())
        lifted = {
            robot.leg_names[k]
            for k, st in enumerate(c.legs)
            if st.mode == SWING and before[k] == STANCE
        }
        if lifted:
            events.append((s.t_s, lifted))
    groups = [e[1] for e in events[: len(order)]]
    assert groups == order
    period = c.scheduler.period
    first = [t for t, g in events if g == order[0]]
    assert np.allclose(np.diff(first[:3]), period, atol=0.003)
    return c


@pytest.mark.parametrize(
    "kind, order",
    [
        ("baseline-trot", [{"L1", "L3", "R2"}, {"L2", "R1", "R3"}]),
        ("baseline-walk", [{"L3"}, {"L2"}, {"L1"}, {"R3"}, {"R2"}, {"R1"}]),
    ],
)
def test_a_hexapods_clocked_gaits_are_the_tripod_and_the_wave(tmp_path, kind, order):
    from tests.robots import HEXAPOD, legged_urdf

    urdf = tmp_path / "hex.urdf"
    urdf.write_text(legged_urdf(HEXAPOD))
    hexapod = load_robot(urdf)
    c = _lift_order(hexapod, kind, order, ticks=2000)
    # The tripod's stance is 1.2 swings (Cheetah 3's 0.3 s against 0.25 s); the wave's is the
    # other five legs' swings. The swing is Cheetah 3's scaled to the 0.119 m hips.
    assert c.p.swing_time_s == pytest.approx(0.25 * (hexapod.hip_height_m / 0.5) ** 0.5)
    expected = 1.2 * c.p.swing_time_s if kind == "baseline-trot" else 5 * c.p.swing_time_s
    assert c.stance_time_s == pytest.approx(expected)


def test_swing_ends_without_contact_after_reaching_down(go1):
    c = Controller(go1, ControllerParams(start_delay_s=0.0))
    s = _state(go1)
    s.foot_contact[:] = False
    c.reset(s)
    t_lift = None
    for i in range(1, 400):
        s.t_s = i * 0.002
        c.step(s, Command())
        if c.legs[0].mode == SWING and t_lift is None:
            t_lift = s.t_s
        if t_lift is not None and c.legs[0].mode == STANCE:
            assert s.t_s - t_lift == pytest.approx(1.5 * c.p.swing_time_s, abs=0.005)
            return
    pytest.fail("swing never ended")


def test_raibert_target_on_a_treadmill(go1):
    """Body still over the world, surface moving back at 0.5 m/s: land ahead of the hip by
    half the stance travel, v_rel T_st / 2, and keep the lateral offset."""
    kin = Kinematics(go1)
    s = _state(go1)
    kin.update(s)
    from fistool.control.gait import LegStatus

    legs = [
        LegStatus(mode=SWING, since_s=0.0, liftoff_pos=kin.foot_pos[k].copy()) for k in range(4)
    ]
    s.t_s = 0.25  # swing over: remaining = 0
    ctx = GaitContext(
        s, kin, Command(), legs, np.zeros(3), np.array([-0.5, 0, 0]), 0.25, 0.3, go1.hip_height_m
    )
    for k, leg in enumerate(go1.legs):
        tgt = raibert_target(ctx, k, gain=0.5, max_step_m=1.0)
        assert tgt[0] - kin.hip_pos[k, 0] == pytest.approx(0.5 * 0.3 * 0.5)
        assert tgt[1] - kin.hip_pos[k, 1] == pytest.approx(leg.foot_offset_y)
    tgt = raibert_target(ctx, 0, gain=0.5, max_step_m=0.05)
    assert np.hypot(
        *(tgt[:2] - kin.hip_pos[0, :2] - [0, go1.legs[0].foot_offset_y])
    ) == pytest.approx(0.05)


def test_controller_rejects_bad_parameters():
    with pytest.raises(ParameterError, match="controller.kind"):
        ControllerParams(kind="utility-ish")
    with pytest.raises(ParameterError, match="swing_time_s"):
        ControllerParams(swing_time_s=0.0)


@pytest.mark.parametrize("reaction", [True, False])
def test_the_stance_feet_are_asked_for_what_a_swing_leg_takes(reaction):
    # A swing leg driven by force F at its foot takes the moment (foot - CoM) x F from the
    # body; the body wrench the QP distributes carries it (swing_reaction), or not. Leg LF lifts with its target 10 cm ahead, so its PD force is far from zero.
    robot = load_robot("go1")
    wrenches: dict[bool, np.ndarray] = {}
    swing: dict[bool, dict[int, list[float]]] = {}
    for on in (True, False):
        c = Controller(robot, ControllerParams(kind="stand", swing_reaction=on and reaction))
        s = standing_state(robot)
        c.reset(s)
        st = c.legs[0]
        st.mode, st.since_s = SWING, -0.05  # a fifth of the way in
        st.liftoff_pos = c.kin.foot_pos[0].copy()
        st.plant = True  # keep the target below
        st.target = st.liftoff_pos + np.array([0.1, 0.0, 0.0])
        c.sync_legs()
        solve, forces = c.qp.solve, c._swing_forces
        c.qp.solve = lambda w, *a, _s=solve, _on=on: (
            wrenches.__setitem__(_on, w.copy()) or _s(w, *a)
        )
        c._swing_forces = lambda *a, _f=forces, _on=on: swing.__setitem__(_on, _f(*a)) or swing[_on]
        c.step(s, Command())
    assert (np.flatnonzero(np.abs(swing[True]).sum(1)) == [0]).all()
    np.testing.assert_array_equal(swing[True][0], swing[False][0])
    F = np.array(swing[True][0])
    assert np.linalg.norm(F) > 10.0  # N
    r = c.kin.foot_pos[0] - c.kin.com
    expected = np.concatenate([np.zeros(3), np.cross(r, F)]) if reaction else np.zeros(6)
    np.testing.assert_allclose(wrenches[True] - wrenches[False], expected, atol=1e-9)


@pytest.mark.parametrize("kind", ["baseline-trot", "stand"])
def test_the_targets_of_all_swinging_legs_at_once_equal_each_legs_own(go1, kind):
    # The controller asks for every swing's target in one call (touchdown_targets); it must
    # give what touchdown_target gives leg by leg, and leave stance and planted legs alone.
    kin = Kinematics(go1)
    s = _state(go1)
    s.base_lin_vel = np.array([0.4, -0.1, 0.0])
    kin.update(s)
    modes, since = [SWING, SWING, STANCE, SWING], [0.0, 0.05, 0.0, 0.1]
    legs = [
        LegStatus(mode=modes[k], since_s=since[k], liftoff_pos=kin.foot_pos[k] + [0.01 * k, 0, 0])
        for k in range(4)
    ]
    legs[3].plant = True
    s.t_s = 0.15
    ctx = GaitContext(
        s, kin, Command(0.3), legs, np.array([0.3, 0, 0]), np.array([-0.1, 0, 0]), 0.25, 0.3,
        go1.hip_height_m,
    )  # fmt: skip
    sched = Controller(go1, ControllerParams(kind=kind)).scheduler
    own = {k: sched.touchdown_target(ctx, k) for k in (0, 1)}
    out = np.full((4, 3), np.nan)
    sched.touchdown_targets(ctx, out)
    for k, target in own.items():
        np.testing.assert_array_equal(out[k], target)
    assert np.isnan(out[[2, 3]]).all()
    if kind == "baseline-trot":
        assert not np.allclose(own[0][:2], own[1][:2])
