"""Attitude excursions: how far the base rolls and pitches while it walks."""

from __future__ import annotations

import pandas as pd


def attitude_excursions(
    state: pd.DataFrame, start_s: float | None = None, end_s: float | None = None
) -> dict[str, float | None]:
    """Largest and 95th-percentile ``|roll|`` and ``|pitch|`` of the base in ``[start_s, end_s]``.

    Angles are the logged ZYX Euler angles of the base in the world frame, rad. The 95th
    percentile says how the body moves stride after stride; the maximum catches one bad moment.
    ``None`` when the span holds no samples.
    """
    sel = state
    if start_s is not None:
        sel = sel[sel.index >= start_s]
    if end_s is not None:
        sel = sel[sel.index <= end_s]
    out: dict[str, float | None] = {}
    for name in ("roll", "pitch"):
        a = sel[f"base.rpy.{name}"].abs()
        out[f"{name}_max_rad"] = float(a.max()) if len(a) else None
        out[f"{name}_p95_rad"] = float(a.quantile(0.95)) if len(a) else None
    return out
