"""The utility scheduler's shared vocabulary: rule codes logged per leg, the recovery record's
fields, and the constants of the onset layers (the kernels' typed structures: ``structs``)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fistool.records import Field

FloatArray = NDArray[np.float64]
GRAVITY = 9.81
# Legs whose touchdowns lie within this fraction of a swing time of each other landed together
# (a trot's diagonal pair lands within a few ms; a walk's legs a quarter cycle apart).
TOGETHER_FRAC = 0.3
# The attitude term lifts a leg sooner only if no other support is more spent by this much U.
SPENT_MARGIN = 0.05
# Rule codes logged per leg each tick.
RULE_NONE, RULE_UTILITY_HIGH, RULE_MARGINAL_HIGH, RULE_NEIGHBOUR, RULE_SWING, RULE_WORKSPACE = (
    range(6)
)
RULE_YIELD = 6
RULE_CAPTURE = 7
RULE_NAMES = (
    "none",
    "utility above threshold",
    "marginal utility above threshold",
    "neighbour in swing",
    "lift-off",
    "workspace limit",
    "lift-off: marginal utility held every spent leg",
    "lift-off: capture point outside the support",
)


# Per-leg recovery record (float), logged as ``recovery.*``.
RECOVERY_FIELDS = (
    "impulse_x_Ns",
    "impulse_z_Ns",
    "horizon_s",
    "feasible",
    "margin_Ns",
    "nominal_x_m",
    "touchdown_x_m",
)
# The recovery record as logged fields (``recovery.*``; NaN while no recovery step is planned).
RECOVERY_TERMS = (
    Field("impulse_x_Ns", "N s", "horizontal impulse the recovery step must supply"),
    Field("impulse_z_Ns", "N s", "vertical impulse over the recovery horizon"),
    Field("horizon_s", "s", "time left to supply it"),
    Field("feasible", "", "1 if the impulse lies inside the combined FIS", "int"),
    Field("margin_Ns", "N s", "distance of the impulse inside (+) or outside (-) the FIS"),
    Field("nominal_x_m", "m", "touchdown the impulse ratio gives, from the hip"),
    Field("touchdown_x_m", "m", "touchdown chosen for the recovery, from the hip"),
)
assert tuple(f.name for f in RECOVERY_TERMS) == RECOVERY_FIELDS
