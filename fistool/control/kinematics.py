"""Leg kinematics of the whole robot for one tick: feet, hips, Jacobians and gravity torques.

Computed once per tick from the state with Pinocchio, and shared by the gait logic, the balance
QP and the swing controller.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fistool.control.state import RobotState, quat_to_rows
from fistool.robot.model import RobotModel

FloatArray = NDArray[np.float64]
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Kinematics:
    """Per-tick kinematic quantities of ``robot``.

    After :meth:`update`:
        R: ``(3, 3)`` base orientation (``R_list``: the same as nested lists).
        foot_pos, foot_vel: ``(n_legs, 3)`` foot positions (m) and velocities (m/s), world.
        hip_pos: ``(n_legs, 3)`` hip positions, world, m.
        J_act: ``(3 n_legs, nj)`` translational foot Jacobians, world-aligned, stacked (feet in
            leg order) on the actuated joints; leg ``k``'s own joints are ``leg_cols[k]``.
        gravity: ``(nj,)`` joint torques holding the legs against gravity, N m.
        com: ``(3,)`` centre of mass, world, m.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        m = self.model
        self.act_v = [
            m.joints[j].idx_v
            for j in range(2, m.njoints)
            if any(m.names[j] in leg.joint_names for leg in robot.legs)
        ]
        self.act_q = [
            m.joints[j].idx_q
            for j in range(2, m.njoints)
            if any(m.names[j] in leg.joint_names for leg in robot.legs)
        ]
        # Columns of each leg's joints in the actuated vector.
        self.leg_cols = [[self.act_v.index(v) for v in leg.v_idx] for leg in robot.legs]
        # Slices where indices are contiguous (the usual case): fancy indexing costs more.
        self._q_slice = _as_slice(self.act_q)
        self._v_slice = _as_slice(self.act_v)

        self.foot_ids = [m.getFrameId(leg.foot_frame) for leg in robot.legs]
        self.hip_base = np.array([leg.hip_base for leg in robot.legs])
        self.n_legs = len(robot.legs)
        self.q = pin.neutral(m)
        self.v = np.zeros(m.nv)
        data = self.data
        pin.centerOfMass(m, data, robot.q_standing)
        self.com_base = np.array(data.com[0]) - robot.q_standing[:3]  # base level at standing
        self.R = np.eye(3)
        self.R_list = self.R.tolist()
        self.foot_pos = np.zeros((self.n_legs, 3))
        self.foot_vel = np.zeros((self.n_legs, 3))
        self.hip_pos = np.zeros((self.n_legs, 3))
        self._J_all = np.zeros((3 * self.n_legs, m.nv))
        self.J_act = np.zeros((3 * self.n_legs, len(self.act_v)))
        self.gravity = np.zeros(len(self.act_v))
        self.com = np.zeros(3)

    def update(self, s: RobotState) -> None:
        m, data = self.model, self.data
        R_list = quat_to_rows(s.base_quat)
        R = np.array(R_list)
        q, v = self.q, self.v
        q[:3] = s.base_pos
        w, x, y, z = s.base_quat.tolist()
        q[3:7] = (x, y, z, w)
        q[self._q_slice] = s.q
        v[:3] = s.base_lin_vel @ R  # R^T v: Pinocchio's free-flyer velocity is base-frame
        v[3:6] = s.base_ang_vel @ R
        v[self._v_slice] = s.qd
        pin.computeJointJacobians(m, data, q)
        pin.updateFramePlacements(m, data)
        self.gravity = pin.computeGeneralizedGravity(m, data, q)[self._v_slice]
        oMf = data.oMf
        J_all, foot_pos = self._J_all, self.foot_pos
        for k, fid in enumerate(self.foot_ids):
            J_all[3 * k : 3 * k + 3] = pin.getFrameJacobian(m, data, fid, LWA)[:3]
            foot_pos[k] = oMf[fid].translation
        self.foot_vel = (J_all @ v).reshape(-1, 3)
        self.J_act = J_all[:, self._v_slice]
        self.R = R
        self.R_list = R_list
        self.hip_pos = s.base_pos + self.hip_base @ R.T
        self.com = s.base_pos + R @ self.com_base


def _as_slice(idx: list[int]) -> slice | list[int]:
    if idx and idx == list(range(idx[0], idx[0] + len(idx))):
        return slice(idx[0], idx[0] + len(idx))
    return idx
