"""Leg kinematics of the whole robot for one tick: feet, hips, Jacobians and gravity torques.

Computed once per tick from the state with Pinocchio, and shared by the gait logic, the balance
QP and the swing controller.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fistool.control.state import RobotState
from fistool.kernel_entry import entry_on_first_call
from fistool.robot.model import RobotModel

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@numba.njit(cache=True)
def _pinocchio_state(
    base_pos: FloatArray,
    base_quat: FloatArray,
    lin_vel: FloatArray,
    ang_vel: FloatArray,
    q_act: FloatArray,
    qd_act: FloatArray,
    q_idx: IntArray,
    v_idx: IntArray,
    q: FloatArray,
    v: FloatArray,
    R: FloatArray,
) -> None:
    """Pinocchio's ``q``, ``v`` (free-flyer velocity in the base frame) and the base rotation
    ``R`` from a world-frame state, in place (``R`` as :func:`~fistool.control.state.
    quat_to_rows` writes it)."""
    w, x, y, z = base_quat[0], base_quat[1], base_quat[2], base_quat[3]
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    q[0], q[1], q[2] = base_pos[0], base_pos[1], base_pos[2]
    q[3], q[4], q[5], q[6] = x, y, z, w
    for i in range(q_idx.shape[0]):
        q[q_idx[i]] = q_act[i]
    for j in range(3):  # R^T v, R^T omega
        v[j] = lin_vel[0] * R[0, j] + lin_vel[1] * R[1, j] + lin_vel[2] * R[2, j]
        v[3 + j] = ang_vel[0] * R[0, j] + ang_vel[1] * R[1, j] + ang_vel[2] * R[2, j]
    for i in range(v_idx.shape[0]):
        v[v_idx[i]] = qd_act[i]


@numba.njit(cache=True)
def _foot_kinematics(
    J: FloatArray,
    supports: NDArray[np.bool_],
    v: FloatArray,
    v_idx: IntArray,
    foot_pos: FloatArray,
    base_pos: FloatArray,
    R: FloatArray,
    hip_base: FloatArray,
    com_base: FloatArray,
    J_all: FloatArray,
    J_act: FloatArray,
    foot_vel: FloatArray,
    hip_pos: FloatArray,
    com: FloatArray,
    foot_rel_com: FloatArray,
) -> None:
    """Per foot ``k`` at ``foot_pos[k]``: its translational Jacobian, world-aligned, from the
    joint Jacobians ``J`` (``(6, nv)``, world frame, at the origin) on the joints that support
    it (``supports[k]``), as Pinocchio's ``getFrameJacobian(LOCAL_WORLD_ALIGNED)`` forms it
    (``v - p x w`` per column); its velocity; the hips and the CoM from the base pose; the
    feet relative to the CoM."""
    n_legs, nv = supports.shape
    for k in range(n_legs):
        p0, p1, p2 = foot_pos[k, 0], foot_pos[k, 1], foot_pos[k, 2]
        r = 3 * k
        for j in range(nv):
            if supports[k, j]:
                w0, w1, w2 = J[3, j], J[4, j], J[5, j]
                J_all[r, j] = J[0, j] - (p1 * w2 - p2 * w1)
                J_all[r + 1, j] = J[1, j] - (p2 * w0 - p0 * w2)
                J_all[r + 2, j] = J[2, j] - (p0 * w1 - p1 * w0)
            else:
                J_all[r, j] = 0.0
                J_all[r + 1, j] = 0.0
                J_all[r + 2, j] = 0.0
        for i in range(3):
            acc = 0.0
            for j in range(nv):
                acc += J_all[r + i, j] * v[j]
            foot_vel[k, i] = acc
        for i in range(3):
            hip_pos[k, i] = base_pos[i] + (
                hip_base[k, 0] * R[i, 0] + hip_base[k, 1] * R[i, 1] + hip_base[k, 2] * R[i, 2]
            )
    for i in range(J_act.shape[0]):
        for j in range(v_idx.shape[0]):
            J_act[i, j] = J_all[i, v_idx[j]]
    for i in range(3):
        com[i] = base_pos[i] + (
            R[i, 0] * com_base[0] + R[i, 1] * com_base[1] + R[i, 2] * com_base[2]
        )
    for k in range(n_legs):
        for i in range(3):
            foot_rel_com[k, i] = foot_pos[k, i] - com[i]


class Kinematics:
    """Per-tick kinematic quantities of ``robot``.

    After :meth:`update` (every array is updated in place: copy what you keep):
        R: ``(3, 3)`` base orientation (``R_list``: the same as nested lists).
        foot_pos, foot_vel: ``(n_legs, 3)`` foot positions (m) and velocities (m/s), world.
        hip_pos: ``(n_legs, 3)`` hip positions, world, m.
        J_act: ``(3 n_legs, nj)`` translational foot Jacobians, world-aligned, stacked (feet in
            leg order) on the actuated joints; leg ``k``'s own joints are ``leg_cols[k]``.
        gravity: ``(nj,)`` joint torques holding the legs against gravity, N m.
        com: ``(3,)`` centre of mass, world, m.
        foot_rel_com: ``(n_legs, 3)`` feet relative to the CoM, world, m.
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
        self._q_slice = as_slice(self.act_q)
        self._v_slice = as_slice(self.act_v)

        self.foot_ids = [m.getFrameId(leg.foot_frame) for leg in robot.legs]
        # Live views of the feet's placements in ``data`` (Pinocchio updates them in place;
        # reading each back through its SE3 object cost 2.7 us a foot in the loop).
        self._foot_translations = [self.data.oMf[f].translation for f in self.foot_ids]
        self._J = self.data.J  # a live view as well (computeJointJacobians fills it)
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
        self._q_idx = np.array(self.act_q, dtype=np.intp)
        self._v_idx = np.array(self.act_v, dtype=np.intp)
        # Per foot, the velocity columns of the joints that move it (its Jacobian's support).
        self._supports = np.zeros((self.n_legs, m.nv), dtype=bool)
        for k, fid in enumerate(self.foot_ids):
            for j in m.supports[m.frames[fid].parentJoint]:
                jm = m.joints[j]
                if j > 0:
                    self._supports[k, jm.idx_v : jm.idx_v + jm.nv] = True
        self.J_act = np.zeros((3 * self.n_legs, len(self.act_v)))
        self.gravity = np.zeros(len(self.act_v))
        self.com = np.zeros(3)
        self.foot_rel_com = np.zeros((self.n_legs, 3))
        self._pinocchio_state = entry_on_first_call(self, "_pinocchio_state", _pinocchio_state)
        self._foot_kinematics = entry_on_first_call(self, "_foot_kinematics", _foot_kinematics)

    def update(self, s: RobotState) -> None:
        m, data = self.model, self.data
        q, v, R = self.q, self.v, self.R
        self._pinocchio_state(
            s.base_pos, s.base_quat, s.base_lin_vel, s.base_ang_vel, s.q, s.qd,
            self._q_idx, self._v_idx, q, v, R,
        )  # fmt: skip
        pin.computeJointJacobians(m, data, q)
        self.gravity = pin.computeGeneralizedGravity(m, data, q)[self._v_slice]
        pin.updateFramePlacements(m, data)
        foot_pos = self.foot_pos
        for k, p in enumerate(self._foot_translations):
            foot_pos[k] = p
        self._foot_kinematics(
            self._J, self._supports, v, self._v_idx, foot_pos, s.base_pos, R, self.hip_base,
            self.com_base, self._J_all, self.J_act, self.foot_vel, self.hip_pos, self.com,
            self.foot_rel_com,
        )  # fmt: skip
        self.R_list = R.tolist()


def as_slice(idx: Sequence[int]) -> slice | list[int]:
    """``idx`` as a slice where its indices are contiguous and increasing (the usual case:
    indexing by a slice is a view and costs less than fancy indexing), else as a list."""
    ids = [int(i) for i in idx]
    if ids and ids == list(range(ids[0], ids[0] + len(ids))):
        return slice(ids[0], ids[0] + len(ids))
    return ids
