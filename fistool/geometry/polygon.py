"""Convex polygons as ``(N, 2)`` arrays of vertices in counter-clockwise order.

Degenerate polygons are results, not errors: ``N = 0`` is the empty set, ``N = 1`` a point and
``N = 2`` a segment (its two end points).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def polygon_area(vertices: FloatArray) -> float:
    """Area of a polygon, ``(N, 2)`` CCW vertices; 0 for points and segments (shoelace formula)."""
    V = np.asarray(vertices, dtype=float)
    if len(V) < 3:
        return 0.0
    x, y = V[:, 0], V[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def order_ccw(points: FloatArray, tol: float = 1e-9) -> FloatArray:
    """Order the extreme points of a convex set counter-clockwise, dropping duplicates.

    Args:
        points: ``(N, 2)`` points known to be the vertices of a convex polygon (possibly repeated).
        tol: relative distance below which two points are one.

    Returns:
        ``(M, 2)`` CCW vertices.
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(P) <= 1:
        return P
    # The mean of (possibly repeated) vertices lies in their hull, so angles about it order them.
    c = P.mean(axis=0)
    ang = np.arctan2(P[:, 1] - c[1], P[:, 0] - c[0])
    P = P[np.argsort(ang, kind="stable")]
    P = drop_repeats(P, tol)
    if len(P) <= 2:
        return P
    return drop_collinear(P, tol)


def drop_repeats(V: FloatArray, tol: float = 1e-9) -> FloatArray:
    """Remove consecutive (cyclically) coincident vertices of an ordered polygon."""
    if len(V) <= 1:
        return V
    scale = tol * max(1.0, float(np.abs(V).max()))
    step = np.abs(np.diff(V, axis=0, append=V[:1])).max(axis=1)
    keep = step > scale
    if not keep.any():
        return V[:1]
    return V[keep]


def drop_collinear(V: FloatArray, tol: float = 1e-9) -> FloatArray:
    """Remove vertices of a CCW polygon that lie on the segment between their neighbours."""
    V = np.asarray(V, dtype=float)
    if len(V) < 3:
        return V
    prev = np.roll(V, 1, axis=0)
    nxt = np.roll(V, -1, axis=0)
    e1 = V - prev
    e2 = nxt - V
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    keep = (cross > tol * np.maximum(scale, 1e-300)) & (np.linalg.norm(e2, axis=1) > 0)
    out = V[keep]
    if len(out) < 3:
        # Everything collinear: a segment between the two points farthest apart.
        d = V[:, None, :] - V[None, :, :]
        i, j = np.unravel_index(np.argmax((d**2).sum(-1)), (len(V), len(V)))
        return V[[min(i, j), max(i, j)]]
    return out


def support(vertices: FloatArray, directions: FloatArray) -> FloatArray:
    """Support function ``h_P(u) = max_{v in P} u . v``.

    Args:
        vertices: ``(N, 2)`` (or ``(N, 3)``) vertices of P, N >= 1.
        directions: ``(K, 2)`` (or ``(K, 3)``) directions u.

    Returns:
        ``(K,)`` support values.
    """
    V = np.asarray(vertices, dtype=float)
    U = np.atleast_2d(np.asarray(directions, dtype=float))
    return (U @ V.T).max(axis=1)


def edge_normals(vertices: FloatArray) -> FloatArray:
    """Outward unit normals of the edges of a CCW polygon, ``(N, 2)``; empty for points."""
    V = np.asarray(vertices, dtype=float)
    if len(V) < 2:
        return np.zeros((0, 2))
    e = np.roll(V, -1, axis=0) - V
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    length = np.linalg.norm(n, axis=1)
    return n[length > 0] / length[length > 0, None]


def clip_halfplane(vertices: FloatArray, a: FloatArray, b: float) -> FloatArray:
    """Intersection of a convex CCW polygon with the half-plane ``a . x <= b``.

    Args:
        vertices: ``(N, 2)`` CCW vertices.
        a: ``(2,)`` half-plane normal.
        b: offset.

    Returns:
        ``(M, 2)`` CCW vertices of the clipped polygon (possibly empty or degenerate).
    """
    V = np.asarray(vertices, dtype=float)
    if len(V) == 0:
        return V
    d = V @ np.asarray(a, dtype=float) - b
    if len(V) == 1:
        return V if d[0] <= 0 else V[:0]
    nxt = np.roll(V, -1, axis=0)
    dn = np.roll(d, -1)
    cross = (d < 0) & (dn > 0) | (d > 0) & (dn < 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(cross, d / (d - dn), 0.0)
    inter = V + t[:, None] * (nxt - V)
    # Interleave [vertex_i, crossing_i] and keep what belongs to the clipped polygon.
    cand = np.stack([V, inter], axis=1).reshape(-1, 2)
    keep = np.stack([d <= 0, cross], axis=1).reshape(-1)
    out = drop_repeats(cand[keep])
    return drop_collinear(out) if len(out) >= 3 else out


def contains(vertices: FloatArray, points: FloatArray, tol: float = 1e-9) -> NDArray[np.bool_]:
    """Whether each point lies in the convex polygon (boundary included), by explicit edge tests.

    Args:
        vertices: ``(N, 2)`` CCW vertices, N >= 3.
        points: ``(K, 2)`` query points.

    Returns:
        ``(K,)`` booleans.
    """
    V = np.asarray(vertices, dtype=float)
    X = np.atleast_2d(np.asarray(points, dtype=float))
    e = np.roll(V, -1, axis=0) - V  # (N, 2)
    rel = X[:, None, :] - V[None, :, :]  # (K, N, 2)
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    scale = tol * max(1.0, float(np.abs(V).max()))
    return np.all(cross >= -scale * np.linalg.norm(e, axis=1)[None, :], axis=1)
