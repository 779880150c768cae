"""Explicit feasible impulse sets: pFIS by cumulative Minkowski sums (Sec. II-B, eq. 5).

Nodes of a sweep are sorted by increasing foot x. The forward-movement sweep (Def. 2) runs from a
node back to the rear workspace limit, so ``pFIS_fwd[i] = F_0 + ... + F_i``; the backward-movement
sweep (Def. 3) runs forward to the front limit, ``pFIS_bwd[i] = F_i + ... + F_{N-1}``.
The FIS is ``pFIS * dt`` with ``dt = delta / v_mean`` (delta the internode distance).

Positive/negative parts (the paper's ⊕/⊖) are the subsets with ``Fx >= 0`` / ``Fx <= 0``: a
positive impulse pushes the robot forward (+x), whatever the direction of movement.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError
from fistool.geometry import (
    clip_halfplane,
    clip_halfspace_3d,
    hull_3d,
    minkowski_sum_2d,
    minkowski_sum_3d,
    polygon_area,
)

FloatArray = NDArray[np.float64]
FORWARD, BACKWARD = 0, 1
DIRECTIONS = {"forward": FORWARD, "backward": BACKWARD}


def direction_index(direction: str | int) -> int:
    """0 for the forward-movement sweep, 1 for the backward one."""
    if direction in (FORWARD, BACKWARD):
        return int(direction)
    if isinstance(direction, str) and direction in DIRECTIONS:
        return DIRECTIONS[direction]
    raise ParameterError("direction", direction, "'forward' or 'backward'")


def cumulative_pfis(ffs: Sequence[FloatArray], direction: str | int) -> list[FloatArray]:
    """pFIS at every node of a sweep, by adding one FFS at a time.

    Args:
        ffs: N node FFSs in increasing-x order, each ``(V, d)`` vertices, N.
        direction: ``"forward"`` or ``"backward"`` movement.

    Returns:
        N pFIS vertex arrays, in node order, N (an impulse once multiplied by dt).
    """
    d = direction_index(direction)
    order = range(len(ffs)) if d == FORWARD else range(len(ffs) - 1, -1, -1)
    dims = np.asarray(ffs[0]).shape[1]
    out: list[FloatArray] = [np.zeros((0, dims))] * len(ffs)
    acc = None
    for k in order:
        F = np.asarray(ffs[k])
        if acc is None:
            acc = F
        elif dims == 2:
            acc = minkowski_sum_2d([acc, F])
        else:
            acc = minkowski_sum_3d([acc, F])
        out[k] = acc
    return out


def volume(vertices: FloatArray) -> float:
    """Area (2D) or volume (3D) of a convex set given by its vertices."""
    V = np.asarray(vertices)
    if V.shape[1] == 2:
        return polygon_area(V)
    return hull_3d(V)[1]


def positive_part(vertices: FloatArray) -> FloatArray:
    """The ⊕ subset: impulses with ``Fx >= 0``."""
    V = np.asarray(vertices)
    a = np.zeros(V.shape[1])
    a[0] = -1.0
    return clip_halfplane(V, a, 0.0) if V.shape[1] == 2 else clip_halfspace_3d(V, a, 0.0)


def negative_part(vertices: FloatArray) -> FloatArray:
    """The ⊖ subset: impulses with ``Fx <= 0``."""
    V = np.asarray(vertices)
    a = np.zeros(V.shape[1])
    a[0] = 1.0
    return clip_halfplane(V, a, 0.0) if V.shape[1] == 2 else clip_halfspace_3d(V, a, 0.0)


def combined_fis(
    pfis: Sequence[FloatArray], dt: Sequence[float] | FloatArray | float
) -> FloatArray:
    """Minkowski sum of several legs' FIS, ``sum_l pFIS_l * dt_l`` (explicit; slow path)."""
    scales = np.broadcast_to(np.asarray(dt, dtype=float), (len(pfis),))
    parts = [np.asarray(P) * s for P, s in zip(pfis, scales, strict=True)]
    if parts[0].shape[1] == 2:
        return minkowski_sum_2d(parts)
    return minkowski_sum_3d(parts)
