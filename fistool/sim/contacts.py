"""Stance phases and steps from per-tick contact flags: the one definition of a step.

A stance phase is a run of contact; gaps shorter than ``merge_gap_s`` are merged into it (a
foot skidding or bouncing on touchdown) and phases shorter than ``min_stance_s`` are dropped (a
swing foot brushing the ground). A touchdown is the start of a stance phase after the first
instant; the stance that is already going at the start is not a step. The runner's summary and
the analysis (:mod:`fistool.analysis.contacts`) both count steps with :func:`count_steps`, on
the same ticks, so they agree to the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactParams:
    """Debouncing: merge gaps shorter than ``merge_gap_s``, drop stances shorter than
    ``min_stance_s`` (both s)."""

    merge_gap_s: float = 0.03
    min_stance_s: float = 0.03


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


def count_steps(t: np.ndarray, contact: np.ndarray, p: ContactParams | None = None) -> int:
    """Touchdowns in one leg's ``(T,)`` contact flags at times ``t`` (s)."""
    return sum(
        1 for ts, _ in stance_intervals(t, contact, p or ContactParams()) if not np.isnan(ts)
    )
