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
        self._C = self.C.tolist()
        self._x0 = self.x0.tolist()
        self._delta = self.delta.tolist()
        self._top = N - 1.0

    def _row(self, l: int, x: float, d: int) -> tuple[int, float]:
        """Scalar :meth:`rows` for one leg, in Python floats (the per-tick path)."""
        f = (x - self._x0[l]) / self._delta[l]
        f = 0.0 if f < 0.0 else (self._top if f > self._top else f)
        i = int(f) if f < self._top else self.N - 2
        return (d * self.L + l) * self.N + i, f - i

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
        support values). The per-tick form of :meth:`support`: Python floats, one gather.
        """
        rows: list[int] = []
        w_lo: list[float] = []
        w_hi: list[float] = []
        for l, x, w in entries:
            r, f = self._row(l, x, direction)
            rows.append(r)
            w_hi.append(w * f)
            w_lo.append(w - w * f)
        return np.dot(w_lo + w_hi, self.H[rows + [r + 1 for r in rows]])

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
        # This runs every control tick: scalar work stays in Python floats, and the tables are
        # touched by one fancy-index gather each (numpy's per-call cost dominates at this size).
        L = self.L
        U = [float("nan")] * L
        Us = [float("nan")] * L
        legs = [l for l, on in enumerate(stance.tolist()) if on]
        S = len(legs)
        if S == 0:
            nan = np.array(U)
            return QueryResult(nan, nan.copy(), None if impulse is None else False, None, 0.0)
        xs, tds = np.asarray(x).tolist(), np.asarray(touchdown_x).tolist()
        ds = np.asarray(direction).tolist()
        ss = np.asarray(dt, dtype=float).tolist()
        if not isinstance(ds, list):
            ds = [ds] * L
        if not isinstance(ss, list):
            ss = [ss] * L
        rows: list[int] = []
        rows0: list[int] = []
        w_lo: list[float] = []
        w_hi: list[float] = []
        t0s: list[float] = []
        for l in legs:
            r, t = self._row(l, xs[l], ds[l])
            rows.append(r)
            w_hi.append(t * ss[l])
            w_lo.append(ss[l] - w_hi[-1])
            r, t = self._row(l, tds[l], ds[l])
            rows0.append(r)
            t0s.append(t)
        C = self._C
        R = np.array(rows + [r + 1 for r in rows])
        w = np.array(w_lo + w_hi)
        wy = w * (self.C[R[:, None], R] @ w)  # each row's share of w^T C w
        total = float(wy.sum())
        c = wy.tolist()
        for k, l in enumerate(legs):
            a, b = w_lo[k], w_hi[k]
            r = rows[k]
            own = a * a * C[r][r] + 2.0 * a * b * C[r][r + 1] + b * b * C[r + 1][r + 1]
            Us[l] = 1.0 - (total - 2.0 * (c[k] + c[S + k]) + own) / total if total > 0 else 0.0
            t0, r0 = t0s[k], rows0[k]
            ref = (
                (1 - t0) ** 2 * C[r0][r0]
                + 2 * (1 - t0) * t0 * C[r0][r0 + 1]
                + t0 * t0 * C[r0 + 1][r0 + 1]
            )  # A(P_l(x_touchdown))
            U[l] = own / (ss[l] * ss[l]) / ref if ref > 0 else 0.0
        inside, margin = None, None
        if impulse is not None:
            h = np.dot(w, self.H[R])
            h -= np.dot(self.normals, impulse)
            margin = float(h.min())
            inside = margin >= 0
        return QueryResult(np.array(U), np.array(Us), inside, margin, total)
