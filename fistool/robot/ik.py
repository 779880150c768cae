"""Leg inverse kinematics: a foot position relative to its hip, in the base frame, to joint angles.

Damped least squares on the leg's own joints with the base level at the origin, clamped to the
joint limits, so a target outside the limits (or the leg's reach) is reported as unreachable.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fistool.robot.leg import Leg

FloatArray = NDArray[np.float64]
IK_TOL_M = 1e-6
_DAMPING = 1e-4
_MAX_STEP_RAD = 0.4
_DAMPING_EYE = _DAMPING * np.eye(3)


SEED_BEND_RAD = 0.5  # how far a seed bends one joint out of a singular (straight) start


def _solve3(A: FloatArray, b: FloatArray) -> FloatArray:
    """Solve a 3x3 system by Cramer's rule on Python floats (numpy's per-call overhead dominates)."""
    (a, b_, c), (d, e, f), (g, h, i) = A.tolist()
    r0, r1, r2 = b.tolist()
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b_ * co1 + c * co2
    x0 = r0 * co0 + b_ * (f * r2 - r1 * i) + c * (r1 * h - e * r2)
    x1 = a * (r1 * i - f * r2) + r0 * co1 + c * (d * r2 - r1 * g)
    x2 = a * (e * r2 - r1 * h) + b_ * (r1 * g - d * r2) + r0 * co2
    return np.array([x0, x1, x2]) / det


def leg_reach(model: pin.Model, leg: Leg) -> float:
    """Upper bound on the hip-to-foot distance: the sum of the leg's segment lengths, m."""
    joints = [model.getJointId(n) for n in leg.joint_names]
    seg = sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in joints[1:])
    foot = model.frames[model.getFrameId(leg.foot_frame)].placement.translation
    return seg + float(np.linalg.norm(foot))


class LegIK:
    """Reusable IK solver for one leg (keeps its Pinocchio data between calls)."""

    def __init__(self, model: pin.Model, leg: Leg) -> None:
        self.model = model
        self.leg = leg
        self.data = model.createData()
        self.fid = model.getFrameId(leg.foot_frame)
        self.q = pin.neutral(model)
        self.q[:7] = [0, 0, 0, 0, 0, 0, 1]
        self.qi = list(leg.q_idx)
        self.vi = list(leg.v_idx)
        self.parent = model.frames[self.fid].parentJoint
        self.placement = model.frames[self.fid].placement

    def foot_rel_hip(self, q_leg: FloatArray) -> FloatArray:
        """``(3,)`` foot position relative to the hip, base frame, m."""
        self.q[self.qi] = q_leg
        pin.forwardKinematics(self.model, self.data, self.q)
        pin.updateFramePlacement(self.model, self.data, self.fid)
        return np.asarray(self.data.oMf[self.fid].translation - self.leg.hip_base)

    def jacobian(self, q_leg: FloatArray) -> FloatArray:
        """``(3, n)`` translational foot Jacobian on the leg joints, world-aligned (base level)."""
        self.q[self.qi] = q_leg
        J = pin.computeFrameJacobian(
            self.model, self.data, self.q, self.fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.asarray(J[:3, self.vi])

    def solve(self, target: FloatArray, q0: FloatArray, iters: int = 60) -> tuple[FloatArray, bool]:
        """Joint angles putting the foot at ``target`` (``(3,)`` relative to the hip, m).

        Returns the solution and whether it is within ``IK_TOL_M`` of the target. From a
        singular start (a straight leg: the neutral posture of a URDF whose knee range holds
        0, e.g. a continuous joint) no step can shorten the leg, so the solve is tried again
        from that start with one joint bent by :data:`SEED_BEND_RAD`, each joint and sign in
        turn, last joint and negative first; the first that reaches the target wins.
        """
        q, ok = self._solve(target, q0, iters)
        if ok or not self._singular(
            np.clip(np.asarray(q0, dtype=float), self.leg.q_lower, self.leg.q_upper)
        ):
            return q, ok
        n = len(self.qi)
        for k in reversed(range(n)):
            for sign in (-1.0, 1.0):
                seed = np.array(q0, dtype=float)
                seed[k] += sign * SEED_BEND_RAD
                qs, oks = self._solve(target, seed, iters)
                if oks:
                    return qs, True
        return q, ok

    def _singular(self, q_leg: FloatArray) -> bool:
        s = np.linalg.svd(self.jacobian(q_leg), compute_uv=False)
        return bool(s[-1] < 1e-6 * max(s[0], 1e-12))

    def _solve(self, target: FloatArray, q0: FloatArray, iters: int) -> tuple[FloatArray, bool]:
        leg = self.leg
        q = np.clip(np.asarray(q0, dtype=float), leg.q_lower, leg.q_upper)
        best = np.inf
        for _ in range(iters):
            J, p = self._jacobian_and_position(q)
            err = target - p
            e2 = float(err @ err)
            if e2 < IK_TOL_M**2:
                return q, True
            if e2 > 0.98 * best and e2 > 1e-8:
                break  # no progress: out of reach or pinned on a limit
            best = min(best, e2)
            dq = J.T @ _solve3(J @ J.T + _DAMPING_EYE, err)
            step = float(np.abs(dq).max())
            if step > _MAX_STEP_RAD:
                dq *= _MAX_STEP_RAD / step
            q = np.clip(q + dq, leg.q_lower, leg.q_upper)
        err = target - self.foot_rel_hip(q)
        return q, float(err @ err) < IK_TOL_M**2

    def _jacobian_and_position(self, q_leg: FloatArray) -> tuple[FloatArray, FloatArray]:
        self.q[self.qi] = q_leg
        J = pin.computeFrameJacobian(
            self.model, self.data, self.q, self.fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        # computeFrameJacobian ran the forward kinematics; the joint placement is current.
        oMf = self.data.oMi[self.parent] * self.placement
        return np.asarray(J[:3, self.vi]), np.asarray(oMf.translation - self.leg.hip_base)


def solve_leg_ik(
    model: pin.Model, leg: Leg, target: FloatArray, q0: FloatArray
) -> tuple[FloatArray, bool]:
    """One-shot :meth:`LegIK.solve`."""
    return LegIK(model, leg).solve(np.asarray(target, dtype=float), q0)


def reachable_x_range(
    ik: LegIK, height_m: float, q0: FloatArray, step_m: float = 0.01, resolution_m: float = 2e-4
) -> tuple[float, float, FloatArray, FloatArray]:
    """Range of foot x (relative to the hip) reachable at constant height within joint limits.

    Walks outward from x = 0 by continuation (each solve warm-started from the last), then
    bisects the first failure down to ``resolution_m``.

    Returns:
        ``(x_min, x_max, q_at_x_min, q_at_x_max)``.
    """
    leg = ik.leg
    reach = leg_reach(ik.model, leg)

    def target(x: float) -> FloatArray:
        return np.array([x, leg.foot_offset_y, -height_m])

    q_center, ok = ik.solve(target(0.0), q0)
    if not ok:
        return 0.0, 0.0, q_center, q_center
    out = []
    for sign in (-1.0, 1.0):
        x_ok, q_ok = 0.0, q_center
        x = step_m
        while x <= reach + step_m:
            q, ok = ik.solve(target(sign * x), q_ok)
            if not ok:
                lo, hi = x_ok, x
                while hi - lo > resolution_m:
                    mid = 0.5 * (lo + hi)
                    qm, okm = ik.solve(target(sign * mid), q_ok)
                    if okm:
                        lo, q_ok = mid, qm
                    else:
                        hi = mid
                x_ok = lo
                break
            x_ok, q_ok = x, q
            x += step_m
        out.append((sign * x_ok, q_ok))
    (x_min, q_min), (x_max, q_max) = out
    return x_min, x_max, q_min, q_max


def max_hip_height(model: pin.Model, leg: Leg, resolution_m: float = 1e-3) -> float:
    """Largest hip height at which the foot can stand straight under the hip, m (bisection).

    The bisection starts from height 0; where low heights cannot be reached (a knee that
    cannot fold far enough, so half the reach already fails) it starts again from the height
    the starting posture stands at, which the leg reaches by definition.
    """
    ik = LegIK(model, leg)
    reach = leg_reach(model, leg)

    def bisect(lo: float, q: FloatArray) -> float:
        hi = reach
        while hi - lo > resolution_m:
            mid = 0.5 * (lo + hi)
            qm, ok = ik.solve(np.array([0.0, leg.foot_offset_y, -mid]), q)
            if ok:
                lo, q = mid, qm
            else:
                hi = mid
        return lo

    best = bisect(0.0, leg.q_standing)
    if best == 0.0:
        q0 = np.clip(leg.q_standing, leg.q_lower, leg.q_upper)
        depth = float(-ik.foot_rel_hip(q0)[2])
        if 0.0 < depth < reach:
            best = bisect(depth, q0)
    return best
