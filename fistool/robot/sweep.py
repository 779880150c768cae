"""A leg's stance sweep (Def. 1): nodes = foot positions relative to the hip at constant height."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError, RobotModelError
from fistool.robot.ik import LegIK, reachable_x_range
from fistool.robot.leg import Leg
from fistool.robot.model import RobotModel

FloatArray = NDArray[np.float64]
SINGULAR_RATIO = 0.05  # sigma_min(J) / leg length below which a node is reported singular


def _ro(a: NDArray) -> NDArray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class LegSweep:
    """Nodes of one leg's sweep, sorted by increasing x.

    Attributes:
        leg: leg name.
        x: ``(N,)`` node foot x relative to the hip, base frame, m (ascending).
        y: lateral foot offset relative to the hip, m.
        height_m: hip height over the foot (the foot is at z = -height_m relative to the hip).
        q: ``(N, n)`` joint angles at each node, rad.
        jacobian: ``(N, 3, n)`` translational foot Jacobians on the leg joints, world-aligned.
        sigma_min: ``(N,)`` smallest singular value of the sagittal Jacobian, m.
        singular: ``(N,)`` whether the node is near a singular (straight-leg) configuration.
    """

    leg: str
    x: FloatArray
    y: float
    height_m: float
    q: FloatArray
    jacobian: FloatArray
    sigma_min: FloatArray
    singular: NDArray[np.bool_]

    def __post_init__(self) -> None:
        n = len(self.x)
        if self.q.shape[0] != n or self.jacobian.shape[:2] != (n, 3):
            raise ValueError("LegSweep arrays disagree on the number of nodes")
        for k in ("x", "q", "jacobian", "sigma_min", "singular"):
            object.__setattr__(self, k, _ro(getattr(self, k)))

    @property
    def spacing_m(self) -> float:
        """Internode distance delta, m."""
        return float(self.x[1] - self.x[0]) if len(self.x) > 1 else 0.0


def leg_sweep(
    robot: RobotModel,
    leg: Leg,
    n_nodes: int,
    height_m: float | None = None,
    x_limit_m: float | None = None,
) -> LegSweep:
    """Solve IK at ``n_nodes`` evenly spaced foot positions across the leg's reachable x range.

    The range is found from the joint limits (an injured, restricted leg sweeps less), and
    capped at ``|x| <= x_limit_m`` when given (a stance workspace short of full reach).

    Raises:
        ParameterError: ``n_nodes < 2``.
        RobotModelError: the leg cannot reach the height at all.
    """
    if n_nodes < 2:
        raise ParameterError("nodes", n_nodes, "an integer >= 2")
    h = robot.hip_height_m if height_m is None else float(height_m)
    ik = LegIK(robot.model, leg)
    x_min, x_max, q_min, q_max = reachable_x_range(ik, h, leg.q_standing)
    if x_limit_m is not None:
        if not x_limit_m > 0:
            raise ParameterError("sweep limit", x_limit_m, "a distance > 0 m")
        if x_min < -x_limit_m:
            x_min, q_min = (
                -x_limit_m,
                ik.solve(np.array([-x_limit_m, leg.foot_offset_y, -h]), q_min)[0],
            )
        if x_max > x_limit_m:
            x_max, q_max = (
                x_limit_m,
                ik.solve(np.array([x_limit_m, leg.foot_offset_y, -h]), q_max)[0],
            )
    if x_max - x_min <= 1e-3:
        raise RobotModelError(
            robot.name,
            f"leg {leg.name} has no stance sweep at a hip height of {h:.3f} m (foot range "
            f"{x_min:.4f}..{x_max:.4f} m); choose a smaller --hip-height",
        )
    xs = np.linspace(x_min, x_max, n_nodes)
    qs = np.empty((n_nodes, len(leg.joint_names)))
    Js = np.empty((n_nodes, 3, len(leg.joint_names)))
    q_prev = q_min
    for k, x in enumerate(xs):
        q, ok = ik.solve(np.array([x, leg.foot_offset_y, -h]), q_prev)
        if not ok and k == n_nodes - 1:
            q, ok = ik.solve(np.array([x, leg.foot_offset_y, -h]), q_max)
        if not ok:
            raise RobotModelError(
                robot.name, f"leg {leg.name}: IK failed at node x = {x:.4f} m inside its range"
            )
        qs[k], Js[k] = q, ik.jacobian(q)
        q_prev = q
    reach = max(float(np.hypot(x_min, h)), float(np.hypot(x_max, h)))
    sig = np.linalg.svd(Js[:, [0, 2], :], compute_uv=False)[:, -1]
    return LegSweep(
        leg=leg.name,
        x=xs,
        y=leg.foot_offset_y,
        height_m=h,
        q=qs,
        jacobian=Js,
        sigma_min=np.asarray(sig, dtype=float),
        singular=sig < SINGULAR_RATIO * reach,
    )
