"""Per-tick kinematics against finite differences and Pinocchio's own dynamics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fistool.control.kinematics import Kinematics
from fistool.control.state import RobotState
from fistool.robot import load_robot
from tests.control.standing import standing_state


def _quat_wxyz(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_foot_velocity_is_the_derivative_of_foot_position():
    robot = load_robot("anymal_c")
    kin = Kinematics(robot)
    rng = np.random.default_rng(3)
    q = np.concatenate([leg.q_standing for leg in robot.legs]) + rng.normal(0, 0.1, 12)
    qd = rng.normal(0, 1, 12)
    v, w = rng.normal(0, 0.5, 3), rng.normal(0, 0.5, 3)
    quat = _quat_wxyz(rng) * 0 + np.array([0.99, 0.05, -0.08, 0.1])
    quat /= np.linalg.norm(quat)
    s = RobotState(0.0, np.array([0.1, 0.2, 0.5]), quat, v, w, q, qd, np.ones(4, bool))
    kin.update(s)
    vel = kin.foot_vel.copy()
    eps = 1e-6
    # Step the state along its velocity (quaternion by the world angular velocity).
    wq = np.concatenate([[0.0], w])
    qw, qx, qy, qz = quat
    dq = 0.5 * np.array(
        [
            -wq[1] * qx - wq[2] * qy - wq[3] * qz,
            wq[1] * qw + wq[2] * qz - wq[3] * qy,
            -wq[1] * qz + wq[2] * qw + wq[3] * qx,
            wq[1] * qy - wq[2] * qx + wq[3] * qw,
        ]
    )
    s2 = RobotState(
        0.0,
        s.base_pos + eps * v,
        (quat + eps * dq) / np.linalg.norm(quat + eps * dq),
        v,
        w,
        q + eps * qd,
        qd,
        s.foot_contact,
    )
    p1 = kin.foot_pos.copy()
    kin.update(s2)
    np.testing.assert_allclose((kin.foot_pos - p1) / eps, vel, atol=1e-4)


def test_gravity_torques_match_rnea():
    robot = load_robot("go1")
    kin = Kinematics(robot)
    s = standing_state(robot)
    kin.update(s)
    model = robot.model
    tau = pin.rnea(
        model, model.createData(), robot.q_standing, np.zeros(model.nv), np.zeros(model.nv)
    )
    np.testing.assert_allclose(kin.gravity, tau[6:], atol=1e-9)
