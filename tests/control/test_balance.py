"""The balance QP against an independent solver, and its constraints held."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from fistool.control.balance import BalanceGains, ForceQP, friction_pyramid
from fistool.control.controller import Controller
from fistool.errors import ParameterError
from fistool.robot import load_robot
from tests.control.standing import standing_state


@pytest.fixture(scope="module")
def setup():
    robot = load_robot("go1")
    c = Controller(robot)
    s = standing_state(robot)
    c.kin.update(s)
    return robot, c


def _qp(robot, c, gains):
    return ForceQP(robot.mass_kg, robot.mu, gains, 0.2, c.kin.leg_cols, 0.5 * (c.tau_hi - c.tau_lo))


def _leg_jacobians(kin):
    return [kin.J_act[3 * i : 3 * i + 3, cols] for i, cols in enumerate(kin.leg_cols)]


def _scipy_reference(qp: ForceQP, wrench, r, J, gravity, lo_t, hi_t, stance):
    """The same problem written from its definition and solved by SLSQP."""
    mg = qp.mg
    n = 3 * len(stance)
    mu = qp.gains.friction_margin * 0.6  # go1's mu
    # The horizontal force weighs horizontal_force_weight, rising linearly to 1 as the force
    # asked reaches mu m g (BalanceGains).
    hw = qp.gains.horizontal_force_weight
    W = qp.scale.copy()
    W[:2] *= (hw + (1 - hw) * min(np.hypot(*wrench[:2]) / (mu * mg), 1.0)) / hw

    def wrench_of(f):
        F = f.reshape(-1, 3)
        return np.concatenate([F.sum(0), np.cross(r, F).sum(0)])

    def cost(f):
        e = (wrench_of(f) - wrench) * W
        return e @ e + qp.gains.regularization * (f / mg) @ (f / mg)

    cons = []
    for i, st in enumerate(stance):
        cols = qp.leg_cols[i]
        if not st:
            cons.append({"type": "eq", "fun": lambda f, i=i: f[3 * i : 3 * i + 3]})
            continue
        if qp.gains.friction_pyramid in ("square", "clipped"):
            cons += [
                {"type": "ineq", "fun": lambda f, i=i: mu * f[3 * i + 2] - abs(f[3 * i])},
                {"type": "ineq", "fun": lambda f, i=i: mu * f[3 * i + 2] - abs(f[3 * i + 1])},
            ]
        if qp.gains.friction_pyramid == "clipped":  # corners cut where the edges meet the cone
            corner = mu + np.sqrt(0.6**2 - mu**2)
            cons.append(
                {
                    "type": "ineq",
                    "fun": lambda f, i=i, corner=corner: (
                        corner * f[3 * i + 2] - abs(f[3 * i]) - abs(f[3 * i + 1])
                    ),
                }
            )
        elif (
            qp.gains.friction_pyramid == "inscribed"
        ):  # the octagon inscribed in the cone: faces at mu cos(22.5 deg) every 45 deg
            face = mu * np.cos(np.pi / 8)
            cons += [
                {
                    "type": "ineq",
                    "fun": lambda f, i=i, a=a, face=face: (
                        face * f[3 * i + 2] - np.cos(a) * f[3 * i] - np.sin(a) * f[3 * i + 1]
                    ),
                }
                for a in np.arange(8) * np.pi / 4
            ]
        cons += [
            {"type": "ineq", "fun": lambda f, i=i: f[3 * i + 2] - qp.gains.fz_min_frac * mg},
            {
                "type": "ineq",
                "fun": lambda f, i=i, c=cols: (
                    (gravity[c] - J[i].T @ f[3 * i : 3 * i + 3]) - lo_t[c]
                ),
            },
            {
                "type": "ineq",
                "fun": lambda f, i=i, c=cols: (
                    hi_t[c] - (gravity[c] - J[i].T @ f[3 * i : 3 * i + 3])
                ),
            },
        ]
    x0 = np.tile([0, 0, mg / max(sum(stance), 1)], len(stance)).astype(float)
    res = minimize(
        cost, x0, constraints=cons, method="SLSQP", options={"ftol": 1e-14, "maxiter": 500}
    )
    return res.x.reshape(-1, 3), cost(res.x), cost
    del n


@pytest.mark.parametrize(
    "stance, wrench",
    [
        ((True, True, True, True), [5.0, -3.0, 130.0, 0.5, -1.0, 0.3]),
        ((True, False, False, True), [2.0, 1.0, 125.0, 0.2, 0.4, 0.1]),
        ((True, True, True, False), [0.0, 0.0, 140.0, 3.0, -2.0, 0.0]),
        ((True, True, True, True), [45.0, 40.0, 120.0, 0.5, -1.0, 0.3]),  # friction binds
    ],
)
@pytest.mark.parametrize("shape", ["square", "inscribed", "clipped"])
def test_force_qp_matches_an_independent_solver(setup, stance, wrench, shape):
    robot, c = setup
    kin = c.kin
    wrench = np.array(wrench)
    r = kin.foot_pos - kin.com
    qp = _qp(robot, c, BalanceGains(friction_pyramid=shape))
    f = qp.solve(wrench, r, kin.J_act, kin.gravity, c.tau_lo, c.tau_hi, tuple(stance))
    ref, ref_cost, cost = _scipy_reference(
        qp, wrench, r, _leg_jacobians(kin), kin.gravity, c.tau_lo, c.tau_hi, stance
    )
    # Same optimum value; forces may differ along internal (squeezing) forces, which cost
    # almost nothing, so compare the wrench they produce.
    assert cost(f.ravel()) <= ref_cost + 1e-6
    assert qp.solved

    def w(F):
        return np.concatenate([F.sum(0), np.cross(r, F).sum(0)])

    np.testing.assert_allclose(w(f), w(ref), atol=0.05)
    for i, st in enumerate(stance):
        if not st:
            np.testing.assert_allclose(f[i], 0, atol=1e-4)  # N, solver tolerance


def test_feasible_wrench_is_met_exactly_with_four_feet(setup):
    robot, c = setup
    kin = c.kin
    mg = robot.mass_kg * 9.81
    wrench = np.array([3.0, 2.0, mg, 0.4, -0.3, 0.2])
    r = kin.foot_pos - kin.com
    f = c.qp.solve(wrench, r, kin.J_act, kin.gravity, c.tau_lo, c.tau_hi, (True,) * 4)
    got = np.concatenate([f.sum(0), np.cross(r, f).sum(0)])
    np.testing.assert_allclose(got, wrench, atol=0.05)
    mu = 0.6 * c.qp.gains.friction_margin
    assert np.all(np.abs(f[:, :2]) <= mu * f[:, 2:3] + 1e-6)


def test_inscribed_pyramid_admits_only_forces_that_stick(setup):
    """Asked for a large diagonal push, the square pyramid puts feet at its corners, beyond
    the cone ``|F_t| <= mu F_z``; the inscribed octagon keeps them inside and uses most of it."""
    robot, c = setup
    kin = c.kin
    mg = robot.mass_kg * 9.81
    wrench = np.array([0.6 * mg, 0.6 * mg, mg, 0.0, 0.0, 0.0])
    args = (kin.foot_pos - kin.com, kin.J_act, kin.gravity, c.tau_lo, c.tau_hi, (True,) * 4)
    mu = robot.mu * 0.9
    for shape in ("square", "inscribed"):
        f = _qp(robot, c, BalanceGains(friction_margin=0.9, friction_pyramid=shape)).solve(
            wrench, *args
        )
        ratio = np.hypot(f[:, 0], f[:, 1]) / f[:, 2]
        if shape == "square":
            assert np.all(ratio > robot.mu)  # beyond the simulator's cone: these feet slide
        else:
            assert np.all(ratio <= mu + 1e-6)
            assert np.all(ratio >= mu * np.cos(np.pi / 8) - 1e-6)
    # The octagon's vertices lie on the cone: its reach over all directions is [mu cos 22.5, mu].
    rows = friction_pyramid(mu, "inscribed")
    u = np.stack([np.cos(t := np.linspace(0, 2 * np.pi, 721)), np.sin(t)], axis=1)
    reach = np.min(-rows[:, 2] / np.clip(u @ rows[:, :2].T, 1e-12, None), axis=1)
    assert reach.max() == pytest.approx(mu, rel=1e-9)
    assert reach.min() == pytest.approx(mu * np.cos(np.pi / 8), rel=1e-6)
    with pytest.raises(ParameterError, match="friction_pyramid"):
        BalanceGains(friction_pyramid="round")


def test_clipped_pyramid_keeps_the_square_along_the_axes_and_stays_in_the_cone(setup):
    robot, c = setup
    side, cone = 0.8 * robot.mu, robot.mu
    rows = friction_pyramid(side, "clipped", cone)
    t = np.linspace(0, 2 * np.pi, 2881)
    u = np.stack([np.cos(t), np.sin(t)], axis=1)
    reach = np.min(-rows[:, 2] / np.clip(u @ rows[:, :2].T, 1e-12, None), axis=1)
    assert reach.max() == pytest.approx(cone, rel=1e-4)  # the cut's ends lie on the cone
    assert reach.max() <= cone + 1e-12
    assert reach[0] == pytest.approx(side) and reach[720] == pytest.approx(side)  # +x, +y
    # A QP asked for a large diagonal push uses the cone but never leaves it.
    kin = c.kin
    mg = robot.mass_kg * 9.81
    f = c.qp.solve(
        np.array([0.6 * mg, 0.6 * mg, mg, 0.0, 0.0, 0.0]),
        kin.foot_pos - kin.com,
        kin.J_act,
        kin.gravity,
        c.tau_lo,
        c.tau_hi,
        (True,) * 4,
    )
    assert c.qp.gains.friction_pyramid == "clipped"
    ratio = np.hypot(f[:, 0], f[:, 1]) / f[:, 2]
    assert np.all(ratio <= cone + 1e-6) and np.all(ratio > side)
    # With margin 1/sqrt(2) or less the square lies inside the cone and nothing is cut.
    small = friction_pyramid(0.4, "clipped", 0.6)
    np.testing.assert_allclose(small[1::2, 2], -0.4 * np.sqrt(2))


def test_torque_limits_bind(setup):
    """With tiny knee limits the QP trades wrench error for feasibility, never the limits."""
    robot, c = setup
    kin = c.kin
    lo, hi = c.tau_lo.copy() * 0.2, c.tau_hi.copy() * 0.2
    qp = ForceQP(robot.mass_kg, robot.mu, BalanceGains(), 0.2, kin.leg_cols, 0.5 * (hi - lo))
    wrench = np.array([0.0, 0.0, 2 * robot.mass_kg * 9.81, 0, 0, 0])
    f = qp.solve(wrench, kin.foot_pos - kin.com, kin.J_act, kin.gravity, lo, hi, (True,) * 4)
    for i, cols in enumerate(kin.leg_cols):
        tau = kin.gravity[cols] - _leg_jacobians(kin)[i].T @ f[i]
        assert np.all(tau >= lo[cols] - 1e-3) and np.all(tau <= hi[cols] + 1e-3)
    assert f[:, 2].sum() < wrench[2] - 1.0  # could not meet it


def test_lateral_gains_act_across_the_heading():
    """Yawed robot sliding at v: fore-aft damping kd_xy, lateral kd_lateral, in its heading."""
    from fistool.control.controller import ControllerParams
    from fistool.control.state import Command

    robot = load_robot("go1")
    yaw, v = 0.5, np.array([0.3, -0.2, 0.0])
    gains = BalanceGains(kp_xy=0.0, kd_xy=2.0, kp_lateral=20.0, kd_lateral=12.0)
    s = standing_state(robot, v=v)
    s.base_quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    c = Controller(robot, ControllerParams(kind="stand", balance=gains))
    c.reset(s)
    c.kin.update(s)
    w = c._body_wrench(s, np.zeros(3), Command(), (True,) * 4)
    ch, sh = np.cos(yaw), np.sin(yaw)
    v_f, v_l = ch * v[0] + sh * v[1], -sh * v[0] + ch * v[1]
    a_f, a_l = -2.0 * v_f, -12.0 * v_l
    expected = robot.mass_kg * np.array([ch * a_f - sh * a_l, sh * a_f + ch * a_l])
    np.testing.assert_allclose(w[:2], expected, rtol=1e-9)
    # Without lateral gains, the same damping in every horizontal direction.
    c = Controller(robot, ControllerParams(kind="stand", balance=BalanceGains(kd_xy=2.0)))
    c.reset(s)
    c.kin.update(s)
    w = c._body_wrench(s, np.zeros(3), Command(), (True,) * 4)
    np.testing.assert_allclose(w[:2], -2.0 * robot.mass_kg * v[:2], rtol=1e-9)


def test_lateral_gains_are_validated():
    from fistool.errors import ParameterError

    with pytest.raises(ParameterError, match="kd_lateral"):
        BalanceGains(kd_lateral=-1.0)


@pytest.mark.parametrize("stance", [(True, False, False, True), (False, True, True, False)])
def test_a_diagonal_support_holds_a_roll_with_a_force_across_it(setup, stance):
    # About the line through two feet, forces at those feet have the moment of their sum
    # applied at either foot: only a horizontal force across the line makes one. Asked for a
    # pure roll moment, the QP with the horizontal force weighed below the moments (default)
    # pays in sideways force and meets the roll; at weight 1 it let a third of it go, as a
    # pitch it was not asked for.
    robot, c = setup
    kin = c.kin
    mg = robot.mass_kg * 9.81
    r = kin.foot_pos - kin.com
    wrench = np.array([0.0, 0.0, mg, 1.0, 0.0, 0.0])
    i, j = [k for k, st in enumerate(stance) if st]
    d = (r[j] - r[i]) / np.linalg.norm(r[j] - r[i])

    def solve(gains):
        f = _qp(robot, c, gains).solve(
            wrench, r, kin.J_act, kin.gravity, c.tau_lo, c.tau_hi, stance
        )
        M = np.cross(r, f).sum(0)
        assert M @ d == pytest.approx(np.cross(r[i], f.sum(0)) @ d, abs=1e-9)
        return M, f.sum(0)

    M, F = solve(BalanceGains())
    assert M[0] > 0.9 and abs(M[1]) < 0.05  # N m
    assert abs(F[1]) > 2.0  # N, the sideways force that pays for it
    M1, _ = solve(BalanceGains(horizontal_force_weight=1.0))
    assert M1[0] < 0.75 and abs(M1[1]) > 0.15


def test_a_leg_without_abduction_is_not_planned_a_force_it_cannot_make():
    # Solo-8's legs have two joints about parallel axes: their feet push only in each leg's
    # plane, and a force across it asks no torque. The QP plans none there (the normal of the
    # plane from the Jacobian's two columns, here), so the lateral force it is asked for stays
    # unmet; go1's three-joint legs give it.
    for name, lateral in (("solo", 0.0), ("go1", 10.0)):
        robot = load_robot(name)
        c = Controller(robot)
        s = standing_state(robot)
        c.kin.update(s)
        kin = c.kin
        mg = robot.mass_kg * 9.81
        wrench = np.array([0.0, 10.0, mg, 0.0, 0.0, 0.0])
        r = kin.foot_pos - kin.com
        f = c.qp.solve(wrench, r, kin.J_act, kin.gravity, c.tau_lo, c.tau_hi, (True,) * 4)
        assert c.qp.solved
        assert f.sum(0)[1] == pytest.approx(lateral, abs=0.05)
        if name == "solo":
            for i, cols in enumerate(kin.leg_cols):
                J = kin.J_act[3 * i : 3 * i + 3, cols]
                n = np.cross(J[:, 0], J[:, 1])
                assert abs(f[i] @ n) / np.linalg.norm(n) < 1e-6  # N


def test_a_push_gets_the_horizontal_force_back(setup):
    # The horizontal force gives way to the moments in walking only: asked for as much as
    # friction gives all feet (a push), it weighs as the moments do, and the QP's answer is
    # the one at weight 1; asked for a tenth of that, it is not.
    robot, c = setup
    kin = c.kin
    mg = robot.mass_kg * 9.81
    r = kin.foot_pos - kin.com
    stance = (True, False, False, True)
    cap = 0.8 * 0.6 * mg  # friction_margin mu m g
    for frac, same in ((1.0, True), (0.1, False)):
        wrench = np.array([frac * cap, 0.0, mg, 1.0, 0.5, 0.0])
        f, f1 = (
            _qp(robot, c, g).solve(wrench, r, kin.J_act, kin.gravity, c.tau_lo, c.tau_hi, stance)
            for g in (BalanceGains(), BalanceGains(horizontal_force_weight=1.0))
        )
        assert np.allclose(f, f1, atol=1e-6) == same


@pytest.mark.parametrize("demand", [0.0, 0.5, 1.0, 3.0])
def test_attitude_gains_soften_as_the_force_asked_nears_friction(demand):
    """Rolled by 0.02 rad and sliding sideways: the roll moment asked is kp_att's while the
    horizontal force asked is small, kp_att_pushed's once it reaches what friction gives all
    feet (a push), linear in between."""
    from fistool.control.controller import ControllerParams
    from fistool.control.state import Command

    robot = load_robot("go1")
    gains = BalanceGains(kp_xy=0.0, kd_xy=10.0, kd_att=0.0, kd_att_pushed=0.0)
    c = Controller(robot, ControllerParams(kind="stand", balance=gains))
    friction_acc = c.qp.friction_force / robot.mass_kg
    roll = 0.02

    def roll_moment(v_lateral: float) -> float:
        s = standing_state(robot, v=np.array([0.0, v_lateral, 0.0]))
        s.base_quat = np.array([np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0])
        c.reset(s)
        c.kin.update(s)
        return c._body_wrench(s, np.zeros(3), Command(), (True,) * 4)[3]

    still = roll_moment(0.0)
    pushed = roll_moment(demand * friction_acc / gains.kd_xy)
    kp = gains.kp_att + min(demand, 1.0) * (gains.kp_att_pushed - gains.kp_att)
    assert still < 0  # the moment rolls the body back
    assert pushed / still == pytest.approx(kp / gains.kp_att, rel=1e-9)
