"""Per-tick FIS queries from the precomputed tables: U, U* and (2D) impulse membership.

A foot between nodes i and i+1 (fraction t) has the pFIS ``(1 - t) P_i + t P_{i+1}``, the
Minkowski interpolation of the node sets (for both sweep directions, since consecutive pFIS differ
by one node FFS). Mixed area is Minkowski-bilinear, so the mixed area of two legs' interpolated
pFIS is the bilinear interpolation of a cumulative-sum table, and the area of a combination
``sum_l dt_l P_l(x_l)`` is ``w^T C w`` over the table rows of the two bracketing nodes of each leg.
In 3D the volume is the cubic form ``sum C[r, s, u] w_r w_s w_u`` of the mixed-volume tensor.
Support functions are Minkowski-additive, so membership (2D) is a lerp and a min.

"Volume" follows the paper: the area of a 2D set, the volume of a 3D one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError
from fistool.fis.tables import MAX_MIXED_3D, FISTables

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class QueryResult:
    """One tick's answer.

    Attributes:
        utility: ``(L,)`` U per leg (eq. 7), clipped to [0, 1] (a foot ahead of its touchdown
            point has all of its FIS left); NaN for legs not in stance.
        marginal_utility: ``(L,)`` U* per leg (eq. 6) among the stance legs; NaN off stance.
        inside: whether the desired impulse lies in the combined FIS (None if none asked).
        margin_Ns: signed distance of the impulse to the nearest edge line of the combined FIS,
            N s (the Chebyshev radius around it when inside; negative outside).
        combined_volume: area (2D, (N s)^2) or volume (3D, (N s)^3) of the combined FIS of the
            stance legs.
    """

    utility: FloatArray
    marginal_utility: FloatArray
    inside: bool | None
    margin_Ns: float | None
    combined_volume: float


def _cum(M: FloatArray, axis: int, forward: bool) -> FloatArray:
    if forward:
        return np.cumsum(M, axis=axis)
    return np.flip(np.cumsum(np.flip(M, axis=axis), axis=axis), axis=axis)


# --- compiled per-tick kernels ------------------------------------------------------------------
# The per-tick path runs 500 times a second inside the controller on 4-6 legs, where numpy's
# per-call overhead (~1 us) dominates and Python floats cost ~100 ns an operation: numba compiles
# these (cached on disk, so a process pays the compilation once per install). The FISQuery methods
# below are their Python interface; the scheduler's compiled tick calls them directly.


@numba.njit(cache=True)
def table_row(
    x0: FloatArray, delta: FloatArray, N: int, L: int, l: int, x: float, d: int
) -> tuple[int, float]:
    """Lower row of leg ``l``'s table in sweep direction ``d`` for a foot at ``x`` (m, relative
    to the hip), and the fraction toward the next node; clamped to the sweep."""
    top = N - 1.0
    f = (x - x0[l]) / delta[l]
    f = 0.0 if f < 0.0 else (top if f > top else f)
    i = int(f) if f < top else N - 2
    return (d * L + l) * N + i, f - i


@numba.njit(cache=True)
def stance_rows(
    x0: FloatArray,
    delta: FloatArray,
    N: int,
    stance: NDArray[np.bool_],
    x: FloatArray,
    direction: NDArray[np.int64],
    dt: FloatArray,
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
    """The stance legs, and the table rows ``R`` with weights ``w`` of their FIS: stance leg k
    is ``w[k] P_R[k] + w[S + k] P_R[S + k]`` (its two bracketing nodes, times its dt)."""
    L = len(stance)
    legs = np.flatnonzero(stance)
    S = len(legs)
    R = np.empty(2 * S, dtype=np.int64)
    w = np.empty(2 * S)
    for k in range(S):
        l = legs[k]
        r, t = table_row(x0, delta, N, L, l, x[l], direction[l])
        R[k], R[S + k] = r, r + 1
        w[S + k] = t * dt[l]
        w[k] = dt[l] - w[S + k]
    return legs, R, w


@numba.njit(cache=True)
def utilities_kernel(
    C: FloatArray,
    x0: FloatArray,
    delta: FloatArray,
    N: int,
    stance: NDArray[np.bool_],
    x: FloatArray,
    touchdown_x: FloatArray,
    direction: NDArray[np.int64],
    dt: FloatArray,
    U: FloatArray,
    Us: FloatArray,
) -> float:
    """U and U* of the stance legs into ``U``, ``Us`` (NaN elsewhere); returns the combined area.

    Arguments as :meth:`FISQuery.evaluate`, all ``(L,)``; ``C`` the cumulative mixed-area table.
    """
    L = len(stance)
    U[:] = np.nan
    Us[:] = np.nan
    legs, R, w = stance_rows(x0, delta, N, stance, x, direction, dt)
    S = len(legs)
    if S == 0:
        return 0.0
    wy = np.empty(2 * S)  # each row's share of w^T C w
    total = 0.0
    for i in range(2 * S):
        acc = 0.0
        for j in range(2 * S):
            acc += C[R[i], R[j]] * w[j]
        wy[i] = w[i] * acc
        total += wy[i]
    for k in range(S):
        l = legs[k]
        a, b, r = w[k], w[S + k], R[k]
        own = a * a * C[r, r] + 2.0 * a * b * C[r, r + 1] + b * b * C[r + 1, r + 1]
        rest = (total - 2.0 * (wy[k] + wy[S + k]) + own) / total if total > 0 else 1.0
        Us[l] = min(max(1.0 - rest, 0.0), 1.0)  # a fraction; rounding strays past 1 by 1e-16
        r0, t0 = table_row(x0, delta, N, L, l, touchdown_x[l], direction[l])
        ref = (
            (1 - t0) ** 2 * C[r0, r0]
            + 2 * (1 - t0) * t0 * C[r0, r0 + 1]
            + t0 * t0 * C[r0 + 1, r0 + 1]
        )  # A(P_l(x_touchdown))
        # Bounded: a foot ahead of where it landed (it slid, or a sweep's end clamps the
        # table) still has at most all of its FIS to give.
        U[l] = min(max(own / (dt[l] * dt[l]) / ref, 0.0), 1.0) if ref > 0 else 0.0
    return total


@numba.njit(cache=True)
def _gather(C: FloatArray, R: NDArray[np.int64]) -> FloatArray:
    """``C[R_i, R_j, R_k]`` for every entry triple: the ``(n, n, n)`` block of the tensor the
    stance rows span, read once for all of a tick's sums (the whole tensor is MBs)."""
    n = len(R)
    G = np.empty((n, n, n))
    for i in range(n):
        for j in range(n):
            for k in range(n):
                G[i, j, k] = C[R[i], R[j], R[k]]
    return G


@numba.njit(cache=True)
def _cubic(G: FloatArray, w: FloatArray, skip: int | np.int64) -> float:
    """``sum G[i, j, k] w_i w_j w_k`` over the entries of every stance leg but ``skip`` (``G``
    from :func:`_gather`; the :func:`stance_rows` layout: entries m and S + m are stance leg
    m's; -1 skips none)."""
    n = len(w)
    S = n // 2
    acc = 0.0
    for i in range(n):
        if skip >= 0 and (i == skip or i == skip + S):  # (i % S == skip, without a division)
            continue
        for j in range(n):
            if skip >= 0 and (j == skip or j == skip + S):
                continue
            wij = w[i] * w[j]
            for k in range(n):
                if skip < 0 or (k != skip and k != skip + S):
                    acc += G[i, j, k] * wij * w[k]
    return acc


@numba.njit(cache=True)
def _cubic_pair(C: FloatArray, r: int, a: float, b: float) -> float:
    """Volume of ``a P_r + b P_{r+1}`` from the mixed-volume tensor."""
    return (
        a * a * a * C[r, r, r]
        + 3.0 * a * a * b * C[r, r, r + 1]
        + 3.0 * a * b * b * C[r, r + 1, r + 1]
        + b * b * b * C[r + 1, r + 1, r + 1]
    )


@numba.njit(cache=True)
def utilities_kernel_3d(
    C: FloatArray,
    x0: FloatArray,
    delta: FloatArray,
    N: int,
    stance: NDArray[np.bool_],
    x: FloatArray,
    touchdown_x: FloatArray,
    direction: NDArray[np.int64],
    dt: FloatArray,
    U: FloatArray,
    Us: FloatArray,
) -> float:
    """:func:`utilities_kernel` on 3D tables (``C`` the cumulative mixed-volume tensor);
    returns the combined volume."""
    L = len(stance)
    U[:] = np.nan
    Us[:] = np.nan
    legs, R, w = stance_rows(x0, delta, N, stance, x, direction, dt)
    S = len(legs)
    if S == 0:
        return 0.0
    G = _gather(C, R)
    total = _cubic(G, w, np.int64(-1))  # int64, not the literal -1: one compile of _cubic
    for k in range(S):
        l = legs[k]
        rest = _cubic(G, w, k)
        Us[l] = min(max(1.0 - rest / total, 0.0), 1.0) if total > 0 else 0.0
        own = _cubic_pair(C, R[k], w[k], w[S + k])
        r0, t0 = table_row(x0, delta, N, L, l, touchdown_x[l], direction[l])
        ref = _cubic_pair(C, r0, 1.0 - t0, t0)  # V(P_l(x_touchdown))
        U[l] = min(max(own / (dt[l] ** 3) / ref, 0.0), 1.0) if ref > 0 else 0.0
    return total


@numba.njit(cache=True)
def add_support(
    H: FloatArray,
    x0: FloatArray,
    delta: FloatArray,
    N: int,
    L: int,
    l: int,
    x: float,
    weight: float,
    direction: int,
    out: FloatArray,
) -> None:
    """Add ``weight`` times the support values of leg ``l``'s pFIS at ``x`` to ``out`` (N s)."""
    r, f = table_row(x0, delta, N, L, l, x, direction)
    a, b = weight * (1.0 - f), weight * f
    for j in range(H.shape[1]):
        out[j] += a * H[r, j] + b * H[r + 1, j]


@numba.njit(cache=True)
def support_sum_kernel(
    H: FloatArray,
    x0: FloatArray,
    delta: FloatArray,
    N: int,
    L: int,
    legs: NDArray[np.int64],
    x: FloatArray,
    weight: FloatArray,
    direction: int,
    out: FloatArray,
) -> None:
    """Add the support values of ``sum w pFIS_l(x)`` over the entries to ``out`` (``(K,)``, N s)."""
    for e in range(len(legs)):
        add_support(H, x0, delta, N, L, legs[e], x[e], weight[e], direction, out)


class FISQuery:
    """Fast per-tick queries on the tables.

    Rows of the internal tables are ``r = (d * L + l) * N + i`` for sweep direction d
    (0 forward, 1 backward), leg l and node i. On 3D tables U and U* come from volumes and
    there is no membership test (the recovery rule works in the sagittal plane).
    """

    def __init__(self, tables: FISTables) -> None:
        self.tables = tables
        # (R, R) cumulative mixed areas (2D) or (R, R, R) mixed volumes (3D), R = 2 L N.
        self.C: FloatArray
        L, N = len(tables.legs), tables.n_nodes
        self.L, self.N = L, N
        self.dims = tables.dims
        if self.dims == 3:
            if tables.mixed.size == 0:
                raise ParameterError(
                    "nodes",
                    N,
                    f"at most {MAX_MIXED_3D // L} nodes per leg for per-tick 3D queries on "
                    f"{L} legs (the mixed-volume tensor grows as (legs x nodes)^3)",
                )
            M3 = tables.mixed.reshape(L, N, L, N, L, N)
            # C[d1, l, i, d2, m, j, d3, o, k] = V(pFIS^{d1}_l[i], pFIS^{d2}_m[j], pFIS^{d3}_o[k])
            C3 = np.empty((2, L, N, 2, L, N, 2, L, N))
            for d1 in (0, 1):
                A = _cum(M3, 1, d1 == 0)
                for d2 in (0, 1):
                    B = _cum(A, 3, d2 == 0)
                    for d3 in (0, 1):
                        C3[d1, :, :, d2, :, :, d3] = _cum(B, 5, d3 == 0)
            R = 2 * L * N
            self.C = C3.reshape(R, R, R)
            self.H = np.zeros((R, 0))
            self.normals = np.zeros((0, 3))
            self.x0 = np.array(tables.x[:, 0])
            self.delta = np.array(tables.spacing_m)
            return
        M = tables.mixed.reshape(L, N, L, N)
        # C[d1, l, i, d2, m, j] = V(pFIS^{d1}_l[i], pFIS^{d2}_m[j])
        C = np.empty((2, L, N, 2, L, N))
        for d1 in (0, 1):
            A = _cum(M, 1, d1 == 0)
            for d2 in (0, 1):
                C[d1, :, :, d2] = _cum(A, 3, d2 == 0)
        self.C = C.reshape(2 * L * N, 2 * L * N)
        S = tables.support  # (L, N, K)
        self.H = np.concatenate([_cum(S, 1, True), _cum(S, 1, False)]).reshape(2 * L * N, -1)
        self.normals = np.array(tables.normals)
        self.x0 = np.array(tables.x[:, 0])
        self.delta = np.array(tables.spacing_m)

    def rows(
        self, legs: NDArray[np.int64], x: FloatArray, direction: NDArray[np.int64]
    ) -> tuple[NDArray[np.int64], FloatArray]:
        """Lower table row and interpolation fraction for feet at ``x`` (m, relative to hips).

        Positions outside the sweep are clamped to its end nodes.
        """
        f = np.clip((x - self.x0[legs]) / self.delta[legs], 0.0, self.N - 1.0)
        i = np.minimum(f.astype(np.int64), self.N - 2)
        return (direction * self.L + legs) * self.N + i, f - i

    def combined_volume(
        self, legs: NDArray[np.int64], x: FloatArray, direction: NDArray[np.int64], dt: FloatArray
    ) -> float:
        """Volume of ``sum dt_l pFIS_l(x_l)``: (N s)^2 (an area) in 2D, (N s)^3 in 3D."""
        r, t = self.rows(legs, x, direction)
        R = np.concatenate([r, r + 1])
        w = np.concatenate([(1 - t) * dt, t * dt])
        if self.dims == 3:
            return float(np.einsum("ijk,i,j,k", self.C[np.ix_(R, R, R)], w, w, w))
        return float(w @ self.C[np.ix_(R, R)] @ w)

    def volume(self, leg: int, x: float, direction: int) -> float:
        """Volume of one leg's pFIS at foot position x, N^d (multiply by dt^d for the FIS)."""
        return self.combined_volume(
            np.array([leg]), np.array([x]), np.array([direction]), np.ones(1)
        )

    def support(
        self, legs: NDArray[np.int64], x: FloatArray, direction: NDArray[np.int64], dt: FloatArray
    ) -> FloatArray:
        """``(K,)`` support values of the combined FIS along ``normals``, N s (2D)."""
        self._need_2d("support")
        r, t = self.rows(legs, x, direction)
        return ((1 - t) * dt) @ self.H[r] + (t * dt) @ self.H[r + 1]

    def support_sum(self, entries: list[tuple[int, float, float]], direction: int) -> FloatArray:
        """``(K,)`` support values of ``sum w * pFIS_l(x)`` over ``(leg, x, w)`` entries, N s.

        Weights may be negative (a FIS from ``x_a`` to ``x_b`` is ``dt (P(x_a) - P(x_b))`` in
        support values).
        """
        self._need_2d("support_sum")
        legs = np.array([e[0] for e in entries], dtype=np.int64)
        x = np.array([e[1] for e in entries], dtype=float)
        w = np.array([e[2] for e in entries], dtype=float)
        out = np.zeros(self.H.shape[1])
        support_sum_kernel(self.H, self.x0, self.delta, self.N, self.L, legs, x, w, direction, out)
        return out

    def margin(
        self,
        impulse: FloatArray,
        legs: NDArray[np.int64],
        x: FloatArray,
        direction: NDArray[np.int64],
        dt: FloatArray,
    ) -> float:
        """Signed distance of ``impulse`` (``(2,)`` N s, (Fx, Fz)) inside the combined FIS."""
        self._need_2d("margin")
        return float(np.min(self.support(legs, x, direction, dt) - self.normals @ impulse))

    def _need_2d(self, what: str) -> None:
        if self.dims != 2:
            raise ParameterError("dims", self.dims, f"2: {what} works on the sagittal tables")

    def evaluate(
        self,
        stance: NDArray[np.bool_],
        x: FloatArray,
        touchdown_x: FloatArray,
        direction: NDArray[np.int64] | int,
        dt: FloatArray | float,
        impulse: FloatArray | None = None,
    ) -> QueryResult:
        """U and U* of every stance leg and, optionally, whether ``impulse`` is feasible.

        Args:
            stance: ``(L,)`` which legs are in stance.
            x: ``(L,)`` foot x relative to each hip, m.
            touchdown_x: ``(L,)`` foot x at each leg's touchdown, m (U's reference, eq. 7).
            direction: sweep direction per leg (or one for all): 0 forward, 1 backward movement.
            dt: FIS time scale ``delta / v_mean`` per leg (or one for all), s.
            impulse: ``(2,)`` desired total impulse (Fx, Fz), N s (2D tables only).
        """
        L = self.L
        st = np.ascontiguousarray(stance, dtype=np.bool_)
        xs = np.ascontiguousarray(x, dtype=float)
        tds = np.ascontiguousarray(touchdown_x, dtype=float)
        # Copies, never read-only broadcast views: a read-only array is another type to numba,
        # and each type is one more compile of the kernels (1.1 s of a first run).
        ds = np.array(np.broadcast_to(direction, (L,)), dtype=np.int64)
        ss = np.array(np.broadcast_to(np.asarray(dt, dtype=float), (L,)))
        U, Us = np.empty(L), np.empty(L)
        kernel = utilities_kernel_3d if self.dims == 3 else utilities_kernel
        total = kernel(self.C, self.x0, self.delta, self.N, st, xs, tds, ds, ss, U, Us)
        if not st.any():
            return QueryResult(U, Us, None if impulse is None else False, None, 0.0)
        inside, margin = None, None
        if impulse is not None:
            self._need_2d("an impulse test")
            legs = np.flatnonzero(st)
            h = self.support(legs, xs[legs], ds[legs], ss[legs])
            margin = float(np.min(h - self.normals @ np.asarray(impulse, dtype=float)))
            inside = margin >= 0
        return QueryResult(U, Us, inside, margin, total)
