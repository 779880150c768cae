"""Figures of a run, in the style of the paper's Fig. 4, 5 and 7: gait diagram, phase
portraits, utility traces, cost of transport by segment, recovery plots.

Each function draws one figure and returns the matplotlib Figure; :func:`save` writes it as PNG
and SVG. The Agg backend is selected here (no display needed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fistool.analysis.segments import Segment  # noqa: E402
from fistool.files import atomic_path  # noqa: E402

LEG_COLORS = {"LF": "#1f77b4", "RF": "#d62728", "LH": "#2ca02c", "RH": "#9467bd"}


def save(fig: Any, out_dir: Path, name: str) -> list[Path]:
    """Write ``name.png`` and ``name.svg``; close the figure."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{name}.png", out_dir / f"{name}.svg"]
    with atomic_path(paths[0]) as png, atomic_path(paths[1]) as svg:
        fig.savefig(png, dpi=110)
        fig.savefig(svg)
    plt.close(fig)
    return paths


def _seg_lines(ax: Any, segments: list[Segment], labels: dict[int, str] | None = None) -> None:
    for s in segments:
        if s.start_s > 0:
            ax.axvline(s.start_s, color="0.4", lw=0.8, ls="--")
        if labels and s.index in labels:
            ax.text(
                0.5 * (s.start_s + s.end_s),
                1.02,
                labels[s.index],
                transform=ax.get_xaxis_transform(),
                ha="center",
                fontsize=8,
            )


def gait_diagram(
    events: pd.DataFrame,
    legs: list[str],
    segments: list[Segment],
    t_end: float,
    labels: dict[int, str],
) -> Any:
    """Stance phases per leg over time (bars), segment boundaries and gait labels (Fig. 4)."""
    fig, ax = plt.subplots(figsize=(11, 2.2 + 0.3 * len(legs)))
    order = [l for l in ("LF", "RF", "LH", "RH") if l in legs] + [
        l for l in legs if l not in LEG_COLORS
    ]
    for row, leg in enumerate(order):
        ev = events[events["leg"] == leg]
        bars = []
        for ts, te in ev[["touchdown_s", "liftoff_s"]].to_numpy(dtype=float):
            a = 0.0 if np.isnan(ts) else ts
            b = t_end if np.isnan(te) else te
            bars.append((a, b - a))
        ax.broken_barh(bars, (row - 0.4, 0.8), color=LEG_COLORS.get(leg, "0.3"))
    ax.set_yticks(range(len(order)), order)
    ax.set_ylim(len(order) - 0.5, -0.5)
    ax.set_xlim(0, t_end)
    ax.set_xlabel("time [s]")
    ax.set_title("Gait diagram (bars: stance)", loc="left", fontsize=10, pad=14)
    _seg_lines(ax, segments, labels)
    fig.tight_layout()
    return fig


def phase_portraits(state: pd.DataFrame, segments: list[Segment], labels: dict[int, str]) -> Any:
    """Fore foot x against its diagonal hind foot's, relative to the hips, per segment (Fig. 5).

    One row per diagonal pair (LF-RH, RF-LH), one column per segment (four to a row of
    panels), all at one scale: a pair in phase traces a line, one out of phase a loop."""
    segs = [s for s in segments if s.end_s - s.settled_s > 0.5] or segments
    pairs = (("LF", "RH"), ("RF", "LH"))
    per_row = min(len(segs), 4)
    blocks = -(-len(segs) // per_row)
    fig, axes = plt.subplots(
        2 * blocks, per_row, figsize=(2.9 * per_row + 0.6, 2.9 * 2 * blocks), squeeze=False
    )
    lo, hi = np.inf, -np.inf
    for s in segs:
        sel = state[(state.index >= s.settled_s) & (state.index <= s.end_s)]
        for fore, hind in pairs:
            for leg in (fore, hind):
                x = sel[f"foot.{leg}.x_hip"].to_numpy(dtype=float)
                if len(x):
                    lo, hi = min(lo, np.nanmin(x)), max(hi, np.nanmax(x))
    pad = 0.05 * (hi - lo) if np.isfinite(hi - lo) and hi > lo else 0.01
    for k, s in enumerate(segs):
        sel = state[(state.index >= s.settled_s) & (state.index <= s.end_s)]
        block, col = divmod(k, per_row)
        for p, (fore, hind) in enumerate(pairs):
            ax = axes[2 * block + p][col]
            ax.plot(
                sel[f"foot.{hind}.x_hip"], sel[f"foot.{fore}.x_hip"], lw=0.7, color=LEG_COLORS[fore]
            )
            if np.isfinite(lo):
                ax.set_xlim(lo - pad, hi + pad)
                ax.set_ylim(lo - pad, hi + pad)
            ax.set_aspect("equal")
            ax.set_title(
                f"seg {s.index}: {labels.get(s.index, '')}, {s.walking_speed_mps:.2f} m/s\n"
                f"{fore} vs {hind}",
                fontsize=8,
            )
            ax.tick_params(labelsize=7)
            ax.set_xlabel(f"{hind} x - hip [m]", fontsize=8)
            ax.set_ylabel(f"{fore} x - hip [m]", fontsize=8)
    for k in range(len(segs), blocks * per_row):  # empty panels of the last row of blocks
        block, col = divmod(k, per_row)
        axes[2 * block][col].set_visible(False)
        axes[2 * block + 1][col].set_visible(False)
    fig.tight_layout()
    return fig


def utility_traces(
    state: pd.DataFrame, legs: list[str], segments: list[Segment], thresholds: dict[str, float]
) -> Any | None:
    """U and U* per leg with thresholds and swing onsets, when the controller logged them."""
    u_cols = [f"ctrl.legs.{l}.utility" for l in legs]
    if not all(c in state.columns for c in u_cols):
        return None
    fig, axes = plt.subplots(len(legs), 1, figsize=(11, 1.4 * len(legs) + 0.6), sharex=True)
    t = state.index.to_numpy(dtype=float)
    for ax, leg in zip(np.atleast_1d(axes), legs, strict=True):
        ax.plot(
            t,
            state[f"ctrl.legs.{leg}.utility"],
            lw=0.8,
            color=LEG_COLORS.get(leg, "k"),
            label="U (in each leg's colour)",
        )
        mu_col = f"ctrl.legs.{leg}.marginal_utility"
        if mu_col in state.columns:
            ax.plot(t, state[mu_col], lw=0.8, color="0.5", label="U*")
        for name, v in thresholds.items():
            ax.axhline(v, color="k", lw=0.6, ls=":")
            ax.annotate(
                f"{name} {v:g}",
                (1.005, v),
                xycoords=("axes fraction", "data"),
                fontsize=7,
                va="center",
                annotation_clip=False,
            )
        ub = f"ctrl.legs.{leg}.utility_threshold"
        if ub in state.columns:  # U_bar as the attitude term set it for this leg
            ax.plot(t, state[ub], lw=0.6, color="C1", alpha=0.8, label="U_bar (leg)")
        sw = state.get(f"ctrl.legs.{leg}.swing")
        if sw is not None:
            onsets = t[1:][(np.diff(sw.to_numpy()) > 0)]
            ax.vlines(onsets, 0, 1, color="k", lw=0.5, alpha=0.5)
        ax.set_ylabel(leg)
        ax.set_ylim(-0.05, 1.05)
    # One legend for every panel, above them (the panels differ only in the leg).
    np.atleast_1d(axes)[0].legend(
        fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=4, frameon=False
    )
    np.atleast_1d(axes)[-1].set_xlabel("time [s] (ticks: swing onsets)")
    fig.tight_layout()
    return fig


def cot_by_segment(rows: list[dict[str, Any]]) -> Any | None:
    """Cost of transport per segment over time, each named by its gait, above the speed asked
    over the surface (Fig. 7): a bar per segment over its measured span."""
    pts = [r for r in rows if r.get("cot", {}).get("abs") is not None]
    if not pts:
        return None
    fig, (ax, axv) = plt.subplots(
        2, 1, figsize=(9, 4.8), sharex=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    for n, r in enumerate(pts):
        a, b = r["settled_s"], r["end_s"]
        ax.hlines(r["cot"]["abs"], a, b, color="C0", lw=3, label="|work|" if n == 0 else None)
        ax.hlines(
            r["cot"]["positive"], a, b, color="C1", lw=3, label="positive work" if n == 0 else None
        )
        ax.annotate(
            f"{chr(65 + n) if n < 26 else n}: {r['gait']}\n{r['speed_mps']:.2f} m/s",
            ((a + b) / 2, r["cot"]["abs"]),
            xytext=(0, 5),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=7,
        )
    top = max(r["cot"]["abs"] for r in pts)
    ax.set_ylim(0, top * 1.3)
    ax.set_ylabel("mechanical CoT [-]")
    ax.legend(fontsize=8, loc="lower right")
    t = [x for r in rows for x in (r["start_s"], r["end_s"])]
    v = [r["walking_speed_mps"] for r in rows for _ in (0, 1)]
    axv.plot(t, v, color="k", lw=1)
    axv.set_ylabel("asked [m/s]", fontsize=8)
    axv.set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def recovery_plot(
    state: pd.DataFrame, recoveries: list[dict[str, Any]], band_mps: float
) -> Any | None:
    """Velocity error around each disturbance, with the band and the recovery time."""
    if not recoveries:
        return None
    from fistool.analysis.recovery import velocity_error

    err = np.linalg.norm(velocity_error(state), axis=1)
    t = state.index.to_numpy(dtype=float)
    n = len(recoveries)
    fig, axes = plt.subplots(1, n, figsize=(4 * n, 3), squeeze=False)
    for ax, r in zip(axes[0], recoveries, strict=True):
        sel = (t >= r["t_s"] - 0.5) & (t <= r["t_s"] + 5.0)
        ax.plot(t[sel] - r["t_s"], err[sel], lw=0.8)
        ax.axhline(band_mps, color="k", ls=":", lw=0.7)
        if r.get("time_s") is not None:
            ax.axvline(r["time_s"], color="g", lw=0.8)
        ax.set_title(f"{r['kind']} at {r['t_s']:.1f} s", fontsize=9)
        ax.set_xlabel("time after disturbance [s]")
    axes[0][0].set_ylabel("|velocity error| [m/s]")
    fig.tight_layout()
    return fig
