"""Where the marginal-utility threshold can decide a lift-off, for a given robot (Sec. III-B).

A leg passes layer 1 when its utility falls to ``U_bar``, and layer 3 only while its neighbours
stand, so layer 2 (``U* < U*_bar``) decides only in the stance sets that hold the leg and its
neighbours. On a quadruped that is three legs (its diagonal swinging) or four. Eq. (6) fixes
the leg's U* there once the others' utilities are known, so the thresholds that can delay a
lift-off follow from the tables alone, before any simulation:

* ``three_fresh``: U* when the neighbours have just landed (U = 1), the least it can be with
  three legs down;
* ``three_spent``: U* when the neighbours are at ``U_bar`` too (neighbours held past ``U_bar``
  by layer 3 push it higher, towards 1 as their FIS runs out);
* ``four_fresh``: U* with all three others just landed;
* ``pair_spent``: U* in a support of the leg and its diagonal, both at ``U_bar`` (layer 3 holds
  that leg whatever U*_bar says, since its neighbours swing).

U*_bar above ``three_spent`` delays a three-leg lift-off only while the other two stance legs
are past ``U_bar`` themselves; below ``three_fresh`` it delays every one (the leg then stays
until its own FIS has shrunk enough). For legs with the same FIS
at the same position U* follows from Minkowski sums of copies, ``k A = A + ... + A``:
``three_spent = 1 - (2/3)^2 = 0.556`` and ``pair_spent = 1 - (1/2)^2 = 0.75``, whatever the
shape; with 3D volumes ``1 - (2/3)^3 = 0.704`` and ``1 - (1/2)^3 = 0.875``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fistool.errors import ParameterError
from fistool.fis.query import FISQuery
from fistool.fis.sets import FORWARD, direction_index
from fistool.fis.tables import FISTables
from fistool.fis.utility import touchdown_position

BAND_KEYS = ("three_fresh", "three_spent", "four_fresh", "pair_spent")


def utility_position(
    q: FISQuery, leg: int, touchdown_x_m: float, utility_value: float, direction: int
) -> float:
    """Foot x (m, relative to the hip) where the leg's U (eq. 7, touchdown at
    ``touchdown_x_m``) equals ``utility_value``; the sweep's end if it never falls that low."""
    x0 = float(q.tables.x[leg, 0])
    x1 = float(q.tables.x[leg, -1])
    end = x0 if direction == FORWARD else x1
    ref = q.volume(leg, touchdown_x_m, direction)
    if not ref > 0 or q.volume(leg, end, direction) / ref >= utility_value:
        return end
    # U is monotone from touchdown to the sweep's end: bisect.
    lo, hi = end, touchdown_x_m  # U(lo) < value <= U(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if q.volume(leg, mid, direction) / ref < utility_value:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def marginal_utility_band(
    tables: FISTables,
    neighbours: Mapping[str, Sequence[str]],
    utility_threshold: float = 0.15,
    touchdown_ratio: float = 0.9,
    direction: str | int = "forward",
    touchdown_x_m: Mapping[str, float] | None = None,
) -> dict[str, dict[str, float]]:
    """U* (eq. 6) of each leg when its U reaches ``utility_threshold``, in the stance sets where
    layer 2 decides (module docstring).

    Args:
        tables: 2D tables (areas, the paper's) or 3D tables with their mixed volumes.
        neighbours: each leg's neighbouring legs (Sec. III-B footnote 4), by table leg name.
        utility_threshold: ``U_bar``.
        touchdown_ratio: the brake/propel ratio that sets each leg's touchdown (U's reference).
        direction: sweep direction, ``"forward"`` or ``"backward"`` movement.
        touchdown_x_m: each leg's touchdown x relative to its hip, m, instead of the one
            ``touchdown_ratio`` gives on these tables (the controller places feet by the 2D
            ratios also when its utilities are 3D).

    Returns:
        Per leg, the U* values named in ``BAND_KEYS`` (NaN where the set does not exist, e.g.
        ``pair_spent`` for a leg with no single non-neighbour).

    Raises:
        ParameterError: 3D tables without mixed volumes, a threshold outside (0, 1), an unknown
            leg name.
    """
    if not 0 < utility_threshold < 1:
        raise ParameterError("utility_threshold", utility_threshold, "a number in (0, 1)")
    d = direction_index(direction)
    q = FISQuery(tables)
    legs = list(tables.legs)
    L = len(legs)
    for leg, nbrs in neighbours.items():
        for name in (leg, *nbrs):
            if name not in legs:
                raise ParameterError("neighbours", name, f"one of the tables' legs {legs}")
    if touchdown_x_m is None:
        td = np.array([touchdown_position(tables, leg, touchdown_ratio, d) for leg in legs])
    else:
        for name in touchdown_x_m:
            if name not in legs:
                raise ParameterError("touchdown_x_m", name, f"one of the tables' legs {legs}")
        td = np.array([float(touchdown_x_m[leg]) for leg in legs])
    spent = np.array([utility_position(q, l, float(td[l]), utility_threshold, d) for l in range(L)])
    dirs = np.full(L, d, dtype=np.int64)

    def u_star(leg: int, stance: set[int], others_spent: bool) -> float:
        mask = np.zeros(L, dtype=bool)
        mask[list(stance)] = True
        x = td.copy() if not others_spent else spent.copy()
        x[leg] = spent[leg]
        return float(q.evaluate(mask, x, td, dirs, 1.0).marginal_utility[leg])

    out: dict[str, dict[str, float]] = {}
    for l, leg in enumerate(legs):
        nb = {legs.index(n) for n in neighbours.get(leg, ())}
        three = {l} | nb
        rest = set(range(L)) - three
        row = {k: float("nan") for k in BAND_KEYS}
        if len(three) > 1:
            row["three_fresh"] = u_star(l, three, False)
            row["three_spent"] = u_star(l, three, True)
        if L > 1:
            row["four_fresh"] = u_star(l, set(range(L)), False)
        if len(rest) == 1:
            row["pair_spent"] = u_star(l, {l} | rest, True)
        out[leg] = row
    return out


def format_band(
    band: Mapping[str, Mapping[str, float]],
    utility_threshold: float = 0.15,
    touchdown_ratio: float = 0.9,
) -> str:
    """Lines for the precompute summary: the U*_bar range where layer 2 can decide."""
    lines = [
        f"U* of a leg at U = {utility_threshold} (touchdown ratio {touchdown_ratio}) where layer 2 "
        "decides;",
        "U*_bar above '3 legs, spent' delays a lift-off with three legs down only while the other",
        f"two are past U = {utility_threshold} themselves",
        f"{'leg':<4} {'4 legs, fresh':>14} {'3 legs, fresh':>14} {'3 legs, spent':>14} "
        f"{'pair, spent':>12}",
    ]
    for leg, r in band.items():
        lines.append(
            f"{leg:<4} {r['four_fresh']:>14.2f} {r['three_fresh']:>14.2f} "
            f"{r['three_spent']:>14.2f} {r['pair_spent']:>12.2f}"
        )
    return "\n".join(lines)
