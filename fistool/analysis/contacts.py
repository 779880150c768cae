"""Contact events per leg from the logged contact flags: stance phases, touchdowns, surfaces.

The debouncing that makes a run of contact flags a stance phase, and a touchdown a step, is
:func:`fistool.sim.contacts.stance_intervals`: the runner counts a run's steps with the same
function, so ``fistool run``, ``summary.json`` and a suite's table agree.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from fistool.sim.contacts import ContactParams, stance_intervals

__all__ = [
    "ContactParams",
    "contact_events",
    "legs_of",
    "stance_intervals",
    "steps_per_leg",
    "steps_per_surface",
]


def legs_of(state: pd.DataFrame) -> list[str]:
    """Leg names present in a state frame (``foot.<LEG>.contact`` columns), in log order."""
    return [
        c.split(".")[1] for c in state.columns if c.startswith("foot.") and c.endswith(".contact")
    ]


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
    """Touchdowns per leg (stance phases that began during the log); over a whole log, the
    same as the run's own count (:func:`fistool.sim.contacts.count_steps`)."""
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
