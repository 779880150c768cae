"""Push recovery (Sec. III-C, Fig. 3): the touchdown whose FIS, added to the stance legs' over
the horizon to the next swing onset, holds the recovery impulse; with the sweep look-ups it
needs (where a leg's U reaches U_bar, a leg's FIS over part of its sweep)."""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.utility.rules import (
    GRAVITY,
    FloatArray,
)
from fistool.fis.query import add_support


@numba.njit(cache=True)
def _interp(x: float, xp: FloatArray, fp: FloatArray, reverse: bool) -> float:
    """``np.interp(x, xp, fp)`` for one ``x`` (``xp[::-1], fp[::-1]`` if ``reverse``), clamped
    to the ends. Written out because numba's np.interp takes 4 s to compile, for a 30-node look-up
    done once per stance."""
    n = len(xp)
    j0, j1 = (n - 1, 0) if reverse else (0, n - 1)
    if x <= xp[j0]:
        return fp[j0]
    if x >= xp[j1]:
        return fp[j1]
    for i in range(n - 1):
        a, b = (n - 1 - i, n - 2 - i) if reverse else (i, i + 1)
        if x <= xp[b]:
            span = xp[b] - xp[a]
            t = (x - xp[a]) / span if span > 0 else 0.0
            return fp[a] + t * (fp[b] - fp[a])
    return fp[j1]


@numba.njit(cache=True)
def _liftoff_x(
    area: FloatArray,
    xnodes: FloatArray,
    lo_cache: FloatArray,
    td_x: FloatArray,
    u_bar: float,
    k: int,
    d: int,
) -> float:
    """Foot x where leg k's U reaches U_bar, given its touchdown x (area profile look-up);
    constant over a stance, so cached on ``(touchdown x, direction)``."""
    if lo_cache[k, 0] == td_x[k] and lo_cache[k, 1] == d:
        return lo_cache[k, 2]
    A = area[d, k]
    xn = xnodes[k]
    target = u_bar * _interp(td_x[k], xn, A, False)
    # Forward, the area grows with x (the foot moves toward smaller x); backward, the reverse.
    x_lo = _interp(target, A, xn, d != 0)
    lo_cache[k, 0], lo_cache[k, 1], lo_cache[k, 2] = td_x[k], d, x_lo
    return x_lo


@numba.njit(cache=True)
def _add_fis(
    H: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    l: int,
    x_from: float,
    x_to: float,
    dt: float,
    d: int,
    out: FloatArray,
) -> None:
    """Add the support values of table leg l's FIS over the sweep from ``x_from`` to ``x_to``,
    ``dt (P(x_from) - P(x_to))``, to ``out``."""
    L = len(x0t)
    add_support(H, x0t, deltat, N, L, l, x_from, dt, d, out)
    add_support(H, x0t, deltat, N, L, l, x_to, -dt, d, out)


@numba.njit(cache=True)
def _recovery(
    H: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    normals: FloatArray,
    area: FloatArray,
    xnodes: FloatArray,
    xnodes_u: FloatArray,
    tl: NDArray[np.int64],
    delta: FloatArray,
    prm: NDArray[np.void],
    state: NDArray[np.void],
    x: FloatArray,
    td_x: FloatArray,
    lo_cache: FloatArray,
    rec: FloatArray,
    leg: int,
    x_nom: float,
    remaining: float,
    v_err: float,
    stance: NDArray[np.bool_],
) -> float:
    """Push recovery (Sec. III-C): the feasible touchdown closest to ``x_nom``."""
    g = GRAVITY
    par, st = prm[0], state[0]
    d = st["direction"]
    v = max(abs(st["v_rel"]), par["min_speed_mps"])
    sign = -1.0 if d == 0 else 1.0  # feet move back relative to hips when moving forward
    n = len(tl)
    max_h = par["max_horizon_s"]
    # Horizon: until the next swing onset, where a stance leg's U will reach U_bar.
    horizon = max_h
    for k in range(n):
        if stance[k]:
            x_lo = _liftoff_x(area, xnodes_u, lo_cache, td_x, par["u_bar"], k, d)
            horizon = min(horizon, abs(x[k] - x_lo) / v)
    horizon = min(max(horizon, remaining + 0.05), max_h)
    mass = par["mass_kg"]
    J0, J1 = mass * v_err, mass * g * horizon
    dts = delta[leg] / v
    t_new = max(horizon - remaining, 0.0)
    # Support of the stance legs' FIS over the horizon, and of the new leg's from the nominal
    # touchdown (support functions add up), less the impulse's.
    K = normals.shape[0]
    h_stance = np.zeros(K)
    for k in range(n):
        if stance[k]:
            _add_fis(H, x0t, deltat, N, tl[k], x[k], x[k] + sign * v * horizon, delta[k] / v, d,
                     h_stance)  # fmt: skip
    for j in range(K):
        h_stance[j] -= normals[j, 0] * J0 + normals[j, 1] * J1
    h_nom = h_stance.copy()
    _add_fis(H, x0t, deltat, N, tl[leg], x_nom, x_nom + sign * v * t_new, dts, d, h_nom)
    m_nom = h_nom.min()
    need = par["recovery_margin_frac"] * mass * g * horizon
    feasible = True
    x_td, m = x_nom, m_nom
    if m_nom < need:
        # Search the swing leg's nodes for the feasible touchdown closest to nominal; if none is
        # feasible, the largest margin, and among nodes that tie on it (a plateau where another
        # edge of the combined FIS binds) again the one closest to nominal.
        margin = np.empty(N)
        h = np.empty(K)
        for i in range(N):
            xc = xnodes[leg, i]
            for j in range(K):  # not h[:] = h_stance: see onset._liftoffs_tick
                h[j] = h_stance[j]
            _add_fis(H, x0t, deltat, N, tl[leg], xc, xc + sign * v * t_new, dts, d, h)
            margin[i] = h.min()
        m_best = margin.max()
        feasible = m_best >= need
        bar = need if feasible else m_best - 1e-9 * (1.0 + abs(m_best))
        best = -1
        for i in range(N):
            if margin[i] >= bar and (
                best < 0 or abs(xnodes[leg, i] - x_nom) < abs(xnodes[leg, best] - x_nom)
            ):
                best = i
        x_td, m = xnodes[leg, best], margin[best]
    r = rec[leg]
    r[0], r[1], r[2], r[3], r[4], r[5], r[6] = (
        J0,
        J1,
        horizon,
        1.0 if feasible else 0.0,
        m,
        x_nom,
        x_td,
    )
    return x_td
