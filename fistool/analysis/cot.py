"""Mechanical cost of transport.

``cot_abs = integral(sum_j |tau_j qd_j| dt) / (m g d)`` counts all joint work, positive and
negative (motors spend energy braking too, and no regeneration is assumed);
``cot_pos = integral(sum_j max(tau_j qd_j, 0) dt) / (m g d)`` counts positive work only. ``d``
is the distance travelled over the surface under the robot (``integral(v_over_surface dt)``), so
a robot walking in place on a treadmill is credited with the belt's travel. Below
``min_distance_m`` the cost is not defined (``None``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

GRAVITY = 9.81


def joint_power(state: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """``(sum |tau qd|, sum max(tau qd, 0))`` per tick, W."""
    tau = state[[c for c in state.columns if c.startswith("joint.tau.")]].to_numpy(dtype=float)
    qd = state[[c for c in state.columns if c.startswith("joint.qd.")]].to_numpy(dtype=float)
    p = tau * qd
    return np.abs(p).sum(axis=1), np.clip(p, 0, None).sum(axis=1)


def cost_of_transport(
    state: pd.DataFrame, mass_kg: float, start_s: float, end_s: float, min_distance_m: float = 0.05
) -> dict[str, float | None]:
    """CoT over ``[start_s, end_s]``: ``{"abs", "positive", "distance_m", "energy_J"}``."""
    sel = state[(state.index >= start_s) & (state.index <= end_s)]
    if len(sel) < 2:
        return {"abs": None, "positive": None, "distance_m": 0.0, "energy_J": 0.0}
    t = sel.index.to_numpy(dtype=float)
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    p_abs, p_pos = joint_power(sel)
    e_abs = float((p_abs * dt).sum())
    e_pos = float((p_pos * dt).sum())
    d = float((sel["base.v_over_surface"].to_numpy(dtype=float) * dt).sum())
    if abs(d) < min_distance_m:
        return {"abs": None, "positive": None, "distance_m": d, "energy_J": e_abs}
    w = mass_kg * GRAVITY * abs(d)
    return {"abs": e_abs / w, "positive": e_pos / w, "distance_m": d, "energy_J": e_abs}
