"""Minkowski sums of convex polytopes and the mixed areas/volumes that make their measures cheap.

In the plane the area of a Minkowski sum is a quadratic form in mixed areas,
``A(sum_l s_l P_l) = sum_{l,m} s_l s_m V(P_l, P_m)`` with ``V(P, P) = A(P)``, and in space the
volume is a cubic form in mixed volumes, ``V(sum s_l P_l) = sum_{l,m,n} s_l s_m s_n
V(P_l, P_m, P_n)``. That is what lets the controller evaluate marginal utilities from tables
instead of recomputing sums every tick.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from fistool.geometry.polygon import drop_collinear

FloatArray = NDArray[np.float64]

# scipy.spatial is imported where a hull is taken, not here: importing it costs 0.5 s, and every
# simulation imports this module (through the controller) while only a table build takes hulls.


def _start_and_edges(P: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bottom-most (then left-most) vertex of a CCW polygon and its edges in CCW order from there."""
    k = np.lexsort((P[:, 0], P[:, 1]))[0]
    R = np.roll(P, -k, axis=0)
    if len(R) == 1:
        return R[0], np.zeros((0, 2))
    return R[0], np.roll(R, -1, axis=0) - R


def minkowski_sum_2d(polygons: Sequence[FloatArray]) -> FloatArray:
    """Minkowski sum of convex polygons by merging their edges sorted by angle.

    Args:
        polygons: convex polygons, each ``(N_k, 2)`` CCW vertices (points and segments allowed).

    Returns:
        ``(M, 2)`` CCW vertices of the sum; empty if any summand is empty.
    """
    polys = [np.asarray(P, dtype=float).reshape(-1, 2) for P in polygons]
    if not polys or any(len(P) == 0 for P in polys):
        return np.zeros((0, 2))
    starts, edges = zip(*(_start_and_edges(P) for P in polys), strict=True)
    origin = np.sum(starts, axis=0)
    E = np.concatenate(edges)
    E = E[np.abs(E).sum(axis=1) > 0]
    if len(E) == 0:
        return origin[None, :]
    ang = np.mod(np.arctan2(E[:, 1], E[:, 0]), 2 * np.pi)
    E = E[np.argsort(ang, kind="stable")]
    V = origin + np.concatenate([np.zeros((1, 2)), np.cumsum(E[:-1], axis=0)])
    return drop_collinear(V)


def scale_polytope(vertices: FloatArray, factor: float) -> FloatArray:
    """``X . dt`` of the paper: every vertex scaled by ``factor`` (> 0)."""
    return np.asarray(vertices, dtype=float) * factor


def mixed_area_matrix(polygons: Sequence[FloatArray], chunk: int = 256) -> FloatArray:
    """Mixed areas ``V(P_i, P_j)`` of every pair of convex polygons.

    Uses ``V(P, Q) = 1/2 sum_{edges e of Q} h_P(n_e) |e|`` with ``n_e`` the outward unit normal of e
    (and so ``V(P, P) = A(P)``); vectorised over all pairs.

    Args:
        polygons: n non-empty convex polygons, ``(N_k, 2)`` CCW vertices.

    Returns:
        ``(n, n)`` symmetric matrix, in the squared unit of the vertices.
    """
    polys = [np.asarray(P, dtype=float).reshape(-1, 2) for P in polygons]
    n = len(polys)
    vmax = max(len(P) for P in polys)
    X = np.empty((n, vmax, 2))
    W = np.zeros((n, vmax, 2))  # edge e=(ex,ey) -> (ey,-ex): outward normal times length
    for k, P in enumerate(polys):
        X[k, : len(P)] = P
        X[k, len(P) :] = P[0]  # padding with a repeated vertex leaves every max unchanged
        if len(P) >= 2:
            e = np.roll(P, -1, axis=0) - P
            W[k, : len(P), 0] = e[:, 1]
            W[k, : len(P), 1] = -e[:, 0]
    out = np.empty((n, n))
    for s in range(0, n, chunk):
        # h[i, j, e] = max_v X[i, v] . W[j, e]
        h = np.einsum("ivd,jed->ijve", X[s : s + chunk], W).max(axis=2)
        out[s : s + chunk] = 0.5 * h.sum(axis=2)
    return 0.5 * (out + out.T)


def hull_3d(points: FloatArray) -> tuple[FloatArray, float]:
    """Vertices and volume of the convex hull of 3D points (qhull); flat sets have volume 0."""
    from scipy.spatial import ConvexHull, QhullError

    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(P) < 4:
        return P, 0.0
    try:
        h = ConvexHull(P)
    except QhullError:
        return np.unique(P, axis=0), 0.0
    return P[h.vertices], float(h.volume)


def _facet_measure(P: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Outward unit normals ``(T, 3)`` and areas ``(T,)`` of the boundary of conv(P), as the
    triangles of its hull (a facet split into triangles is the same measure). A flat set has two
    faces, its plane's two normals, each with the set's area; lower-dimensional sets have none."""
    from scipy.spatial import ConvexHull, QhullError

    P = np.asarray(P, dtype=float).reshape(-1, 3)
    if len(P) >= 4:
        try:
            h = ConvexHull(P)
        except QhullError:
            pass
        else:
            T = P[h.simplices]
            cr = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
            area = 0.5 * np.linalg.norm(cr, axis=1)
            return h.equations[:, :3].copy(), area
    if len(P) < 3:
        return np.zeros((0, 3)), np.zeros(0)
    c = P - P.mean(axis=0)
    _, sv, Vt = np.linalg.svd(c, full_matrices=False)
    if sv[1] <= 1e-12 * max(sv[0], 1e-300):
        return np.zeros((0, 3)), np.zeros(0)
    Q = c @ Vt[:2].T
    try:
        a = float(ConvexHull(Q).volume)  # the area of a 2D hull
    except QhullError:
        return np.zeros((0, 3)), np.zeros(0)
    n = Vt[2]
    return np.array([n, -n]), np.array([a, a])


def mixed_volume_tensor(
    polytopes: Sequence[FloatArray], progress: Callable[[int, int], None] | None = None
) -> FloatArray:
    """Mixed volumes ``V(P_a, P_b, P_c)`` of every triple of 3D convex polytopes.

    ``V(A, K, K) = 1/3 sum_f h_A(n_f) area(f)`` over the facets f of K (``V(K, K, K)`` is K's
    volume), and polarisation over K = B + C gives
    ``V(A, B, C) = (V(A, B+C, B+C) - V(A, B, B) - V(A, C, C)) / 2``: one hull per pair.

    Args:
        polytopes: n non-empty convex polytopes, each ``(N_k, 3)`` vertices.
        progress: called as ``progress(pairs done, pairs)`` after each row of pair hulls.

    Returns:
        ``(n, n, n)`` tensor, symmetric in its three indices, in the cubed unit of the vertices.
    """
    polys = [np.asarray(P, dtype=float).reshape(-1, 3) for P in polytopes]
    n = len(polys)
    vmax = max(len(P) for P in polys)
    X = np.empty((n, vmax, 3))
    for k, P in enumerate(polys):
        X[k, : len(P)] = P
        X[k, len(P) :] = P[0]  # a repeated vertex leaves every support value unchanged

    def w(K: FloatArray) -> FloatArray:
        """``(n,)`` V(P_a, K, K) for every a."""
        normals, area = _facet_measure(K)
        if len(area) == 0:
            return np.zeros(n)
        h = np.einsum("avd,td->avt", X, normals).max(axis=1)  # (n, T) support values
        return (h @ area) / 3.0

    self_w = np.stack([w(P) for P in polys], axis=1)  # [a, b] = V(P_a, P_b, P_b)
    M = np.empty((n, n, n))
    for b in range(n):
        M[:, b, b] = self_w[:, b]
        for c in range(b + 1, n):
            S = (polys[b][:, None, :] + polys[c][None, :, :]).reshape(-1, 3)
            m = 0.5 * (w(S) - self_w[:, b] - self_w[:, c])
            M[:, b, c] = m
            M[:, c, b] = m
        if progress is not None:
            done = b * n - b * (b + 1) // 2 + (n - b - 1)  # pairs (b', c > b') for b' <= b
            progress(done, n * (n - 1) // 2)
    # Exact mixed volumes are fully symmetric; averaging the index orders spreads rounding evenly.
    return (
        M
        + M.transpose(1, 2, 0)
        + M.transpose(2, 0, 1)
        + M.transpose(0, 2, 1)
        + M.transpose(2, 1, 0)
        + M.transpose(1, 0, 2)
    ) / 6.0


def minkowski_sum_3d(polytopes: Sequence[FloatArray]) -> FloatArray:
    """Minkowski sum of 3D convex polytopes: hull of all vertex sums, folded pairwise.

    Args:
        polytopes: each ``(N_k, 3)`` vertices.

    Returns:
        ``(M, 3)`` vertices of the sum (hull vertices only).
    """
    polys = [np.asarray(P, dtype=float).reshape(-1, 3) for P in polytopes]
    if not polys or any(len(P) == 0 for P in polys):
        return np.zeros((0, 3))
    acc = polys[0]
    for P in polys[1:]:
        acc, _ = hull_3d((acc[:, None, :] + P[None, :, :]).reshape(-1, 3))
    return acc


def polytope_volume_3d(vertices: FloatArray) -> float:
    """Volume of the convex hull of ``(N, 3)`` vertices."""
    return hull_3d(vertices)[1]


def clip_halfspace_3d(vertices: FloatArray, a: FloatArray, b: float) -> FloatArray:
    """Vertices of ``conv(vertices) ∩ {x | a . x <= b}`` in 3D.

    The clipped hull is the hull of the kept vertices and of the points where hull edges (of its
    triangulated facets) cross the plane.
    """
    from scipy.spatial import ConvexHull, QhullError

    V = np.asarray(vertices, dtype=float).reshape(-1, 3)
    a = np.asarray(a, dtype=float)
    d = V @ a - b
    if np.all(d <= 0):
        return V
    if np.all(d > 0) or len(V) < 4:
        return V[d <= 0]
    try:
        simplices = ConvexHull(V).simplices
    except QhullError:
        return V[d <= 0]
    e = np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    di, dj = d[e[:, 0]], d[e[:, 1]]
    c = (di < 0) & (dj > 0) | (di > 0) & (dj < 0)
    t = di[c] / (di[c] - dj[c])
    X = V[e[c, 0]] + t[:, None] * (V[e[c, 1]] - V[e[c, 0]])
    return hull_3d(np.concatenate([V[d <= 0], X]))[0]
