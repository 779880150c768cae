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
    """Fore foot x against the diagonal hind foot x, relative to the hips, per segment (Fig. 5)."""
    segs = [s for s in segments if s.end_s - s.settled_s > 0.5] or segments
    n = len(segs)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n + 0.5, 3.4), squeeze=False)
    for ax, s in zip(axes[0], segs, strict=True):
        sel = state[(state.index >= s.settled_s) & (state.index <= s.end_s)]
        ax.plot(
            sel["foot.LH.x_hip"],
            sel["foot.RF.x_hip"],
            lw=0.8,
            color=LEG_COLORS["RF"],
            label="RF vs LH",
        )
        ax.plot(
            sel["foot.RH.x_hip"],
            sel["foot.LF.x_hip"],
            lw=0.8,
            color=LEG_COLORS["LF"],
            label="LF vs RH",
        )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(
            f"seg {s.index}: {labels.get(s.index, '')}\n{s.walking_speed_mps:.2f} m/s", fontsize=9
        )
        ax.set_xlabel("hind foot x - hip [m]")
    axes[0][0].set_ylabel("fore foot x - hip [m]")
    axes[0][0].legend(fontsize=7, loc="best")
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
            t, state[f"ctrl.legs.{leg}.utility"], lw=0.8, color=LEG_COLORS.get(leg, "k"), label="U"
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
    np.atleast_1d(axes)[0].legend(
        fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=3, frameon=False
    )
    np.atleast_1d(axes)[-1].set_xlabel("time [s] (ticks: swing onsets)")
    fig.tight_layout()
    return fig


def cot_by_segment(rows: list[dict[str, Any]]) -> Any | None:
    """Cost of transport per segment against speed, labelled with the segment's gait (Fig. 7)."""
    pts = [r for r in rows if r.get("cot", {}).get("abs") is not None]
    if not pts:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    v = [r["speed_mps"] for r in pts]
    ax.plot(v, [r["cot"]["abs"] for r in pts], "o", label="|work| (CoT abs)")
    ax.plot(v, [r["cot"]["positive"] for r in pts], "s", mfc="none", label="positive work")
    for r in pts:
        ax.annotate(
            f"{r['index']}: {r['gait']}",
            (r["speed_mps"], r["cot"]["abs"]),
            fontsize=7,
            xytext=(4, 4),
            textcoords="offset points",
        )
    ax.set_xlabel("speed over the surface [m/s]")
    ax.set_ylabel("mechanical cost of transport [-]")
    ax.legend(fontsize=8)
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
