"""Per-leg summary of a precomputation, as rows and as a printable table."""

from __future__ import annotations

import numpy as np

from fistool.fis.sets import BACKWARD, FORWARD
from fistool.fis.tables import FISTables
from fistool.fis.utility import touchdown_position

REFERENCE_SPEED_MPS = 0.5  # speed at which FIS areas are reported (dt = delta / v)
TOUCHDOWN_RATIO = 0.9  # brake/propel ratio of the touchdown x reported (the paper's)


def summary_rows(
    tables: FISTables, speed_mps: float = REFERENCE_SPEED_MPS
) -> list[dict[str, object]]:
    """One dict per leg: sweep range, nodes, singular and Fz-capped nodes, full-sweep FIS sizes.

    FIS sizes are areas in (N s)^2 (volumes in (N s)^3 in 3D) at ``speed_mps``.
    """
    rows = []
    for l, leg in enumerate(tables.legs):
        dt = float(tables.spacing_m[l]) / speed_mps
        scale = dt**tables.dims
        rows.append(
            {
                "leg": leg,
                "x_min_m": float(tables.x[l, 0]),
                "x_max_m": float(tables.x[l, -1]),
                "nodes": tables.n_nodes,
                "singular_nodes": [int(i) for i in np.flatnonzero(tables.singular[l])],
                "fz_capped_nodes": int(tables.cap_active[l].sum()),
                "fis_forward": float(tables.volume[FORWARD, l, -1] * scale),
                "fis_backward": float(tables.volume[BACKWARD, l, 0] * scale),
                "touchdown_x_m": touchdown_position(tables, leg, TOUCHDOWN_RATIO, "forward"),
            }
        )
    return rows


def format_summary(tables: FISTables, speed_mps: float = REFERENCE_SPEED_MPS) -> str:
    """A fixed-width table of :func:`summary_rows`."""
    unit = "(N s)^2" if tables.dims == 2 else "(N s)^3"
    p = tables.params
    head = (
        f"{tables.robot}: {len(tables.legs)} legs, {p.dims}D, {p.n_nodes} nodes, hip height "
        f"{p.hip_height_m:.3f} m, mu {p.mu if p.friction else 'off'}, Fz cap {p.fz_max_N:.0f} N\n"
        f"FIS sizes for the full sweep at {speed_mps} m/s in {unit}; touchdown x for a "
        f"brake/propel ratio of {TOUCHDOWN_RATIO}\n"
    )
    cols = f"{'leg':<4} {'x range [m]':>17} {'nodes':>5} {'singular':>9} {'Fz-capped':>9} "
    cols += f"{'FIS fwd':>10} {'FIS bwd':>10} {'touchdown x':>11}"
    lines = [head + cols, "-" * len(cols)]
    for r in summary_rows(tables, speed_mps):
        sing = r["singular_nodes"]
        assert isinstance(sing, list)
        lines.append(
            f"{r['leg']:<4} {r['x_min_m']:+8.3f}..{r['x_max_m']:+7.3f} {r['nodes']:>5} "
            f"{len(sing):>9} {r['fz_capped_nodes']:>9} {r['fis_forward']:>10.4g} "
            f"{r['fis_backward']:>10.4g} {r['touchdown_x_m']:>+11.3f}"
        )
    return "\n".join(lines)


def format_provenance(tables: FISTables) -> str:
    """When and with which package versions a loaded table file was made."""
    packages = tables.meta.get("packages", {})
    if not isinstance(packages, dict):  # load_tables checks files; tables made in memory have none
        packages = {}
    made = ", ".join(f"{k} {v}" for k, v in packages.items())
    return f"made {tables.meta.get('created')} with {made}"
