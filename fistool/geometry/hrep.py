"""Halfspace (H) to vertex (V) representation of bounded polytopes ``{x | A x <= b}``.

Two paths: :func:`hrep_to_vrep` runs cddlib on one polytope of any dimension (the reference);
:func:`vertices_2d_batched` and :func:`vertices_3d_batched` enumerate the vertices of many small
polytopes at once by intersecting every pair (triple) of constraint lines (planes) and keeping the
feasible points. The batched path is what the FIS precomputation uses; tests hold it to cdd.
"""

from __future__ import annotations

from itertools import combinations

import cdd
import numpy as np
from numpy.typing import NDArray

from fistool.errors import PolytopeError
from fistool.geometry.polygon import drop_collinear, order_ccw

FloatArray = NDArray[np.float64]


def normalize_rows(A: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Scale each row of ``A x <= b`` to a unit normal.

    Zero rows are dropped when ``b >= 0`` (always true); a zero row with ``b < 0`` makes the set
    empty, returned as the single infeasible row ``0 x <= -1``.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    norm = np.linalg.norm(A, axis=-1)
    zero = norm <= 1e-12 * max(1.0, float(norm.max(initial=0.0)))
    if np.any(zero & (b < 0)):
        return np.zeros((1, A.shape[1])), np.array([-1.0])
    keep = ~zero
    return A[keep] / norm[keep, None], b[keep] / norm[keep]


def check_vertices(A: FloatArray, b: FloatArray, V: FloatArray, tol: float = 1e-7) -> None:
    """Raise :class:`PolytopeError` if a vertex violates ``A v <= b`` by more than ``tol`` (relative)."""
    if len(V) == 0:
        return
    An, bn = normalize_rows(A, b)
    scale = max(1.0, float(np.abs(bn).max(initial=0.0)))
    viol = (V @ An.T - bn).max()
    if viol > tol * scale:
        raise PolytopeError(
            f"vertex enumeration is inconsistent: a vertex violates its H-representation by {viol:.3g}"
            " (ill-conditioned constraints; check the Jacobian and torque limits)"
        )


def hrep_to_vrep(A: FloatArray, b: FloatArray) -> FloatArray:
    """Vertices of the bounded polytope ``{x | A x <= b}`` with cddlib (floating point).

    Args:
        A: ``(m, d)`` constraint normals.
        b: ``(m,)`` offsets.

    Returns:
        ``(n, d)`` vertices; in 2D ordered counter-clockwise. ``n = 0`` for an empty set; lower
        dimensional sets return their extreme points.

    Raises:
        PolytopeError: the set is unbounded or cdd's output violates the H-representation.
    """
    An, bn = normalize_rows(A, b)
    d = An.shape[1]
    rows = np.hstack([bn[:, None], -An]).tolist()
    # cddlib in floating point can lose or invent vertices depending on the row order, so three
    # orders are run and the answer that the valid runs agree on most is kept.
    results: list[FloatArray] = []
    errors: list[str] = []
    for order in _ROW_ORDERS:
        try:
            V = _cdd_vertices(rows, d, order)
            check_vertices(An, bn, V)
            results.append(V)
        except PolytopeError as err:
            if "unbounded" in str(err):
                raise
            errors.append(str(err))
    if not results:
        raise PolytopeError(
            f"cddlib gave no consistent vertex set for a {len(bn)}x{d} H-representation "
            f"({errors[0]}); the constraints are ill-conditioned"
        )
    counts = [len(V) for V in results]
    V = results[max(range(len(results)), key=lambda k: (counts.count(counts[k]), counts[k]))]
    return order_ccw(V) if d == 2 else V


_ROW_ORDERS = (cdd.RowOrderType.MIN_INDEX, cdd.RowOrderType.MAX_CUTOFF, cdd.RowOrderType.MIX_CUTOFF)


def _cdd_vertices(rows: list[list[float]], d: int, order: cdd.RowOrderType) -> FloatArray:
    mat = cdd.matrix_from_array(rows, rep_type=cdd.RepType.INEQUALITY)
    try:
        gen = cdd.copy_generators(cdd.polyhedron_from_matrix(mat, row_order=order))
    except (RuntimeError, ValueError) as err:
        raise PolytopeError(f"cddlib failed: {err}") from err
    G = np.array(gen.array, dtype=float).reshape(-1, d + 1)
    if len(G) == 0:
        return np.zeros((0, d))
    if gen.lin_set or np.any(G[:, 0] == 0):
        raise PolytopeError(
            "the polytope is unbounded: add bounding constraints (e.g. a force cap)"
        )
    return G[:, 1:]


def _tol(b: FloatArray) -> FloatArray:
    return 1e-9 * np.maximum(1.0, np.abs(b).max(axis=-1))


def vertices_2d_batched(A: FloatArray, b: FloatArray) -> list[FloatArray]:
    """Vertices of many 2D polytopes at once.

    Args:
        A: ``(B, m, 2)`` constraint normals (rows need not be normalised).
        b: ``(B, m)`` offsets.

    Returns:
        B arrays ``(n_k, 2)`` of CCW vertices (``n_k`` may be 0, 1 or 2 for degenerate sets).
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    m = A.shape[1]
    i, j = np.array(list(combinations(range(m), 2))).T
    ai, aj, bi, bj = A[:, i], A[:, j], b[:, i], b[:, j]  # (B, P, 2), (B, P)
    det = ai[..., 0] * aj[..., 1] - ai[..., 1] * aj[..., 0]
    ok = np.abs(det) > 1e-12 * np.linalg.norm(ai, axis=-1) * np.linalg.norm(aj, axis=-1)
    safe = np.where(ok, det, 1.0)
    x = (bi * aj[..., 1] - bj * ai[..., 1]) / safe
    y = (ai[..., 0] * bj - aj[..., 0] * bi) / safe
    pts = np.stack([x, y], axis=-1)  # (B, P, 2)
    tol = _tol(b)[:, None, None]
    feas = ok & np.all(np.einsum("bpd,bmd->bpm", pts, A) <= b[:, None, :] + tol, axis=-1)
    # Order every batch element's points by angle about their mean, all at once.
    cnt = np.maximum(feas.sum(axis=1), 1)
    c = (pts * feas[..., None]).sum(axis=1) / cnt[:, None]  # (B, 2)
    ang = np.arctan2(pts[..., 1] - c[:, None, 1], pts[..., 0] - c[:, None, 0])
    ang = np.where(feas, ang, np.inf)
    order = np.argsort(ang, axis=1, kind="stable")
    pts = np.take_along_axis(pts, order[..., None], axis=1)
    feas = np.take_along_axis(feas, order, axis=1)
    # Points where several lines meet repeat: keep the first of each run of equal points.
    step = np.abs(np.diff(pts, axis=1, prepend=pts[:, -1:])).max(axis=-1)  # to the previous point
    prev_feas = np.roll(feas, 1, axis=1)
    first = np.zeros_like(feas)
    first[:, 0] = True
    keep = feas & (first | (step > 10 * tol[..., 0]) | ~prev_feas)
    out = []
    for k in range(len(A)):
        V = pts[k][keep[k]]
        if len(V) > 1 and np.abs(V[-1] - V[0]).max() <= 10 * tol[k, 0, 0]:
            V = V[:-1]  # the last run wraps onto the first
        out.append(V if len(V) < 3 else drop_collinear(V))
    return out


def vertices_3d_batched(A: FloatArray, b: FloatArray) -> list[FloatArray]:
    """Vertices of many 3D polytopes at once.

    Args:
        A: ``(B, m, 3)`` constraint normals.
        b: ``(B, m)`` offsets.

    Returns:
        B arrays ``(n_k, 3)`` of vertices, unordered, without duplicates.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    m = A.shape[1]
    idx = np.array(list(combinations(range(m), 3)))  # (T, 3)
    M = A[:, idx]  # (B, T, 3, 3)
    rhs = b[:, idx]  # (B, T, 3)
    det = np.linalg.det(M)
    scale = np.prod(np.linalg.norm(M, axis=-1), axis=-1)
    ok = np.abs(det) > 1e-10 * scale
    M = np.where(ok[..., None, None], M, np.eye(3))
    pts = np.linalg.solve(M, rhs[..., None])[..., 0]  # (B, T, 3)
    tol = _tol(b)[:, None, None]
    feas = ok & np.all(np.einsum("btd,bmd->btm", pts, A) <= b[:, None, :] + tol, axis=-1)
    # Drop repeats (several planes through one vertex): only the few feasible points are compared.
    out = []
    for k in range(len(A)):
        P = pts[k][feas[k]]
        if len(P) > 1:
            D = np.abs(P[:, None, :] - P[None, :, :]).max(axis=-1)
            P = P[~np.any(np.tril(D <= 10 * tol[k, 0, 0], -1), axis=1)]
        out.append(P)
    return out
