"""What the controller sees and is asked to do: the robot state and the velocity command.

Everything is in SI units and in the world frame (z up, x forward) unless a name says otherwise.
Joint vectors list the actuated joints in Pinocchio's velocity order (the robot's leg order, each
leg from hip to foot for the bundled robots).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

STANCE = "stance"
SWING = "swing"


@dataclass
class RobotState:
    """One tick's state estimate.

    Attributes:
        t_s: time, s.
        base_pos: ``(3,)`` base origin, world, m.
        base_quat: ``(4,)`` base orientation, world, ``(w, x, y, z)``.
        base_lin_vel: ``(3,)`` base origin velocity, world, m/s.
        base_ang_vel: ``(3,)`` base angular velocity, world, rad/s.
        q, qd: ``(nj,)`` actuated joint positions (rad) and velocities (rad/s).
        foot_contact: ``(n_legs,)`` foot contact switches, in the robot's leg order.
    """

    t_s: float
    base_pos: FloatArray
    base_quat: FloatArray
    base_lin_vel: FloatArray
    base_ang_vel: FloatArray
    q: FloatArray
    qd: FloatArray
    foot_contact: NDArray[np.bool_]


@dataclass(frozen=True)
class Command:
    """Desired body velocity over the world, in the heading (yaw-only) frame.

    Attributes:
        vx_mps: forward speed, m/s.
        vy_mps: leftward speed, m/s.
        yaw_rate_rps: yaw rate, rad/s.
    """

    vx_mps: float = 0.0
    vy_mps: float = 0.0
    yaw_rate_rps: float = 0.0


def quat_to_rows(q: FloatArray) -> list[list[float]]:
    """Rows of the rotation matrix of a unit quaternion ``(w, x, y, z)`` (plain floats)."""
    w, x, y, z = q.tolist()
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def yaw_of(R: FloatArray) -> float:
    """Heading angle of a rotation matrix, rad."""
    return float(np.arctan2(R[1, 0], R[0, 0]))
