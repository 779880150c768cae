"""Leg utility metrics (Sec. II-C) and touchdown trade-off ratios (Sec. III-A, Fig. 2).

The explicit functions here recompute Minkowski sums; they define the metrics and serve as the
reference the fast table queries (:mod:`fistool.fis.query`) are tested against.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError
from fistool.fis.sets import BACKWARD, FORWARD, combined_fis, direction_index, volume
from fistool.fis.tables import FISTables

FloatArray = NDArray[np.float64]


def utility(volume_now: float, volume_touchdown: float) -> float:
    """U (eq. 7): remaining FIS volume over the volume at touchdown (dt cancels)."""
    return volume_now / volume_touchdown if volume_touchdown > 0 else 0.0


def utility_profile(tables: FISTables, leg: str, direction: str | int = "forward") -> FloatArray:
    """``(N,)`` U at every node for a touchdown at the sweep's first node (x_max when forward)."""
    l, d = tables.leg_index(leg), direction_index(direction)
    v = tables.volume[d, l]
    return v / (v[-1] if d == FORWARD else v[0])


def marginal_utility_explicit(
    pfis: Sequence[FloatArray], dt: Sequence[float] | float
) -> FloatArray:
    """U* (eq. 6) of every leg of a stance set, by explicit Minkowski sums (reference path).

    Args:
        pfis: each stance leg's pFIS at its current foot position, ``(V, d)`` vertices, N.
        dt: FIS time scale per leg (or one for all), s.

    Returns:
        ``(S,)`` marginal utilities; 1 for a single stance leg.
    """
    S = len(pfis)
    s = np.broadcast_to(np.asarray(dt, dtype=float), (S,))
    v_all = volume(combined_fis(pfis, s))
    out = np.ones(S)
    if S == 1 or v_all <= 0:
        return out if v_all > 0 else np.zeros(S)
    for l in range(S):
        rest = [k for k in range(S) if k != l]
        out[l] = 1.0 - volume(combined_fis([pfis[k] for k in rest], s[rest])) / v_all
    return out


def _ratio(num: FloatArray, den: FloatArray) -> FloatArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / den, np.inf)


def brake_propel_ratio(tables: FISTables, direction: str | int = "forward") -> FloatArray:
    """``(L, N)`` braking over propelling capability of the FIS from each node (Fig. 2, blue).

    Forward motion: ``V(F#⊖) / V(F#⊕)``; backward motion: ``V(Fb⊕) / V(Fb⊖)`` (braking is then a
    positive impulse). As a function of the touchdown node.
    """
    d = direction_index(direction)
    if d == FORWARD:
        return _ratio(tables.volume_neg[FORWARD], tables.volume_pos[FORWARD])
    return _ratio(tables.volume_pos[BACKWARD], tables.volume_neg[BACKWARD])


def push_ratio(tables: FISTables) -> FloatArray:
    """``(L, N)`` ability to stop a forward push over a backward one (Fig. 2, orange).

    A forward push needs a negative impulse while the body moves forward over the foot
    (``F#⊖``); a backward push needs a positive one while it moves backward (``Fb⊕``).
    """
    return _ratio(tables.volume_neg[FORWARD], tables.volume_pos[BACKWARD])


def _start_half(tables: FISTables, l: int, d: int) -> NDArray[np.bool_]:
    """``(N,)`` the nodes of table leg ``l`` in the half of its sweep a stance in direction
    ``d`` starts from (the front half moving forward, the rear half backward)."""
    x = tables.x[l]
    mid = 0.5 * (float(x[0]) + float(x[-1]))
    return x >= mid if d == FORWARD else x <= mid


def touchdown_position(
    tables: FISTables, leg: str, ratio: float = 0.9, direction: str | int = "forward"
) -> float:
    """Foot x (relative to the hip, m) where the brake/propel ratio equals its setpoint.

    Piecewise-linear in the node table, over the half of the sweep a stance starts from (the
    front half when the body moves forward over its feet, the rear half backward): a touchdown
    in the other half leaves less than half a stance, and at the sweep's far end the ratio of a
    vanishing FIS is degenerate (a leg whose range is restricted to +-0.3 rad about standing
    reached 0.5 only there, landed at its rear limit and was lifted again at once by the
    workspace rule). Among several crossings the one nearest the hip; if the ratio never
    reaches the setpoint there, that half's node whose ratio is closest to it.
    """
    if not ratio > 0:
        raise ParameterError("ratio", ratio, "a trade-off ratio > 0")
    l = tables.leg_index(leg)
    d = direction_index(direction)
    keep = _start_half(tables, l, d)
    r = brake_propel_ratio(tables, d)[l][keep]
    x = tables.x[l][keep]
    g = np.where(np.isfinite(r), r, 1e12) - ratio
    cross = np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) <= 0)
    if len(cross) == 0:
        return float(x[int(np.argmin(np.abs(g)))])
    xs = []
    for i in cross:
        t = 0.0 if g[i] == g[i + 1] else g[i] / (g[i] - g[i + 1])
        xs.append(x[i] + t * (x[i + 1] - x[i]))
    return float(min(xs, key=abs))


def attainable_ratio(tables: FISTables, leg: str, direction: str | int = "forward") -> float:
    """The largest finite brake/propel ratio ``leg`` reaches over the half of its sweep a stance
    starts from (see :func:`touchdown_position`); NaN if none is finite."""
    l = tables.leg_index(leg)
    d = direction_index(direction)
    r = brake_propel_ratio(tables, d)[l][_start_half(tables, l, d)]
    r = r[np.isfinite(r)]
    return float(r.max()) if len(r) else math.nan


def leg_touchdown_ratios(
    tables: FISTables, legs: list[str], ratio: float, direction: str | int = "forward"
) -> list[float]:
    """Each leg's touchdown setpoint: ``ratio`` for the legs that reach the highest
    :func:`attainable_ratio` on the robot, scaled by their own over it for the others.

    The ratio trades braking against propelling capability, and a leg's geometry bounds it:
    anymal_c's knee-forward hind legs reach 0.68 at their front limit where its fore legs reach
    1.47, so the fore legs' setpoint 0.5 put the hind feet at 87 % of their range, 0.21 m ahead
    of the hip, and the diagonal pairs landed and lifted apart. Scaled (0.5 x 0.68 / 1.47 =
    0.23), the hind legs land under their hips. The paper allows the setpoint to "depend on
    the leg and its intended function"; identical legs keep the paper's single ratio.

    The reference is the highest reach among the legs with the robot's whole workspace (a
    sweep at least half as long as the longest leg's). A leg whose range is restricted (an
    injury) sweeps a short stretch whose ratios are not comparable: go1's hind right leg at
    +-0.3 rad about standing reaches 1.57 where its healthy legs reach 1.14. As the reference
    it scaled the three healthy legs to 0.36, which moved their touchdown from 0.041 m to
    0.010 m ahead of the hip: the injury changed how the healthy legs walk, and all four trotted
    in lockstep (22 steps each over 8 s on a 0.4 m/s belt). Now the healthy legs land where
    they do uninjured and the injured leg makes the short contacts of the paper's Fig. 8 (27
    steps against 14).
    """
    reach = [attainable_ratio(tables, leg, direction) for leg in legs]
    span = [float(np.ptp(tables.x[tables.leg_index(leg)])) for leg in legs]
    full = [s >= 0.5 * max(span) for s in span]
    usable = [r for r, f in zip(reach, full, strict=True) if f and math.isfinite(r)]
    best = max(usable, default=math.nan)
    # Legs within rounding of the best (identical legs differ in the 14th digit) keep the ratio.
    return [
        ratio * r / best
        if math.isfinite(r) and math.isfinite(best) and 0 < r < best * (1 - 1e-9)
        else ratio
        for r in reach
    ]


def chebyshev_radius(vertices: FloatArray, point: FloatArray) -> float:
    """Radius of the largest disc centred at ``point`` inside a convex polygon (negative outside:
    minus the largest violation of an edge line), N s."""
    from fistool.geometry import edge_normals, support

    V = np.asarray(vertices, dtype=float)
    n = edge_normals(V)
    return float(np.min(support(V, n) - n @ np.asarray(point, dtype=float)))
