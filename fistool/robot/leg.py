"""One leg of a robot: its joint chain, limits and standing posture (a value, no Pinocchio).

Kept apart from :mod:`fistool.robot.model` (which builds legs from a URDF) so that the IK, the
sweep and the tables can use it without importing the loader."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def readonly(a: FloatArray) -> FloatArray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Leg:
    """One leg: the joint chain from the base to a foot frame.

    Attributes:
        name: fistool's leg name (``LF``, ``RF``, ``LH``, ``RH``, ...).
        foot_frame: Pinocchio frame name of the foot (its origin is the contact point).
        joint_names: actuated joints from base to foot.
        q_idx, v_idx: indices of those joints in the configuration and velocity vectors.
        hip_base: ``(3,)`` origin of the leg's first joint in the base frame, m.
        torque_lower, torque_upper: ``(n,)`` joint torque limits, N m.
        q_lower, q_upper: ``(n,)`` joint position limits, rad (or m).
        q_standing: ``(n,)`` joint positions of the standing posture.
        foot_offset_y: lateral foot position relative to the hip at standing, m (base frame).
        neighbours: names of the neighbouring legs (Sec. III-B, footnote 4).
    """

    name: str
    foot_frame: str
    joint_names: tuple[str, ...]
    q_idx: tuple[int, ...]
    v_idx: tuple[int, ...]
    hip_base: FloatArray
    torque_lower: FloatArray
    torque_upper: FloatArray
    q_lower: FloatArray
    q_upper: FloatArray
    q_standing: FloatArray
    foot_offset_y: float
    neighbours: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for key in ("torque_lower", "torque_upper", "q_lower", "q_upper", "q_standing"):
            arr = readonly(getattr(self, key))
            if arr.shape != (n,):
                raise ValueError(f"Leg.{key} must have shape ({n},), got {arr.shape}")
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "hip_base", readonly(self.hip_base))
