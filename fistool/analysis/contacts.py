"""Contact events per leg from the simulator's contact flags, with debouncing.

A stance phase is a run of contact; gaps shorter than ``merge_gap_s`` are merged into it (a
foot skidding or bouncing on touchdown) and phases shorter than ``min_stance_s`` are dropped (a
swing foot brushing the ground). A touchdown is the start of a stance phase after the log's
first instant; the stance that is already going at t = 0 is not a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class ContactParams:
    """Debouncing: merge gaps shorter than ``merge_gap_s``, drop stances shorter than
    ``min_stance_s`` (both s)."""

    merge_gap_s: float = 0.03
    min_stance_s: float = 0.03


def legs_of(state: pd.DataFrame) -> list[str]:
    """Leg names present in a state frame (``foot.<LEG>.contact`` columns), in log order."""
    return [
        c.split(".")[1] for c in state.columns if c.startswith("foot.") and c.endswith(".contact")
    ]


def stance_intervals(
    t: np.ndarray, contact: np.ndarray, p: ContactParams
) -> list[tuple[float, float]]:
    """``(touchdown_s, liftoff_s)`` of each debounced stance phase; an ongoing stance at the end
    has ``liftoff_s = nan``; one going at the start has ``touchdown_s = nan``."""
    c = np.asarray(contact, dtype=bool)
    if len(c) == 0:
        return []
    d = np.diff(c.astype(np.int8))
    starts = list(np.flatnonzero(d == 1) + 1)
    ends = list(np.flatnonzero(d == -1) + 1)
    if c[0]:
        starts.insert(0, 0)
    if c[-1]:
        ends.append(len(c))
    raw = []
    for s, e in zip(starts, ends, strict=True):
        ts = np.nan if s == 0 else float(t[s])
        te = np.nan if e == len(c) else float(t[e])
        raw.append([ts, te, float(t[s]), float(t[e - 1])])
    merged: list[list[float]] = []
    for iv in raw:
        if merged and iv[2] - merged[-1][3] <= p.merge_gap_s:
            merged[-1][1], merged[-1][3] = iv[1], iv[3]
        else:
            merged.append(iv)
    # A stance that starts within the first merge gap is the one the log began in.
    if merged and not np.isnan(merged[0][0]) and merged[0][2] - float(t[0]) <= p.merge_gap_s:
        merged[0][0] = np.nan
    out = []
    for ts, te, first, last in merged:
        open_end = np.isnan(te) or np.isnan(ts)
        if not open_end and last - first < p.min_stance_s:
            continue
        out.append((ts, te))
    return out


def contact_events(state: pd.DataFrame, p: ContactParams | None = None) -> pd.DataFrame:
    """One row per stance phase: ``leg, touchdown_s, liftoff_s, stance_s, swing_s, surface``.

    ``swing_s`` is the time from this lift-off to the leg's next touchdown; ``surface`` is what
    the foot stood on at touchdown (``ground``, a belt's or a board's name).
    """
    p = p or ContactParams()
    t = state.index.to_numpy(dtype=float)
    rows = []
    for leg in legs_of(state):
        ivs = stance_intervals(t, state[f"foot.{leg}.contact"].to_numpy(), p)
        surf_col = state.get(f"foot.{leg}.surface")
        for k, (ts, te) in enumerate(ivs):
            nxt = ivs[k + 1][0] if k + 1 < len(ivs) else np.nan
            surface = ""
            if surf_col is not None and not np.isnan(ts):
                # The first surface the foot touched in this stance (it may bounce at first).
                i0 = int(np.searchsorted(t, ts))
                i1 = len(t) if np.isnan(te) else int(np.searchsorted(t, te))
                vals = surf_col.iloc[i0:i1]
                hit = vals[vals != ""]
                surface = str(hit.iloc[0]) if len(hit) else ""
            rows.append(
                {
                    "leg": leg,
                    "touchdown_s": ts,
                    "liftoff_s": te,
                    "stance_s": te - ts,
                    "swing_s": nxt - te,
                    "surface": surface,
                }
            )
    return pd.DataFrame(
        rows, columns=["leg", "touchdown_s", "liftoff_s", "stance_s", "swing_s", "surface"]
    )


def steps_per_leg(events: pd.DataFrame, legs: list[str]) -> dict[str, int]:
    """Touchdowns per leg (stance phases that began during the log)."""
    td = events.dropna(subset=["touchdown_s"])
    return {leg: int((td["leg"] == leg).sum()) for leg in legs}


def steps_per_surface(events: pd.DataFrame, legs: list[str]) -> dict[str, dict[str, int]]:
    """Touchdowns per leg and surface."""
    td = events.dropna(subset=["touchdown_s"])
    out: dict[str, dict[str, int]] = {}
    for leg in legs:
        sub = td[td["leg"] == leg]
        out[leg] = {str(k): int(v) for k, v in sub["surface"].value_counts().items()}
    return out
