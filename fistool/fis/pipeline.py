"""The ``precompute`` job end to end: load the robot, build the tables, save them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fistool.fis.io import check_writable, save_tables
from fistool.fis.summary import format_summary
from fistool.fis.tables import MAX_MIXED_3D, FISParams, FISTables, Progress, precompute
from fistool.fis.threshold import format_band, marginal_utility_band, partner_set
from fistool.robot import load_override, load_robot
from fistool.robot.model import split_feet


@dataclass(frozen=True)
class PrecomputeResult:
    tables: FISTables
    path: Path
    summary: str
    seconds: float


def run_precompute(
    robot: str,
    *,
    nodes: int = 50,
    hip_height_m: float | None = None,
    mu: float | None = None,
    friction: bool = True,
    dims: int = 2,
    fz_max_N: float | None = None,
    sweep_limit_frac: float | None = None,
    feet: str | None = None,
    override_path: str | None = None,
    out: str | Path | None = None,
    progress: Progress | None = None,
) -> PrecomputeResult:
    """Load ``robot`` (name or URDF path), precompute its tables and write them to ``out``.

    Parameters are checked before any work; the output path is checked before the computation.
    ``progress(stage, done, total)`` follows the computation (see :func:`precompute`).
    """
    params = FISParams(
        n_nodes=nodes,
        hip_height_m=hip_height_m,
        mu=mu,
        friction=friction,
        dims=dims,
        fz_max_N=fz_max_N,
        sweep_limit_frac=sweep_limit_frac,
    )
    override = load_override(override_path) if override_path else None
    foot_list = split_feet(feet, "--feet") if feet else None
    model = load_robot(robot, feet=foot_list, override=override, hip_height_m=hip_height_m)
    path = check_writable(Path(out) if out else Path("reports") / model.name / "fis.npz")
    tables = precompute(model, params, progress)
    written = save_tables(tables, path)
    summary = format_summary(tables)
    if len(model.legs) > 2:
        # The thresholds U*_bar can act at are a property of the robot: say them up front.
        if tables.mixed.size:
            neighbours = {leg.name: leg.neighbours for leg in model.legs}
            sizes = {
                leg.name: (
                    1 + len(leg.neighbours),
                    len(partner_set(model.leg_names, neighbours, leg.name)),
                )
                for leg in model.legs
            }
            band = marginal_utility_band(tables, neighbours)
            summary += "\n\n" + format_band(band, group_sizes=sizes)
            if dims == 3:
                summary += "\n(volumes of the 3D FIS: controller.utility.utility_dims = 3)"
        else:
            summary += (
                f"\n\nU* band: 3D tables carry mixed volumes up to {MAX_MIXED_3D // len(model.legs)}"
                " nodes per leg (--nodes)"
            )
    summary += "".join(f"\nnote: {n}" for n in model.notes)
    return PrecomputeResult(tables, written, summary, float(tables.meta["seconds"]))  # type: ignore[arg-type]
