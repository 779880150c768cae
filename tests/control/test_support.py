"""Support sway: the closest point a margin inside the support polygon, against an independent
solver, and the supports the schedulers expect next."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

from fistool.control.controller import Controller, ControllerParams
from fistool.control.gait import GaitContext
from fistool.control.state import Command
from fistool.control.support import support_sway
from fistool.robot import load_robot
from tests.control.standing import standing_state


def _reference_sway(feet: np.ndarray, com: np.ndarray, margin: float) -> np.ndarray | None:
    """The smallest shift putting ``com`` ``margin`` inside the hull, by SLSQP (None: no room)."""
    eq = ConvexHull(feet[:, :2]).equations  # a x + b y + c <= 0 inside, (a, b) unit

    def inside(s: np.ndarray) -> np.ndarray:
        return -(eq[:, :2] @ (com[:2] + s) + eq[:, 2]) - margin

    r = minimize(lambda s: s @ s, np.zeros(2), constraints=[{"type": "ineq", "fun": inside}],
                 method="SLSQP", options={"ftol": 1e-14})  # fmt: skip
    return r.x if r.success and inside(r.x).min() > -1e-7 else None


def test_sway_is_the_closest_point_a_margin_inside_the_support():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(300):
        n = int(rng.integers(3, 7))
        feet, com = rng.normal(size=(n, 3)), rng.normal(size=3)
        ref = _reference_sway(feet, com, 0.1)
        if ref is None:
            continue
        checked += 1
        got = support_sway(np.ones(n, dtype=bool), feet, com, 0.1)
        np.testing.assert_allclose(got, ref, atol=1e-5)
    assert checked > 200


def test_no_sway_inside_or_over_fewer_than_three_feet():
    square = np.array([[1.0, 1, 0], [1, -1, 0], [-1, 1, 0], [-1, -1, 0]])
    assert support_sway(np.ones(4, dtype=bool), square, np.zeros(3), 0.2) == (0.0, 0.0)
    two = np.array([True, False, False, True])  # a diagonal: no polygon to aim into
    assert support_sway(two, square, np.array([0.5, 0.0, 0.0]), 0.2) == (0.0, 0.0)
    # Three feet of the square, CoM at its centre (on the hypotenuse): the shift is along the
    # inward normal of that edge, by the margin.
    three = np.array([True, True, True, False])
    sx, sy = support_sway(three, square, np.zeros(3), 0.2)
    np.testing.assert_allclose([sx, sy], 0.2 * np.array([1.0, 1.0]) / np.sqrt(2), atol=1e-12)


def test_a_support_too_thin_for_the_margin_aims_at_its_centroid():
    sliver = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 0.05, 0]])
    sx, sy = support_sway(np.ones(3, dtype=bool), sliver, np.array([0.5, 1.0, 0.0]), 0.1)
    np.testing.assert_allclose([0.5 + sx, 1.0 + sy], [0.5, 0.05 / 3], atol=1e-12)


def _ctx(c: Controller, robot, t: float) -> GaitContext:
    s = standing_state(robot, t=t)
    c.kin.update(s)
    return GaitContext(s, c.kin, Command(), c.legs, np.zeros(3), c.surface_vel, 0.25, 0.3,
                       robot.hip_height_m)  # fmt: skip


@pytest.mark.parametrize(
    "kind, lifts", [("baseline-trot", {"LF", "RH"}), ("baseline-walk", {"LH"})]
)
def test_the_clocked_gaits_next_support_leaves_out_the_legs_the_clock_lifts_next(kind, lifts):
    robot = load_robot("go1")
    c = Controller(robot, ControllerParams(kind=kind, start_delay_s=0.1))
    c.reset(standing_state(robot))
    nxt = c.scheduler.next_support(_ctx(c, robot, 0.05))
    assert {robot.leg_names[k] for k in np.flatnonzero(~nxt)} == lifts


def test_the_walk_sways_into_the_support_its_next_lift_leaves():
    """baseline-walk lifts LH first: before it does, the body aims its CoM a margin inside the
    triangle LF, RF, RH (the centre of a rectangular stance lies on that triangle's edge);
    with the trot the next support is a diagonal and there is no sway."""
    robot = load_robot("go1")
    for kind, swayed in (("baseline-walk", True), ("baseline-trot", False)):
        c = Controller(robot, ControllerParams(kind=kind, start_delay_s=0.1))
        c.reset(standing_state(robot))
        c.step(standing_state(robot, t=0.002), Command())
        if not swayed:
            assert np.all(c.sway == 0)
            continue
        lh = robot.leg_names.index("LH")
        tri = np.array([k != lh for k in range(4)])
        feet = c.kin.foot_pos[tri, :2]
        aim = c.kin.com[:2] + c.sway
        # Inside the triangle by the margin: distance to each edge line >= margin.
        hull = ConvexHull(feet)
        assert (hull.equations[:, :2] @ aim + hull.equations[:, 2]).max() <= (
            -c.support_margin_m + 1e-9
        )
        # and it leans away from LH: forward and to the right of the centre.
        assert c.sway[0] > 0 and c.sway[1] < 0


def test_capture_leg_steps_with_a_foot_of_the_edge_the_capture_point_has_crossed():
    """Against qhull: the capture point outside the hull names a foot of the facet it lies
    farthest beyond (the one nearest to it that may lift); inside it, or with two feet, none."""
    from fistool.control.utility.onset import _capture_leg

    rng = np.random.default_rng(7)
    outside = 0
    for _ in range(400):
        n = int(rng.integers(3, 7))
        feet, com = rng.normal(size=(n, 3)), rng.normal(size=3) * 0.5
        v_err, omega = rng.normal(size=2), float(rng.uniform(3.0, 8.0))
        stance = np.ones(n, dtype=bool)
        busy = rng.random(n) < 0.3
        k = _capture_leg(stance, feet, com, v_err, omega, busy)
        hull = ConvexHull(feet[:, :2])
        xi = com[:2] + v_err / omega
        beyond = hull.equations[:, :2] @ xi + hull.equations[:, 2]  # > 0: outside that facet
        if beyond.max() <= 1e-12:
            assert k == -1
            continue
        outside += 1
        ends = hull.simplices[int(np.argmax(beyond))]
        free = [j for j in ends if not busy[j]]
        if not free:
            assert k == -1
            continue
        near = min(free, key=lambda j: np.hypot(*(feet[j, :2] - xi)))
        assert k == near
    assert outside > 100
    two = np.array([True, True, False, False])
    feet = np.array([[0.2, 0.1, 0], [-0.2, -0.1, 0], [0.2, -0.1, 0], [-0.2, 0.1, 0]], float)
    far = np.array([5.0, 5.0])
    assert _capture_leg(two, feet, np.zeros(3), far, 6.0, np.zeros(4, bool)) == -1
    # The square's left edge (LF, LH at +y): a push to the left names its foot nearer the point.
    four = np.ones(4, dtype=bool)
    k = _capture_leg(four, feet, np.array([0.05, 0.0, 0.3]), np.array([0.0, 1.2]), 6.0,
                     np.zeros(4, bool))  # fmt: skip
    assert k == 3 or k == 0
    assert feet[k, 1] > 0


def test_catching_leg_keeps_the_diagonal_along_the_push_down():
    """A push at 45 deg to a square stance's diagonals: the foot nearest the capture point (LF)
    and its partner (RH) would leave the other diagonal, a line across the push through where
    the CoM stood, and no force of those feet slows the body. The catch lifts the other pair,
    whose lift leaves LF, the foot farthest along the push, down. Along an axis the two pairs
    reach equally far and the capture point's leg stays."""
    from fistool.control.utility.onset import _capture_leg, _catching_leg

    LF, RF, LH, RH = range(4)
    feet = np.array([[0.3, 0.2, 0], [0.3, -0.2, 0], [-0.3, 0.2, 0], [-0.3, -0.2, 0]], float)
    partner = np.eye(4, dtype=bool)
    partner[LF, RH] = partner[RH, LF] = partner[RF, LH] = partner[LH, RF] = True
    stance, free = np.ones(4, bool), np.zeros(4, bool)
    com = np.array([0.0, 0.0, 0.5])
    v = np.array([1.5, 1.5]) / np.sqrt(2)
    k0 = _capture_leg(stance, feet, com, v, 4.4, free)
    assert k0 == LF
    k = _catching_leg(k0, stance, free, partner, feet, com, v, 0.02)
    assert k in (RF, LH)
    for v_axis in (np.array([1.5, 0.0]), np.array([0.0, -1.5])):
        k0 = _capture_leg(stance, feet, com, v_axis, 4.4, free)
        assert _catching_leg(k0, stance, free, partner, feet, com, v_axis, 0.02) == k0
    # The other pair busy (it has just landed): the capture point's leg, whatever it leaves.
    busy = np.array([False, True, True, False])
    assert _catching_leg(LF, stance, busy, partner, feet, com, v, 0.02) == LF
