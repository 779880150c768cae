"""Swing-foot reference: from the lift-off point to a (moving) touchdown target.

Horizontal motion is minimum-jerk, so the foot leaves and lands with zero horizontal velocity
relative to the world; height follows a bell of the given apex. The target may change during the
swing (foot placement is re-planned every tick); the reference then bends smoothly toward it.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Once a swing has run its time and the foot has not found the ground, the reference keeps
#: reaching down at this speed, m/s (ground lower than expected).
REACH_DOWN_MPS = 0.5


@numba.njit(cache=True)
def swing_reference(
    p0: FloatArray, p1: FloatArray, phase: float, height_m: float, duration_s: float
) -> tuple[FloatArray, FloatArray]:
    """Position and velocity of the swing foot.

    Args:
        p0: ``(3,)`` lift-off position, world, m.
        p1: ``(3,)`` touchdown target, world, m.
        phase: elapsed fraction of the swing, clipped to [0, 1].
        height_m: apex height above the straight line from ``p0`` to ``p1``.
        duration_s: nominal swing time, s.

    Returns:
        ``(3,)`` position (m) and ``(3,)`` velocity (m/s), world.
    """
    t = min(max(phase, 0.0), 1.0)
    u = 1.0 - t
    s = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    ds = 30.0 * t * t * u * u / duration_s
    t3, u3 = t * t * t, u * u * u
    bell = 64.0 * t3 * u3
    dbell = 64.0 * (3.0 * t * t * u3 - 3.0 * t3 * u * u) / duration_s
    pos = np.empty(3)
    vel = np.empty(3)
    for i in range(3):
        pos[i] = p0[i] + s * (p1[i] - p0[i])
        vel[i] = ds * (p1[i] - p0[i])
    pos[2] += height_m * bell
    vel[2] += height_m * dbell
    return pos, vel


@numba.njit(cache=True)
def swing_force(
    p0: FloatArray,
    p1: FloatArray,
    phase: float,
    height_m: float,
    duration_s: float,
    kp: float,
    kd: float,
    foot_pos: FloatArray,
    foot_vel: FloatArray,
) -> FloatArray:
    """``(3,)`` Cartesian PD force on a swing foot at ``foot_pos`` (m), ``foot_vel`` (m/s)
    toward :func:`swing_reference` (N, world); past the swing's end (``phase > 1``) the
    reference keeps reaching down at :data:`REACH_DOWN_MPS`."""
    p_ref, v_ref = swing_reference(p0, p1, phase, height_m, duration_s)
    if phase > 1.0:  # ground lower than expected: keep reaching down
        p_ref[2] -= (phase - 1.0) * duration_s * REACH_DOWN_MPS
        v_ref[2] = -REACH_DOWN_MPS
    out = np.empty(3)
    for i in range(3):
        out[i] = kp * (p_ref[i] - foot_pos[i]) + kd * (v_ref[i] - foot_vel[i])
    return out


@numba.njit(cache=True)
def swing_forces(
    swing: NDArray[np.bool_],
    liftoff_pos: FloatArray,
    target: FloatArray,
    since_s: FloatArray,
    t: float,
    swing_time_s: float,
    swing_scale: FloatArray,
    height_m: float,
    kp: float,
    kd: FloatArray,
    foot_pos: FloatArray,
    foot_vel: FloatArray,
    out: FloatArray,
) -> None:
    """:func:`swing_force` of every swinging leg ``k`` into ``out[k]`` (zero on the others),
    all ``(n_legs, 3)`` in leg order: its swing from ``liftoff_pos[k]`` to ``target[k]``,
    begun at ``since_s[k]``, lasting ``swing_time_s * swing_scale[k]`` (s), with gains ``kp``
    and ``kd[k]``."""
    for k in range(swing.shape[0]):
        if not swing[k]:
            out[k, 0] = out[k, 1] = out[k, 2] = 0.0
            continue
        Tk = swing_time_s * swing_scale[k]
        f = swing_force(
            liftoff_pos[k], target[k], (t - since_s[k]) / Tk, height_m, Tk, kp, kd[k],
            foot_pos[k], foot_vel[k],
        )  # fmt: skip
        out[k, 0], out[k, 1], out[k, 2] = f[0], f[1], f[2]
