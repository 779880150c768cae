"""Fig. 2-style figures of a precomputation: FFS/FIS polygons, U and trade-off ratios."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fistool.fis import (
    FORWARD,
    FISTables,
    brake_propel_ratio,
    negative_part,
    positive_part,
    push_ratio,
    utility_profile,
)
from fistool.fis.summary import REFERENCE_SPEED_MPS, TOUCHDOWN_RATIO
from fistool.fis.utility import touchdown_position


def _poly(ax, V, **kw):  # type: ignore[no-untyped-def]
    if len(V) >= 3:
        ax.fill(V[:, 0], V[:, 1], **kw)


def _ffs_fis_figure(plt, tables: FISTables, leg: str, out: Path) -> list[Path]:  # type: ignore[no-untyped-def]
    """FFS at three nodes and the forward FIS, for one leg."""
    l = tables.leg_index(leg)
    x = tables.x[l]
    dt = float(tables.spacing_m[l]) / REFERENCE_SPEED_MPS
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    ax = axes[0]
    picks = [0, tables.n_nodes // 2, tables.n_nodes - 1]
    for i, c in zip(picks, ["tab:blue", "tab:green", "tab:red"], strict=True):
        _poly(ax, tables.ffs(leg, i), alpha=0.35, color=c, label=f"x = {x[i]:+.3f} m")
    ax.set(title=f"{tables.robot} {leg}: feasible force sets", xlabel="Fx [N]", ylabel="Fz [N]")
    ax.axvline(0, color="k", lw=0.5)
    ax.legend(fontsize=8)
    ax = axes[1]
    pf = tables.pfis(leg, FORWARD)
    td = touchdown_position(tables, leg, TOUCHDOWN_RATIO, FORWARD)
    i_td = int(np.argmin(np.abs(x - td)))
    for i, ls, what in (
        (tables.n_nodes - 1, "-", f"full sweep from x = {x[-1]:+.3f} m"),
        (
            i_td,
            "--",
            f"touchdown at ratio {TOUCHDOWN_RATIO}: x = {td:+.3f} m (node {x[i_td]:+.3f})",
        ),
    ):
        V = pf[i] * dt
        _poly(ax, positive_part(V), alpha=0.3, color="tab:orange")
        _poly(ax, negative_part(V), alpha=0.3, color="tab:blue")
        ax.plot(*np.vstack([V, V[:1]]).T, ls, color="k", lw=1, label=what)
    ax.set(
        title=f"forward FIS at {REFERENCE_SPEED_MPS} m/s (⊕ orange, ⊖ blue)",
        xlabel="impulse x [N s]",
        ylabel="impulse z [N s]",
    )
    ax.axvline(0, color="k", lw=0.5)
    ax.legend(fontsize=8)
    fig.tight_layout()
    from fistool.analysis.figures import save

    return save(fig, out, f"ffs_fis_{leg}")


def plot_tables(tables: FISTables, out_dir: str | Path, leg: str | None = None) -> list[Path]:
    """Write ``ffs_fis_<leg>`` for every leg (or ``leg``) and ``utility_ratios`` (PNG and SVG)
    to ``out_dir``.

    Only 2D tables have polygons to draw; for 3D tables only the utility/ratio figure is drawn.
    The FIS panel shows the full forward sweep and the sweep from the touchdown that
    ``fistool precompute`` prints (brake/propel ratio :data:`TOUCHDOWN_RATIO`), at the table node
    nearest it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if tables.dims == 2:
        for name in [leg] if leg else list(tables.legs):
            written += _ffs_fis_figure(plt, tables, name, out)
    leg = leg or tables.legs[0]
    l = tables.leg_index(leg)
    x = tables.x[l]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for k, name in enumerate(tables.legs):
        axes[0].plot(tables.x[k], utility_profile(tables, name, FORWARD), label=name)
    axes[0].set(
        title="utility U, touchdown at the front limit (forward motion)",
        xlabel="foot x relative to hip [m]",
        ylabel="U",
    )
    axes[0].legend(fontsize=8)
    bp = brake_propel_ratio(tables, FORWARD)[l]
    pr = push_ratio(tables)[l]
    axes[1].plot(
        x,
        np.where(np.isfinite(bp), bp, np.nan),
        color="tab:blue",
        label="brake / propel (F#⊖ / F#⊕)",
    )
    axes[1].plot(
        x,
        np.where(np.isfinite(pr), pr, np.nan),
        color="tab:orange",
        label="fwd / bwd push (F#⊖ / Fb⊕)",
    )
    axes[1].axhline(TOUCHDOWN_RATIO, color="k", ls=":", lw=0.8, label=f"ratio {TOUCHDOWN_RATIO}")
    axes[1].set(
        title=f"{leg}: touchdown trade-off ratios",
        xlabel="touchdown foot x [m]",
        ylabel="ratio",
        yscale="log",
    )
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    from fistool.analysis.figures import save

    return written + save(fig, out, "utility_ratios")
