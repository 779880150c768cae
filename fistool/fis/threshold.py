"""Where the marginal-utility threshold can decide a lift-off, for a given robot (Sec. III-B).

A leg passes layer 1 when its utility falls to ``U_bar``, and layer 3 only while its neighbours
stand, so layer 2 (``U* < U*_bar``) decides only in the stance sets that hold the leg and its
neighbours. On a quadruped that is three legs (its diagonal swinging) or four; on a hexapod
three or four (a middle leg has three neighbours) up to six. Eq. (6) fixes the leg's U* there
once the others' utilities are known, so the thresholds that can delay a lift-off follow from
the tables alone, before any simulation:

* ``nbrs_fresh``: U* with the leg and its neighbours down, the neighbours just landed (U = 1),
  the least it can be there;
* ``nbrs_spent``: the same with the neighbours at ``U_bar`` too (neighbours held past ``U_bar``
  by layer 3 push it higher, towards 1 as their FIS runs out);
* ``all_fresh``: U* with every leg down, the others just landed;
* ``partners_spent``: U* in the support of the leg and its *partners* (legs neither it nor
  each other neighbour: a quadruped's diagonal, a hexapod's tripod), all at ``U_bar`` (layer 3
  holds that leg whatever U*_bar says, since its neighbours swing).

U*_bar above ``nbrs_spent`` delays such a lift-off only while the neighbours are past ``U_bar``
themselves; below ``nbrs_fresh`` it delays every one (the leg then stays until its own FIS has
shrunk enough). For legs with the same FIS at the same position U* follows from Minkowski sums
of copies, ``k A = A + ... + A``: with three legs ``nbrs_spent = 1 - (2/3)^2 = 0.556`` and in a
pair ``partners_spent = 1 - (1/2)^2 = 0.75``, whatever the shape; with 3D volumes
``1 - (2/3)^3 = 0.704`` and ``1 - (1/2)^3 = 0.875``; a tripod's ``1 - (2/3)^2`` again.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fistool.errors import ParameterError
from fistool.fis.query import FISQuery
from fistool.fis.sets import FORWARD, direction_index
from fistool.fis.tables import FISTables
from fistool.fis.utility import touchdown_position

BAND_KEYS = ("nbrs_fresh", "nbrs_spent", "all_fresh", "partners_spent")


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
        ``partners_spent`` for a leg every other leg neighbours).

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
        group = {l} | {legs.index(n) for n in neighbours.get(leg, ())}
        row = {k: float("nan") for k in BAND_KEYS}
        if len(group) > 1:
            row["nbrs_fresh"] = u_star(l, group, False)
            row["nbrs_spent"] = u_star(l, group, True)
        if L > 1:
            row["all_fresh"] = u_star(l, set(range(L)), False)
        partners = partner_set(legs, neighbours, leg)
        if len(partners) > 1:
            row["partners_spent"] = u_star(l, {legs.index(n) for n in partners}, True)
        out[leg] = row
    return out


def partner_set(
    legs: Sequence[str], neighbours: Mapping[str, Sequence[str]], leg: str
) -> tuple[str, ...]:
    """``leg`` and its partners, in leg order: the largest set of legs holding ``leg`` in which
    no two neighbour each other (a quadruped's diagonal pair, a hexapod's tripod); the first in
    leg order among equals. Brute force over subsets: legged robots have few legs."""

    def nbr(a: str, b: str) -> bool:
        return b in neighbours.get(a, ()) or a in neighbours.get(b, ())

    others = [o for o in legs if o != leg and not nbr(leg, o)]
    best: tuple[str, ...] = (leg,)
    for mask in range(1, 1 << len(others)):
        pick = [o for k, o in enumerate(others) if mask >> k & 1]
        if len(pick) + 1 <= len(best):
            continue
        if all(not nbr(a, b) for k, a in enumerate(pick) for b in pick[k + 1 :]):
            best = tuple(x for x in legs if x == leg or x in pick)
    return best


def format_band(
    band: Mapping[str, Mapping[str, float]],
    utility_threshold: float = 0.15,
    touchdown_ratio: float = 0.9,
    group_sizes: Mapping[str, tuple[int, int]] | None = None,
) -> str:
    """Lines for the precompute summary: the U*_bar range where layer 2 can decide.

    ``group_sizes`` gives each leg's (leg and neighbours, leg and partners) counts, which name
    the columns ("3 legs", "pair" on a quadruped; "tripod" on a hexapod); without it the
    quadruped's names are used."""
    n = len(band)
    sizes = set((group_sizes or {}).values()) or {(3, 2)}
    nb = {a for a, _ in sizes}
    pa = {b for _, b in sizes}
    nb_name = f"{nb.pop()} legs" if len(nb) == 1 else "leg+nbrs"
    pa_name = {2: "pair", 3: "tripod"}.get(pa.pop(), "partners") if len(pa) == 1 else "partners"
    cols = [f"{n} legs, fresh", f"{nb_name}, fresh", f"{nb_name}, spent", f"{pa_name}, spent"]
    w = max(14, *(len(c) for c in cols))
    lines = [
        f"U* of a leg at U = {utility_threshold} (touchdown ratio {touchdown_ratio}) where layer 2 "
        "decides;",
        f"U*_bar above '{cols[2]}' delays a lift-off with its neighbours down only while they",
        f"are past U = {utility_threshold} themselves",
        f"{'leg':<4} " + " ".join(f"{c:>{w}}" for c in cols),
    ]
    for leg, r in band.items():
        vals = (r["all_fresh"], r["nbrs_fresh"], r["nbrs_spent"], r["partners_spent"])
        lines.append(f"{leg:<4} " + " ".join(f"{v:>{w}.2f}" for v in vals))
    return "\n".join(lines)
