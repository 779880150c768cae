"""Per-tick FIS queries from the precomputed tables (2D): U, U* and impulse membership.

A foot between nodes i and i+1 (fraction t) has the pFIS ``(1 - t) P_i + t P_{i+1}``, the
Minkowski interpolation of the node sets (for both sweep directions, since consecutive pFIS differ
by one node FFS). Mixed area is Minkowski-bilinear, so the mixed area of two legs' interpolated
pFIS is the bilinear interpolation of a cumulative-sum table, and the area of a combination
``sum_l dt_l P_l(x_l)`` is ``w^T C w`` over the table rows of the two bracketing nodes of each leg.
Support functions are Minkowski-additive, so membership is a lerp and a min.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError
from fistool.fis.tables import FISTables

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class QueryResult:
    """One tick's answer.

    Attributes:
        utility: ``(L,)`` U per leg (eq. 7); NaN for legs not in stance.
        marginal_utility: ``(L,)`` U* per leg (eq. 6) among the stance legs; NaN off stance.
        inside: whether the desired impulse lies in the combined FIS (None if none asked).
        margin_Ns: signed distance of the impulse to the nearest edge line of the combined FIS,
            N s (the Chebyshev radius around it when inside; negative outside).
        combined_area: area of the combined FIS of the stance legs, (N s)^2.
    """

    utility: FloatArray
    marginal_utility: FloatArray
    inside: bool | None
    margin_Ns: float | None
    combined_area: float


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
    legs = np.flatnonzero(stance)
    S = len(legs)
    U[:] = np.nan
    Us[:] = np.nan
    if S == 0:
        return 0.0
    R = np.empty(2 * S, dtype=np.int64)
    w = np.empty(2 * S)
    for k in range(S):
        l = legs[k]
        r, t = table_row(x0, delta, N, L, l, x[l], direction[l])
        R[k], R[S + k] = r, r + 1
        w[S + k] = t * dt[l]
        w[k] = dt[l] - w[S + k]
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
        Us[l] = 1.0 - (total - 2.0 * (wy[k] + wy[S + k]) + own) / total if total > 0 else 0.0
        r0, t0 = table_row(x0, delta, N, L, l, touchdown_x[l], direction[l])
        ref = (
            (1 - t0) ** 2 * C[r0, r0]
            + 2 * (1 - t0) * t0 * C[r0, r0 + 1]
            + t0 * t0 * C[r0 + 1, r0 + 1]
        )  # A(P_l(x_touchdown))
        U[l] = own / (dt[l] * dt[l]) / ref if ref > 0 else 0.0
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
    """Fast per-tick queries on 2D tables.

    Rows of the internal tables are ``r = (d * L + l) * N + i`` for sweep direction d
    (0 forward, 1 backward), leg l and node i.
    """

    def __init__(self, tables: FISTables) -> None:
        if tables.dims != 2:
            raise ParameterError("dims", tables.dims, "2: per-tick queries use the 2D tables")
        self.tables = tables
        L, N = len(tables.legs), tables.n_nodes
        self.L, self.N = L, N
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

    def combined_area(
        self, legs: NDArray[np.int64], x: FloatArray, direction: NDArray[np.int64], dt: FloatArray
    ) -> float:
        """Area of ``sum dt_l pFIS_l(x_l)``, (N s)^2."""
        r, t = self.rows(legs, x, direction)
        R = np.concatenate([r, r + 1])
        w = np.concatenate([(1 - t) * dt, t * dt])
        return float(w @ self.C[np.ix_(R, R)] @ w)

    def area(self, leg: int, x: float, direction: int) -> float:
        """Area of one leg's pFIS at foot position x, N^2 (multiply by dt^2 for the FIS)."""
        return self.combined_area(np.array([leg]), np.array([x]), np.array([direction]), np.ones(1))

    def support(
        self, legs: NDArray[np.int64], x: FloatArray, direction: NDArray[np.int64], dt: FloatArray
    ) -> FloatArray:
        """``(K,)`` support values of the combined FIS along ``normals``, N s."""
        r, t = self.rows(legs, x, direction)
        return ((1 - t) * dt) @ self.H[r] + (t * dt) @ self.H[r + 1]

    def support_sum(self, entries: list[tuple[int, float, float]], direction: int) -> FloatArray:
        """``(K,)`` support values of ``sum w * pFIS_l(x)`` over ``(leg, x, w)`` entries, N s.

        Weights may be negative (a FIS from ``x_a`` to ``x_b`` is ``dt (P(x_a) - P(x_b))`` in
        support values).
        """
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
        return float(np.min(self.support(legs, x, direction, dt) - self.normals @ impulse))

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
            impulse: ``(2,)`` desired total impulse (Fx, Fz), N s.
        """
        L = self.L
        st = np.ascontiguousarray(stance, dtype=np.bool_)
        xs = np.ascontiguousarray(x, dtype=float)
        tds = np.ascontiguousarray(touchdown_x, dtype=float)
        ds = np.ascontiguousarray(np.broadcast_to(direction, (L,)), dtype=np.int64)
        ss = np.ascontiguousarray(np.broadcast_to(np.asarray(dt, dtype=float), (L,)))
        U, Us = np.empty(L), np.empty(L)
        total = utilities_kernel(self.C, self.x0, self.delta, self.N, st, xs, tds, ds, ss, U, Us)
        if not st.any():
            return QueryResult(U, Us, None if impulse is None else False, None, 0.0)
        inside, margin = None, None
        if impulse is not None:
            legs = np.flatnonzero(st)
            h = self.support(legs, xs[legs], ds[legs], ss[legs])
            margin = float(np.min(h - self.normals @ np.asarray(impulse, dtype=float)))
            inside = margin >= 0
        return QueryResult(U, Us, inside, margin, total)
