"""fistool: the Feasible Impulse Set framework for legged robots.

Quick use from a notebook::

    import fistool
    robot = fistool.load_robot("go1")            # or a path to any URDF
    tables = fistool.precompute(robot)            # FFS, pFIS, mixed areas, supports
    fistool.save_tables(tables, "go1.npz")
    q = fistool.FISQuery(tables)                  # per-tick U, U*, membership
"""

import importlib
from typing import TYPE_CHECKING, Any

from fistool.kernel_cache import drop_stale_kernel_caches

drop_stale_kernel_caches()

# Names resolve on first use (PEP 562), so `import fistool` and the CLI start instantly and
# an interrupt during start-up reaches the CLI's handler; type checkers see the real imports.
_EXPORTS = {
    "BACKWARD": "fistool.fis",
    "FISParams": "fistool.fis",
    "FISQuery": "fistool.fis",
    "FISTables": "fistool.fis",
    "FORWARD": "fistool.fis",
    "FistoolError": "fistool.errors",
    "Leg": "fistool.robot",
    "LegSweep": "fistool.robot",
    "ParameterError": "fistool.errors",
    "PolytopeError": "fistool.errors",
    "QueryResult": "fistool.fis",
    "RobotModel": "fistool.robot",
    "RobotModelError": "fistool.errors",
    "RobotOverride": "fistool.robot",
    "TableFileError": "fistool.errors",
    "brake_propel_ratio": "fistool.fis",
    "bundled_names": "fistool.robot",
    "chebyshev_radius": "fistool.fis",
    "combined_fis": "fistool.fis",
    "cumulative_pfis": "fistool.fis",
    "feasible_force_set": "fistool.fis",
    "feasible_force_sets": "fistool.fis",
    "ffs_hrep": "fistool.fis",
    "joint_torques": "fistool.fis",
    "leg_sweep": "fistool.robot",
    "load_override": "fistool.robot",
    "load_robot": "fistool.robot",
    "load_tables": "fistool.fis",
    "marginal_utility_explicit": "fistool.fis",
    "negative_part": "fistool.fis",
    "positive_part": "fistool.fis",
    "precompute": "fistool.fis",
    "push_ratio": "fistool.fis",
    "restrict_leg_motion": "fistool.robot",
    "save_tables": "fistool.fis",
    "touchdown_position": "fistool.fis",
    "utility": "fistool.fis",
    "utility_profile": "fistool.fis",
    "volume": "fistool.fis",
}

if TYPE_CHECKING:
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


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fistool' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
