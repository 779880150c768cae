"""Recovery from disturbances: pushes, and belt starts and stops.

For each disturbance (:func:`fistool.sim.schedules.disturbances`: a push, a change of a belt's
speed) beginning at ``t_d`` (fully acting by ``t_e``, the push's end or the belt ramp's end,
recorded as ``effective_s``), over the window ``[t_d, t_d + window_s]``:

- velocity error: horizontal base velocity over the world minus the commanded velocity (in
  the world); its peak magnitude. Recovery is judged on the error averaged over a centred
  window of ``stride_s`` (about a stride: a trot's period here is 0.55 s), so a gait's own
  within-stride swing does not count as unrecovered;
- recovery time: from ``t_d`` to the start of the first ``hold_s`` during which that averaged
  error stays inside the band and roll and pitch under ``band_rad``, searched from ``t_e``, or
  from the averaged error's peak in the window if that is later and outside the band (``None``:
  not recovered within the window). After a belt start the robot is thus judged once the belt runs at speed and its drag
  has done its worst: go1's split walkway reported "0.00 s" while the error peaked at 0.55 m/s
  a second later, because a first quiet hold came before the drag reached the body. The band is
  ``band_mps``, or 1.5 times the 95th percentile of the averaged error in the ``baseline_s``
  before the disturbance if that is larger;
- steps taken (touchdowns) until recovered (or over the window);
- peak roll and pitch, rad;
- capture-point excursion: the largest distance of the capture point ``p + v sqrt(z/g)`` from
  the centroid of the feet in contact, m;
- fell: the run's fall happened in the window.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

GRAVITY = 9.81


@dataclass(frozen=True)
class RecoveryParams:
    band_mps: float = 0.15
    band_rad: float = 0.1
    hold_s: float = 0.5
    window_s: float = 5.0
    baseline_s: float = 2.0
    stride_s: float = 0.5


def stride_averaged(err: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    """``(N,)`` magnitude of the ``(N, 2)`` error averaged over a centred window of
    ``window_s`` (shrunk at the ends)."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    half = max(int(round(0.5 * window_s / dt)), 0)
    c = np.vstack([np.zeros((1, 2)), np.cumsum(err, axis=0)])
    i = np.arange(len(err))
    lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, len(err))
    mean = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return np.linalg.norm(mean, axis=1)


def velocity_error(state: pd.DataFrame) -> np.ndarray:
    """``(N, 2)`` horizontal base velocity minus the command, world frame, m/s."""
    yaw = state["base.rpy.yaw"].to_numpy(dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    vx_c, vy_c = state["cmd.vx"].to_numpy(dtype=float), state["cmd.vy"].to_numpy(dtype=float)
    ex = state["base.vel.x"].to_numpy(dtype=float) - (c * vx_c - s * vy_c)
    ey = state["base.vel.y"].to_numpy(dtype=float) - (s * vx_c + c * vy_c)
    return np.stack([ex, ey], axis=1)


def recovery_metrics(
    state: pd.DataFrame,
    events: pd.DataFrame,
    disturbance: dict[str, Any],
    fall_time_s: float | None,
    p: RecoveryParams | None = None,
) -> dict[str, Any]:
    """The metrics above for one disturbance."""
    p = p or RecoveryParams()
    t_all = state.index.to_numpy(dtype=float)
    t0 = disturbance["t_s"]
    sel = (t_all >= t0) & (t_all <= t0 + p.window_s)
    t = t_all[sel]
    out = dict(disturbance)
    if len(t) < 2:
        out.update(
            peak_velocity_error_mps=None,
            band_mps=None,
            time_s=None,
            recovered=False,
            steps=0,
            peak_roll_rad=None,
            peak_pitch_rad=None,
            capture_point_excursion_m=None,
            fell=fall_time_s is not None and fall_time_s >= t0,
        )
        return out
    st = state[sel]
    e_vec = velocity_error(st)
    err = np.linalg.norm(e_vec, axis=1)
    avg = stride_averaged(e_vec, t, p.stride_s)
    pre = (t_all >= t0 - p.baseline_s) & (t_all < t0)
    band = p.band_mps
    if pre.sum() > 10:
        before = stride_averaged(velocity_error(state[pre]), t_all[pre], p.stride_s)
        band = max(band, 1.5 * float(np.percentile(before, 95)))
    roll = st["base.rpy.roll"].to_numpy(dtype=float)
    pitch = st["base.rpy.pitch"].to_numpy(dtype=float)
    ok = (avg < band) & (np.abs(roll) < p.band_rad) & (np.abs(pitch) < p.band_rad)
    dt = float(np.median(np.diff(t)))
    need = max(int(round(p.hold_s / dt)), 1)
    t_from = float(disturbance.get("effective_s", t0))
    if avg.max() >= band:  # judged past the worst of it (else from its full effect on)
        t_from = max(t_from, float(t[int(np.argmax(avg))]))
    rec_time = None
    run = 0
    for i, good in enumerate(ok):
        run = run + 1 if good and t[i] >= t_from - 1e-9 else 0
        if run >= need:
            rec_time = float(t[i - need + 1] - t0)
            break
    t_end = t0 + (rec_time if rec_time is not None else p.window_s)
    td = events.dropna(subset=["touchdown_s"])
    steps = int(((td["touchdown_s"] > t0) & (td["touchdown_s"] <= t_end)).sum())
    # Capture point against the centroid of the feet in contact.
    z = st["base.pos.z"].to_numpy(dtype=float)
    k = np.sqrt(np.maximum(z, 1e-3) / GRAVITY)
    cp = np.stack(
        [st["base.pos.x"] + st["base.vel.x"] * k, st["base.pos.y"] + st["base.vel.y"] * k], axis=1
    )
    legs = [c.split(".")[1] for c in st.columns if c.startswith("foot.") and c.endswith(".contact")]
    cont = st[[f"foot.{l}.contact" for l in legs]].to_numpy(dtype=float)
    fx = st[[f"foot.{l}.x" for l in legs]].to_numpy(dtype=float)
    fy = st[[f"foot.{l}.y" for l in legs]].to_numpy(dtype=float)
    n = cont.sum(axis=1)
    has = n > 0
    cx = np.where(has, (fx * cont).sum(axis=1) / np.maximum(n, 1), np.nan)
    cy = np.where(has, (fy * cont).sum(axis=1) / np.maximum(n, 1), np.nan)
    exc = np.hypot(cp[:, 0] - cx, cp[:, 1] - cy)
    out.update(
        peak_velocity_error_mps=float(err.max()),
        band_mps=band,
        time_s=rec_time,
        recovered=rec_time is not None,
        steps=steps,
        peak_roll_rad=float(np.abs(roll).max()),
        peak_pitch_rad=float(np.abs(pitch).max()),
        capture_point_excursion_m=float(np.nanmax(exc)) if np.any(has) else None,
        fell=fall_time_s is not None and t0 <= fall_time_s <= t0 + p.window_s,
    )
    return out
