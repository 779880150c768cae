"""The utility scheduler's shared vocabulary: rule codes logged per leg, the recovery record's
fields, and the layout of the packed parameter and state arrays its compiled kernels share."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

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
RULE_NAMES = (
    "none",
    "utility above threshold",
    "marginal utility above threshold",
    "neighbour in swing",
    "lift-off",
    "workspace limit",
    "lift-off: marginal utility held every spent leg",
)


# Indices into the packed arrays the compiled tick shares with the scheduler object.
# Parameters (float):
P_U_BAR, P_US_BAR, P_MIN_SPEED, P_HYST, P_FILTER_HZ, P_HALF_WIDTH, P_SWING_TIME = range(7)
P_RECOVERY, P_REC_MARGIN, P_MAX_HORIZON, P_CP_GAIN, P_SAG_GAIN = range(7, 12)
P_STEP_IN, P_STEP_OUT, P_MASS, P_HEIGHT, P_ATT_GAIN = range(12, 17)
# Scalar state (float): filtered speed, last tick time (NaN before the first), sweep direction,
# FIS time scale of the first leg, heading cos/sin.
S_V_REL, S_T_LAST, S_DIRECTION, S_DT, S_COS, S_SIN = range(6)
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
# Unit and meaning of each recovery field (NaN while no recovery step is planned).
RECOVERY_DOC = {
    "impulse_x_Ns": ("N s", "horizontal impulse the recovery step must supply"),
    "impulse_z_Ns": ("N s", "vertical impulse over the recovery horizon"),
    "horizon_s": ("s", "time left to supply it"),
    "feasible": ("", "1 if the impulse lies inside the combined FIS", "int"),
    "margin_Ns": ("N s", "distance of the impulse inside (+) or outside (-) the FIS"),
    "nominal_x_m": ("m", "touchdown the impulse ratio gives, from the hip"),
    "touchdown_x_m": ("m", "touchdown chosen for the recovery, from the hip"),
}
