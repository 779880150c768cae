"""Touchdown (Sec. III-A): the FIS trade-off ratio's foot x, moved by the recovery rule and the
capture point, as a world target for the swinging foot."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.utility.recovery import _recovery
from fistool.control.utility.rules import (
    GRAVITY,
    FloatArray,
)
from fistool.control.utility.structs import (
    KernelData,
    decisions,
    leg_geometry,
    sweep_tables,
)


@numba.njit(cache=True)
def _touchdown_tick(
    # SweepTables
    H: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    normals: FloatArray,
    td_nominal: FloatArray,
    area: FloatArray,
    xnodes: FloatArray,
    xnodes_u: FloatArray,
    # LegGeometry
    tl: NDArray[np.int64],
    x_min: FloatArray,
    x_max: FloatArray,
    margin_x: FloatArray,
    delta: FloatArray,
    neighbours: NDArray[np.int64],
    side: FloatArray,
    off_y: FloatArray,
    # the run's constants and the state records
    prm: NDArray[np.void],
    state: NDArray[np.void],
    # Decisions
    since_ref: FloatArray,
    td_x: FloatArray,
    x: FloatArray,
    U: FloatArray,
    Us: FloatArray,
    u_bar_k: FloatArray,
    miss: FloatArray,
    rule: NDArray[np.int64],
    partners: NDArray[np.bool_],
    plants: NDArray[np.bool_],
    swing_dir: NDArray[np.int64],
    caught: NDArray[np.bool_],
    swing_scale: FloatArray,
    lo_cache: FloatArray,
    rec: FloatArray,
    # this leg and tick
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
    par, st = prm[0], state[0]
    remaining = max(par["swing_time_s"] * swing_scale[leg] - (t - since_leg), 0.0)
    direction = st["direction"]
    d = swing_dir[leg] if swing_dir[leg] >= 0 else direction
    x_td = td_nominal[d, leg]
    c, sn = st["cos"], st["sin"]
    vx, vy = base_vel[0], base_vel[1]
    vcx, vcy = v_cmd[0], v_cmd[1]
    if par["recovery"]:
        x_td = _recovery(
            H, x0t, deltat, N, normals, area, xnodes, xnodes_u, tl, delta, prm, state, x,
            td_x, lo_cache, rec, leg, x_td, remaining, c * (vcx - vx) + sn * (vcy - vy), stance,
        )  # fmt: skip
    lat = -sn * (vx - vcx) + c * (vy - vcy)  # velocity error across the heading
    fwd = c * (vx - vcx) + sn * (vy - vcy)
    tc = math.sqrt(par["hip_height_m"] / g)
    x_td += par["sagittal_gain"] * fwd * tc
    x_td = min(max(x_td, x_min[leg]), x_max[leg])
    step = side[leg] * par["capture_point_gain"] * lat * tc
    hw = par["half_width_m"]
    y_td = off_y[leg] + side[leg] * min(
        max(step, -par["step_in_frac"] * hw), par["step_out_frac"] * hw
    )
    hx = hip_pos[leg, 0] + vx * remaining
    hy = hip_pos[leg, 1] + vy * remaining
    target[0] = hx + c * x_td - sn * y_td
    target[1] = hy + sn * x_td + c * y_td
    target[2] = liftoff_z


@numba.njit(cache=True)
def touchdown_tick(
    d: KernelData,
    leg: Any,
    t: Any,
    since_leg: Any,
    liftoff_z: Any,
    base_vel: Any,
    hip_pos: Any,
    v_cmd: Any,
    stance: Any,
    target: Any,
) -> None:
    """:func:`_touchdown_tick` with its groups from one :class:`~fistool.control.utility.structs.
    KernelData` (one argument to unbox instead of ~45)."""
    return _touchdown_tick(
        *sweep_tables(d),
        *leg_geometry(d),
        d.prm,
        d.state,
        *decisions(d),
        leg,
        t,
        since_leg,
        liftoff_z,
        base_vel,
        hip_pos,
        v_cmd,
        stance,
        target,
    )


@numba.njit(cache=True)
def touchdown_legs(
    d: KernelData,
    swing: Any,
    plant: Any,
    t: Any,
    since_s: Any,
    liftoff_pos: Any,
    base_vel: Any,
    hip_pos: Any,
    v_cmd: Any,
    stance: Any,
    target: Any,
) -> None:
    """:func:`touchdown_tick` of every swinging leg not planted, in leg order, into its row of
    ``target`` (``(n_legs, 3)``)."""
    for leg in range(swing.shape[0]):
        if swing[leg] and not plant[leg]:
            touchdown_tick(
                d, leg, t, since_s[leg], liftoff_pos[leg, 2], base_vel, hip_pos, v_cmd, stance,
                target[leg],
            )  # fmt: skip
