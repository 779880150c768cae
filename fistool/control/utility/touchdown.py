"""Touchdown (Sec. III-A): the FIS trade-off ratio's foot x, moved by the recovery rule and the
capture point, as a world target for the swinging foot."""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.utility.recovery import _recovery
from fistool.control.utility.rules import (
    GRAVITY,
    P_CP_GAIN,
    P_HALF_WIDTH,
    P_HEIGHT,
    P_RECOVERY,
    P_SAG_GAIN,
    P_STEP_IN,
    P_STEP_OUT,
    P_SWING_TIME,
    S_COS,
    S_DIRECTION,
    S_SIN,
    FloatArray,
)


@numba.njit(cache=True)
def _touchdown_tick(
    H: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    normals: FloatArray,
    tl: NDArray[np.int64],
    x_min: FloatArray,
    x_max: FloatArray,
    delta: FloatArray,
    td_nominal: FloatArray,
    area: FloatArray,
    xnodes: FloatArray,
    xnodes_u: FloatArray,
    side: FloatArray,
    off_y: FloatArray,
    prm: FloatArray,
    st: FloatArray,
    x: FloatArray,
    td_x: FloatArray,
    swing_dir: NDArray[np.int64],
    lo_cache: FloatArray,
    rec: FloatArray,
    leg: int,
    t: float,
    since_leg: float,
    liftoff_z: float,
    base_vel: FloatArray,
    hip_pos: FloatArray,
    v_cmd: FloatArray,
    stance: NDArray[np.bool_],
    target: FloatArray,
) -> None:
    """Touchdown target of swinging ``leg`` (world, into ``target``): the FIS ratio's foot x,
    moved by the recovery rule if the recovery impulse does not fit, plus the capture point."""
    g = GRAVITY
    remaining = max(prm[P_SWING_TIME] - (t - since_leg), 0.0)
    direction = int(st[S_DIRECTION])
    d = swing_dir[leg] if swing_dir[leg] >= 0 else direction
    x_td = td_nominal[d, leg]
    c, sn = st[S_COS], st[S_SIN]
    vx, vy = base_vel[0], base_vel[1]
    vcx, vcy = v_cmd[0], v_cmd[1]
    if prm[P_RECOVERY] > 0:
        x_td = _recovery(
            H, x0t, deltat, N, normals, tl, delta, area, xnodes, xnodes_u, prm, st, x, td_x,
            lo_cache, rec, leg, x_td, remaining, c * (vcx - vx) + sn * (vcy - vy), stance,
        )  # fmt: skip
    lat = -sn * (vx - vcx) + c * (vy - vcy)  # velocity error across the heading
    fwd = c * (vx - vcx) + sn * (vy - vcy)
    tc = math.sqrt(prm[P_HEIGHT] / g)
    x_td += prm[P_SAG_GAIN] * fwd * tc
    x_td = min(max(x_td, x_min[leg]), x_max[leg])
    step = side[leg] * prm[P_CP_GAIN] * lat * tc
    hw = prm[P_HALF_WIDTH]
    y_td = off_y[leg] + side[leg] * min(max(step, -prm[P_STEP_IN] * hw), prm[P_STEP_OUT] * hw)
    hx = hip_pos[leg, 0] + vx * remaining
    hy = hip_pos[leg, 1] + vy * remaining
    target[0] = hx + c * x_td - sn * y_td
    target[1] = hy + sn * x_td + c * y_td
    target[2] = liftoff_z
