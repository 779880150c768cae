"""Feasible force and impulse sets, leg utility, marginal utility, trade-off ratios; table files."""

from fistool.fis.ffs import feasible_force_set, feasible_force_sets, ffs_hrep, joint_torques
from fistool.fis.io import load_tables, save_tables
from fistool.fis.query import FISQuery, QueryResult
from fistool.fis.sets import (
    BACKWARD,
    FORWARD,
    combined_fis,
    cumulative_pfis,
    negative_part,
    positive_part,
    volume,
)
from fistool.fis.tables import FISParams, FISTables, precompute
from fistool.fis.threshold import marginal_utility_band
from fistool.fis.utility import (
    brake_propel_ratio,
    chebyshev_radius,
    marginal_utility_explicit,
    push_ratio,
    touchdown_position,
    utility,
    utility_profile,
)

__all__ = [
    "BACKWARD",
    "FORWARD",
    "FISParams",
    "FISQuery",
    "FISTables",
    "QueryResult",
    "brake_propel_ratio",
    "chebyshev_radius",
    "combined_fis",
    "cumulative_pfis",
    "feasible_force_set",
    "feasible_force_sets",
    "ffs_hrep",
    "joint_torques",
    "load_tables",
    "marginal_utility_band",
    "marginal_utility_explicit",
    "negative_part",
    "positive_part",
    "precompute",
    "push_ratio",
    "save_tables",
    "touchdown_position",
    "utility",
    "utility_profile",
    "volume",
]
