"""Strides, Hildebrand's gait terms, and gait classes — all definitions in this one module.

- **Stride**: from one touchdown of the reference leg (the left hind, ``LH``) to its next.
- **Duty factor** of a leg in a stride: its stance time within the stride over the stride time.
- **Limb phase** of a leg: the delay of its touchdown after the reference leg's, as a fraction
  of the stride, in [0, 1) (Hildebrand 1965); the first touchdown in the stride is used, the
  stride being shifted back by half the beat tolerance for the other legs (a leg landing a hair
  before the reference leg has phase 0.99, not a missing step).
- **Footfall order**: legs sorted by limb phase.
- **Beats**: touchdowns whose limb phases lie within ``beat_tol`` of each other (circularly)
  count as one beat; beats per stride is the number of such groups.
- **In phase**: two legs whose limb phases differ by less than ``phase_tol`` (circularly).
- **Classes**, tested in this order:
  ``stand`` (no leg touched down in the stride), ``irregular`` (some leg did not, or a leg
  touched down twice), ``pronk`` (all four in phase), ``trot`` (both diagonal pairs in phase),
  ``pace`` (both lateral pairs in phase), ``bound`` (fore pair and hind pair in phase),
  ``three-beat`` (the "half-trot": one diagonal pair in phase, the other not, 3 beats),
  ``lateral-sequence walk`` / ``diagonal-sequence walk`` (4 beats; lateral when the fore leg of
  the reference side follows the reference hind leg within half a stride, limb phase of ``LF``
  in (0, 0.5)), else ``irregular``.
- **Hexapod classes** (legs ``L1``-``L3``, ``R1``-``R3``, front to back; reference leg ``L3``):
  ``stand`` and ``irregular`` as above, ``pronk`` (one beat), ``tripod`` (``L1 R2 L3`` in phase,
  ``R1 L2 R3`` in phase, the two apart: 2 beats), ``tetrapod`` (3 beats of two legs each),
  ``wave`` and ``ripple`` (6 beats, each side's legs landing back to front with contralateral
  legs half a stride apart; each leg lands 1/6 of a stride after the one behind it in a wave,
  1/3 in a ripple, within ``phase_tol``), else ``irregular``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
import pandas as pd

GAITS = (
    "stand",
    "lateral-sequence walk",
    "diagonal-sequence walk",
    "three-beat",
    "trot",
    "pace",
    "bound",
    "pronk",
    "tripod",
    "tetrapod",
    "ripple",
    "wave",
    "irregular",
)
REFERENCE_LEG = "LH"
HEXAPOD_LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")
HEXAPOD_REFERENCE_LEG = "L3"


@dataclass(frozen=True)
class GaitParams:
    """Tolerances (fractions of a stride) and the reference leg."""

    phase_tol: float = 0.1
    beat_tol: float = 0.1
    reference_leg: str = REFERENCE_LEG


def circ_dist(a: float, b: float) -> float:
    """Distance between two phases on the unit circle, in [0, 0.5]."""
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


def count_beats(phases: list[float], tol: float) -> int:
    """Groups of phases within ``tol`` of a neighbour, around the circle."""
    ps = sorted(p % 1.0 for p in phases if not np.isnan(p))
    if not ps:
        return 0
    gaps = [b - a for a, b in zip(ps, ps[1:], strict=False)] + [ps[0] + 1.0 - ps[-1]]
    breaks = sum(1 for g in gaps if g > tol)
    return max(breaks, 1)


def _screen(
    legs: tuple[str, ...], phases: dict[str, float], touchdowns: dict[str, int] | None
) -> str | None:
    """``stand`` (no leg touched down), ``irregular`` (a leg did not step, or stepped twice),
    or None: a stride whose phases a class can be read from."""
    if touchdowns is not None and all(touchdowns.get(l, 0) == 0 for l in legs):
        return "stand"
    if any(np.isnan(phases.get(l, np.nan)) for l in legs):
        return "irregular"
    if touchdowns is not None and any(touchdowns.get(l, 0) > 1 for l in legs):
        return "irregular"
    return None


def classify(
    phases: dict[str, float], p: GaitParams | None = None, touchdowns: dict[str, int] | None = None
) -> str:
    """Gait class of one stride from the four limb phases (``nan``: the leg did not step)."""
    p = p or GaitParams()
    legs = ("LF", "RF", "LH", "RH")
    if (screened := _screen(legs, phases, touchdowns)) is not None:
        return screened

    def inph(a: str, b: str) -> bool:
        return circ_dist(phases[a], phases[b]) < p.phase_tol

    diag1, diag2 = inph("LH", "RF"), inph("RH", "LF")
    lat1, lat2 = inph("LH", "LF"), inph("RH", "RF")
    fore, hind = inph("LF", "RF"), inph("LH", "RH")
    beats = count_beats([phases[l] for l in legs], p.beat_tol)
    if beats == 1 or (diag1 and diag2 and lat1):
        return "pronk"
    if diag1 and diag2:
        return "trot"
    if lat1 and lat2:
        return "pace"
    if fore and hind:
        return "bound"
    if (diag1 != diag2) and beats == 3:
        return "three-beat"
    if beats == 4:
        return (
            "lateral-sequence walk" if 0.0 < phases["LF"] % 1.0 < 0.5 else "diagonal-sequence walk"
        )
    return "irregular"


def classify_hexapod(
    phases: dict[str, float], p: GaitParams | None = None, touchdowns: dict[str, int] | None = None
) -> str:
    """Gait class of one stride of a hexapod from its six limb phases (module docstring)."""
    p = p or GaitParams()
    legs = HEXAPOD_LEGS
    if (screened := _screen(legs, phases, touchdowns)) is not None:
        return screened

    def inph(*names: str) -> bool:
        return all(circ_dist(phases[a], phases[b]) < p.phase_tol for a in names for b in names)

    ph = [phases[l] for l in legs]
    beats = count_beats(ph, p.beat_tol)
    if beats == 1:
        return "pronk"
    if beats == 2 and inph("L1", "R2", "L3") and inph("R1", "L2", "R3"):
        return "tripod"
    if beats == 3 and all(
        sum(1 for b in legs if circ_dist(phases[a], phases[b]) < p.beat_tol) == 2 for a in legs
    ):
        return "tetrapod"
    if beats == 6 and all(
        abs(circ_dist(phases[f"L{i}"], phases[f"R{i}"]) - 0.5) < p.phase_tol for i in (1, 2, 3)
    ):
        # Each leg's touchdown after the one behind it on its side, in [0, 1).
        lags = [(phases[f"{s}{i}"] - phases[f"{s}{i + 1}"]) % 1.0 for s in "LR" for i in (1, 2)]
        for name, lag in (("wave", 1 / 6), ("ripple", 1 / 3)):
            if all(abs(x - lag) < p.phase_tol for x in lags):
                return name
    return "irregular"


def _reference(legs: list[str], p: GaitParams) -> str:
    if p.reference_leg in legs:
        return p.reference_leg
    if set(HEXAPOD_LEGS) <= set(legs):
        return HEXAPOD_REFERENCE_LEG
    return legs[-1]


def strides(events: pd.DataFrame, legs: list[str], p: GaitParams | None = None) -> pd.DataFrame:
    """One row per stride of the reference leg: ``start_s, end_s, period_s``, and per leg
    ``duty.<leg>``, ``phase.<leg>``, ``touchdowns.<leg>``, then ``beats``, ``order`` and ``gait``."""
    p = p or GaitParams()
    ref = _reference(legs, p)
    hexapod = len(legs) == 6 and set(legs) == set(HEXAPOD_LEGS)
    td = {
        leg: np.sort(events[(events["leg"] == leg)]["touchdown_s"].dropna().to_numpy())
        for leg in legs
    }
    stance = {
        leg: events[events["leg"] == leg][["touchdown_s", "liftoff_s"]].to_numpy(dtype=float)
        for leg in legs
    }
    r = td[ref]
    rows = []
    for a, b in zip(r[:-1], r[1:], strict=True):
        T = b - a
        row: dict[str, object] = {"start_s": a, "end_s": b, "period_s": T}
        phases, counts = {}, {}
        # Other legs' touchdowns are taken from the stride shifted back by half the beat
        # tolerance, so a leg landing just before the reference leg counts in this stride.
        lead = 0.5 * p.beat_tol * T
        for leg in legs:
            inside = td[leg][(td[leg] >= a - lead - 1e-9) & (td[leg] < b - lead - 1e-9)]
            counts[leg] = len(inside)
            phases[leg] = float(((inside[0] - a) / T) % 1.0) if len(inside) else np.nan
            iv = stance[leg]
            lo = np.where(np.isnan(iv[:, 0]), -np.inf, iv[:, 0])
            hi = np.where(np.isnan(iv[:, 1]), np.inf, iv[:, 1])
            covered = np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0, None).sum()
            row[f"duty.{leg}"] = float(covered / T)
            row[f"phase.{leg}"] = phases[leg]
            row[f"touchdowns.{leg}"] = counts[leg]
        row["beats"] = count_beats(list(phases.values()), p.beat_tol)
        row["order"] = " ".join(
            l for l in sorted(legs, key=lambda l: phases[l] if not np.isnan(phases[l]) else 9)
        )
        if len(legs) == 4:
            row["gait"] = classify(phases, p, counts)
        elif hexapod:
            row["gait"] = classify_hexapod(phases, p, counts)
        else:
            row["gait"] = "irregular"
        rows.append(row)
    return pd.DataFrame(rows)


def circular_mean(x: np.ndarray) -> float:
    """Mean of phases in [0, 1) on the circle (``nan`` if none)."""
    x = x[~np.isnan(x)]
    if len(x) == 0:
        return float("nan")
    a = np.angle(np.mean(np.exp(2j * np.pi * x)))
    return float((a / (2 * np.pi)) % 1.0)


def segment_gait(
    st: pd.DataFrame, legs: list[str], start_s: float, end_s: float, events: pd.DataFrame
) -> dict[str, object]:
    """Gait of a span: the most common stride class (``stand`` if no leg stepped), beats,
    duty factors and limb phases averaged over the strides inside the span."""
    inside = (
        st[(st["start_s"] >= start_s - 1e-9) & (st["end_s"] <= end_s + 1e-9)] if len(st) else st
    )
    td = events.dropna(subset=["touchdown_s"])
    stepped = td[(td["touchdown_s"] >= start_s) & (td["touchdown_s"] <= end_s)]
    if len(inside) == 0:
        gait = "stand" if len(stepped) == 0 else "irregular"
        return {
            "gait": gait,
            "gait_counts": {},
            "strides": 0,
            "beats": 0,
            "duty_factor": {},
            "limb_phase": {},
            "footfall_order": "",
        }
    counts = Counter(inside["gait"])
    gait = counts.most_common(1)[0][0]
    return {
        "gait": gait,
        "gait_counts": dict(counts),
        "strides": int(len(inside)),
        "beats": int(np.median(inside["beats"])),
        "duty_factor": {l: float(inside[f"duty.{l}"].mean()) for l in legs},
        "limb_phase": {l: circular_mean(inside[f"phase.{l}"].to_numpy(dtype=float)) for l in legs},
        "footfall_order": str(Counter(inside["order"]).most_common(1)[0][0]),
    }
