"""fistool: the Feasible Impulse Set framework for legged robots.

Quick use from a notebook::

    import fistool
    robot = fistool.load_robot("go1")            # or a path to any URDF
    tables = fistool.precompute(robot)            # FFS, pFIS, mixed areas, supports
    fistool.save_tables(tables, "go1.npz")
    q = fistool.FISQuery(tables)                  # per-tick U, U*, membership
"""

from fistool.errors import (
    FistoolError,
    ParameterError,
    PolytopeError,
    RobotModelError,
    TableFileError,
)
from fistool.fis import (
    BACKWARD,
    FORWARD,
    FISParams,
    FISQuery,
    FISTables,
    QueryResult,
    brake_propel_ratio,
    chebyshev_radius,
    combined_fis,
    cumulative_pfis,
    feasible_force_set,
    feasible_force_sets,
    ffs_hrep,
    joint_torques,
    load_tables,
    marginal_utility_explicit,
    negative_part,
    positive_part,
    precompute,
    push_ratio,
    save_tables,
    touchdown_position,
    utility,
    utility_profile,
    volume,
)
from fistool.robot import (
    Leg,
    LegSweep,
    RobotModel,
    RobotOverride,
    bundled_names,
    leg_sweep,
    load_override,
    load_robot,
    restrict_leg_motion,
)

__version__ = "0.1.0"

__all__ = [
    "BACKWARD",
    "FORWARD",
    "FISParams",
    "FISQuery",
    "FISTables",
    "FistoolError",
    "Leg",
    "LegSweep",
    "ParameterError",
    "PolytopeError",
    "QueryResult",
    "RobotModel",
    "RobotModelError",
    "RobotOverride",
    "TableFileError",
    "__version__",
    "brake_propel_ratio",
    "bundled_names",
    "chebyshev_radius",
    "combined_fis",
    "cumulative_pfis",
    "feasible_force_set",
    "feasible_force_sets",
    "ffs_hrep",
    "joint_torques",
    "leg_sweep",
    "load_override",
    "load_robot",
    "load_tables",
    "marginal_utility_explicit",
    "negative_part",
    "positive_part",
    "precompute",
    "push_ratio",
    "restrict_leg_motion",
    "save_tables",
    "touchdown_position",
    "utility",
    "utility_profile",
    "volume",
]
