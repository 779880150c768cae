"""Belts, boards, schedules and disturbances, checked against MuJoCo and closed forms."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fistool.robot import load_robot
from fistool.sim.disturbance import LeashModel, PushSchedule
from fistool.sim.mjcf import SimParams
from fistool.sim.scenario import Belt, Board, CommandSegment, Leash, Push, SpeedPoint, World
from fistool.sim.schedules import (
    belt_speeds_held,
    command_held,
    command_values,
    scheduled,
    scheduled_held,
)
from fistool.sim.world import add_world, board_ranges, enable_belts, surface_at


def test_schedule_steps_and_ramps():
    pts = (SpeedPoint(1.0, 0.3), SpeedPoint(3.0, 0.6))
    assert scheduled(pts, 0.5, 1.0) == 0.0
    assert scheduled(pts, 1.5, 1.0) == pytest.approx(0.15)
    assert scheduled(pts, 2.5, 1.0) == pytest.approx(0.3)
    assert scheduled(pts, 3.25, 1.0) == pytest.approx(0.375)
    assert scheduled(pts, 9.0, 1.0) == pytest.approx(0.6)
    assert scheduled(pts, 3.0, 0.0) == pytest.approx(0.6)


_times = st.floats(0.0, 20.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    breaks=st.lists(st.tuples(_times, st.floats(-1.0, 1.0)), min_size=1, max_size=4),
    ramp_s=st.sampled_from([0.0, 0.15, 1.0]),
    t=_times,
    later=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8),
)
def test_a_held_schedule_value_is_the_value_at_every_time_until_it_changes(
    breaks, ramp_s, t, later
):
    # The runner recomputes the command and the belt speeds only once a held value's time
    # has passed: at every time before it, they must be exactly what it would have computed.
    breaks = sorted(breaks)
    pts = tuple(SpeedPoint(t_s, v) for t_s, v in breaks)
    segs = tuple(CommandSegment(t_s, v, -v, 2 * v) for t_s, v in breaks)
    belts = (Belt(x_range_m=(0.0, 1.0), speed=pts, ramp_s=ramp_s),)
    value, until = scheduled_held(pts, t, ramp_s)
    cmd, cmd_until = command_held(segs, t, ramp_s)
    speeds, belts_until = belt_speeds_held(belts, t)
    assert value == scheduled(pts, t, ramp_s) and speeds == [value] and belts_until == until
    assert cmd == command_values(segs, t, ramp_s) and until >= t and cmd_until >= t
    for frac in later:
        t2 = t + frac * (min(until, t + 30.0) - t)
        if t2 < until:
            assert scheduled(pts, t2, ramp_s) == value
        if t2 < cmd_until:
            assert command_values(segs, t2, ramp_s) == cmd


@pytest.fixture(scope="module")
def go1():
    return load_robot("go1")


def test_belt_carries_a_box_at_its_speed(go1):
    spec = mujoco.MjSpec()
    surfaces = add_world(
        spec, World(belts=(Belt(speed=(SpeedPoint(0, 0.4),)),)), go1, np.zeros((4, 2)), SimParams()
    )
    body = spec.worldbody.add_body(pos=[0, 0, 0.05])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.04], mass=2.0)
    m = spec.compile()
    d = mujoco.MjData(m)
    enable_belts(m)
    m.geom_surfacevel[m.geom("belt_belt").id, 0] = -0.4
    for _ in range(1500):
        mujoco.mj_step(m, d)
    assert d.qvel[0] == pytest.approx(-0.4, abs=1e-3)
    assert [s.kind for s in surfaces] == ["belt", "ground"]


def test_boards_lie_under_their_legs_and_win_over_belts(go1):
    feet = np.array([[0.19, 0.13], [0.19, -0.13], [-0.19, 0.13], [-0.19, -0.13]])
    b = Board(under_legs=("LF", "LH"), pad_m=(0.1, 0.05))
    xr, yr = board_ranges(b, go1, feet)
    assert xr == pytest.approx((-0.29, 0.29)) and yr == pytest.approx((0.08, 0.18))
    spec = mujoco.MjSpec()
    surfaces = add_world(spec, World(belts=(Belt(),), boards=(b,)), go1, feet, SimParams())
    kinds = [surfaces[surface_at(surfaces, x, y)].kind for x, y in feet]
    assert kinds == ["board", "belt", "board", "belt"]
    assert surfaces[surface_at(surfaces, 0.0, 5.0)].kind == "ground"


def test_a_board_under_one_leg_stops_half_way_to_the_next_foot_on_its_side(go1):
    feet = np.array([[0.19, 0.13], [0.19, -0.13], [-0.19, 0.13], [-0.19, -0.13]])
    # The split walkway's pad: 0.35 m would reach under LH's foot, 0.38 m behind LF's.
    xr, yr = board_ranges(Board(under_legs=("LF",), pad_m=(0.35, 0.08)), go1, feet)
    assert xr == pytest.approx((0.0, 0.54)) and yr == pytest.approx((0.05, 0.21))
    # Far apart (anymal_c-like), the pad stands; feet of other widths never clip it.
    far = feet * [2.0, 1.0]
    xr, _ = board_ranges(Board(under_legs=("LF",), pad_m=(0.35, 0.08)), go1, far)
    assert xr == pytest.approx((0.03, 0.73))
    xr, _ = board_ranges(Board(under_legs=("LF",), pad_m=(0.35, 0.01)), go1, feet * [1.0, 0.0])
    assert xr == pytest.approx((0.0, 0.54))  # all feet on one line: LH still clips it


def test_push_forces_integrate_to_the_impulse_in_the_heading_frame():
    dt = 0.002
    sched = PushSchedule((Push(t_s=1.0, impulse_Ns=(6.0, 0.0, 0.0), duration_s=0.2),), dt, 12.0)
    yaw = np.pi / 2  # facing +y: a forward push is along world +y
    J = sum(sched.force(i, yaw)[0] * dt for i in range(1000))
    np.testing.assert_allclose(J, [0.0, 6.0, 0.0], atol=1e-9)
    assert sched.force(499, 0.0)[1] == -1 and sched.force(500, 0.0)[1] == 0
    assert sched.force(599, 0.0)[1] == 0 and sched.force(600, 0.0)[1] == -1


def test_a_push_per_kg_scales_with_the_mass_in_its_direction():
    dt = 0.002
    p = Push(t_s=0.0, impulse_Ns_per_kg=1.5, direction_deg=135.0, duration_s=0.1)
    sched = PushSchedule((p,), dt, 12.0)
    J = sum(sched.force(i, 0.0)[0] * dt for i in range(100))
    s = 18.0 / np.sqrt(2.0)  # 1.5 N s/kg x 12 kg, back and to the left
    np.testing.assert_allclose(J, [-s, s, 0.0], atol=1e-9)
    assert p.describe() == "push 1.5 N s/kg toward 135 deg over 0.1 s (body frame)"


def test_leash_pulls_only_when_taut():
    leash = Leash(
        rest_length_m=1.0, stiffness_Npm=100.0, damping_Nspm=0.0, speed_mps=0.5, start_s=0.0
    )
    lm = LeashModel(leash, np.zeros(3), np.zeros(3))
    f, tension, handle = lm.force(0.0, np.zeros(3), np.zeros(3))
    assert tension == 0 and np.allclose(handle, [1, 0, 0])
    f, tension, handle = lm.force(2.0, np.zeros(3), np.zeros(3))  # handle 1 m further on
    assert tension == pytest.approx(100.0) and np.allclose(f, [100, 0, 0])
    damped = LeashModel(
        Leash(
            rest_length_m=1.0, stiffness_Npm=100.0, damping_Nspm=10.0, speed_mps=0.5, start_s=0.0
        ),
        np.zeros(3),
        np.zeros(3),
    )
    _, t2, _ = damped.force(2.0, np.zeros(3), np.zeros(3))
    assert t2 == pytest.approx(100.0 + 10.0 * 0.5, rel=1e-3)  # stretching at the handle's speed


@pytest.mark.parametrize(("ground_mu", "slides"), [(0.1, True), (0.8, False)])
def test_the_grounds_friction_is_the_one_that_acts(go1, ground_mu, slides):
    # A box of friction 1.0 on a 0.3 slope (gravity tilted): Coulomb says it slides where the
    # ground's mu is below 0.3 and sticks above. MuJoCo alone would mix the two frictions by
    # their maximum (1.0) and hold it in both cases.
    spec = mujoco.MjSpec()
    add_world(spec, World(mu=ground_mu), go1, np.zeros((4, 2)), SimParams())
    slope = 0.3
    g = 9.81 / np.hypot(1.0, slope)
    spec.option.gravity = [g * slope, 0.0, -g]
    body = spec.worldbody.add_body(pos=[0, 0, 0.045])
    body.add_freejoint()
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.04], mass=2.0, friction=[1.0, 0.005, 1e-4]
    )
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, 1000)  # 1 s at MuJoCo's default 2 ms
    moved = d.qpos[0]
    if slides:
        # a = g (slope - mu) along the slope: 0.5 a t^2 = 0.93 m in 1 s; contact softness costs a bit
        assert moved > 0.5 * 0.5 * g * (slope - ground_mu)
    else:
        assert abs(moved) < 0.01
