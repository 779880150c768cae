"""Swing-foot reference: from the lift-off point to a (moving) touchdown target.

Horizontal motion is minimum-jerk, so the foot leaves and lands with zero horizontal velocity
relative to the world; height follows a bell of the given apex. The target may change during the
swing (foot placement is re-planned every tick); the reference then bends smoothly toward it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def swing_reference(
    p0: list[float], p1: list[float], phase: float, height_m: float, duration_s: float
) -> tuple[list[float], list[float]]:
    """Position and velocity of the swing foot.

    Args:
        p0: lift-off position ``[x, y, z]``, world, m.
        p1: touchdown target ``[x, y, z]``, world, m.
        phase: elapsed fraction of the swing, clipped to [0, 1].
        height_m: apex height above the straight line from ``p0`` to ``p1``.
        duration_s: nominal swing time, s.

    Returns:
        Position ``[x, y, z]`` (m) and velocity (m/s), world. Plain floats: this runs every
        tick for every swing leg, where numpy's per-call cost would dominate.
    """
    t = min(max(phase, 0.0), 1.0)
    u = 1.0 - t
    s = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    ds = 30.0 * t * t * u * u / duration_s
    bell = 64.0 * t**3 * u**3
    dbell = 64.0 * (3.0 * t * t * u**3 - 3.0 * t**3 * u * u) / duration_s
    pos = [a + s * (b - a) for a, b in zip(p0, p1, strict=True)]
    vel = [ds * (b - a) for a, b in zip(p0, p1, strict=True)]
    pos[2] += height_m * bell
    vel[2] += height_m * dbell
    return pos, vel
