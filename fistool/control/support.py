"""The support polygon of the stance feet, and the body sway that keeps the CoM inside it.

A force-controlled body over three feet can hold its attitude only while its CoM lies inside
their triangle: on an edge, the third foot is at its least force and the moment about that
edge is gone (go1 on split walkway 2, board legs standing and the belt legs stepping one at a
time: the balance QP met none of the roll moment it asked for, 1.8 N m short on average, and
the body leaned 0.047 rad towards the swinging side). :func:`support_sway` gives the smallest
horizontal shift that puts the CoM a margin inside the support, which the body PD adds to its
position error. Two feet or fewer make no polygon (a trot's diagonal support is dynamic) and
ask for no sway.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def _chain(
    xs: FloatArray, ys: FloatArray, start: int, stop: int, step: int,
    hx: FloatArray, hy: FloatArray, k: int, lo: int,
) -> int:  # fmt: skip
    """One pass of the monotone chain over ``range(start, stop, step)``: appends to the hull
    ``hx[:k], hy[:k]``, dropping points that do not turn counter-clockwise (never below
    ``lo`` points); returns the new length."""
    for i in range(start, stop, step):
        while (
            k >= lo
            and (hx[k - 1] - hx[k - 2]) * (ys[i] - hy[k - 2])
            - (hy[k - 1] - hy[k - 2]) * (xs[i] - hx[k - 2])
            <= 0.0
        ):
            k -= 1
        hx[k], hy[k] = xs[i], ys[i]
        k += 1
    return k


@numba.njit(cache=True)
def _hull(xs: FloatArray, ys: FloatArray, m: int, hx: FloatArray, hy: FloatArray) -> int:
    """Convex hull of the first ``m`` points (sorted in place), counter-clockwise into
    ``hx, hy`` (``2 m + 1`` long); returns its vertex count (monotone chain)."""
    for i in range(1, m):  # insertion sort by x, then y: a handful of feet
        j = i
        while j > 0 and (xs[j] < xs[j - 1] or (xs[j] == xs[j - 1] and ys[j] < ys[j - 1])):
            xs[j], xs[j - 1] = xs[j - 1], xs[j]
            ys[j], ys[j - 1] = ys[j - 1], ys[j]
            j -= 1
    # Integer arguments as int64, not literals: numba compiles _chain once per literal value.
    zero, one, two = np.int64(0), np.int64(1), np.int64(2)
    k = _chain(xs, ys, zero, m, one, hx, hy, zero, two)  # lower hull
    k = _chain(xs, ys, m - two, -one, -one, hx, hy, k, k + one)  # upper hull
    return max(k - 1, 1)


@numba.njit(cache=True)
def stance_hull(
    stance: NDArray[np.bool_], foot_pos: FloatArray
) -> tuple[FloatArray, FloatArray, int]:
    """The horizontal convex hull of the ``stance`` feet (``foot_pos`` ``(n, 3)``, world):
    vertex x, y counter-clockwise and their count (0 with fewer than three feet)."""
    n = foot_pos.shape[0]
    xs, ys = np.empty(n), np.empty(n)
    m = np.int64(0)  # not the literal 0, which numba would also compile _hull for
    for i in range(n):
        if stance[i]:
            xs[m], ys[m] = foot_pos[i, 0], foot_pos[i, 1]
            m += 1
    hx, hy = np.empty(2 * m + 1), np.empty(2 * m + 1)
    if m < 3:
        return hx, hy, 0
    return hx, hy, _hull(xs, ys, m, hx, hy)


@numba.njit(cache=True)
def support_sway(
    stance: NDArray[np.bool_], foot_pos: FloatArray, com: FloatArray, margin_m: float
) -> tuple[float, float]:
    """The smallest horizontal shift ``(sx, sy)`` (m, world) that puts ``com`` at least
    ``margin_m`` inside the convex hull of the ``stance`` feet (``foot_pos`` ``(n, 3)``,
    world); ``(0, 0)`` with the CoM that far inside already, or with fewer than three feet.

    Each hull edge, moved ``margin_m`` inward, is a half-plane the shifted CoM must lie in; the
    shifted CoM is the closest point of their intersection. If the margin leaves no room (a
    triangle thinner than twice the margin), the target is the hull's vertex centroid.
    """
    hx, hy, nv = stance_hull(stance, foot_pos)
    if nv < 3:
        return 0.0, 0.0
    # Inward unit normals and offsets: n . p >= b for p inside the shrunk polygon.
    nx, ny, b = np.empty(nv), np.empty(nv), np.empty(nv)
    for i in range(nv):
        ux, uy = hx[(i + 1) % nv] - hx[i], hy[(i + 1) % nv] - hy[i]
        ll = math.hypot(ux, uy)
        if ll == 0.0:
            return 0.0, 0.0
        nx[i], ny[i] = -uy / ll, ux / ll
        b[i] = nx[i] * hx[i] + ny[i] * hy[i] + margin_m
    inside = True
    for i in range(nv):
        if nx[i] * com[0] + ny[i] * com[1] < b[i] - 1e-12:
            inside = False
    if inside:
        return 0.0, 0.0
    # The closest point of the shrunk polygon lies on one of its edge lines (the projection
    # onto it) or at a corner (two lines' crossing): the nearest candidate inside them all.
    best, bx, by = math.inf, 0.0, 0.0
    for i in range(nv):
        for j in range(i, nv):
            if i == j:
                d = b[i] - (nx[i] * com[0] + ny[i] * com[1])
                px, py = com[0] + d * nx[i], com[1] + d * ny[i]
            else:
                det = nx[i] * ny[j] - ny[i] * nx[j]
                if abs(det) < 1e-12:
                    continue
                px = (b[i] * ny[j] - ny[i] * b[j]) / det
                py = (nx[i] * b[j] - b[i] * nx[j]) / det
            ok = True
            for k in range(nv):
                if nx[k] * px + ny[k] * py < b[k] - 1e-9:
                    ok = False
                    break
            dist = math.hypot(px - com[0], py - com[1])
            if ok and dist < best:
                best, bx, by = dist, px, py
    if best == math.inf:  # no room inside at this margin: the vertex centroid
        gx, gy = 0.0, 0.0
        for i in range(nv):
            gx += hx[i]
            gy += hy[i]
        return gx / nv - com[0], gy / nv - com[1]
    return bx - com[0], by - com[1]
