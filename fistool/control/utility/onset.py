"""Swing onset (Sec. III-B): U and U*, the support a lift leaves and the attitude term, and the
compiled tick that applies the layers to every stance leg."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.support import stance_hull
from fistool.control.utility.rules import (
    GRAVITY,
    RULE_CAPTURE,
    RULE_MARGINAL_HIGH,
    RULE_NEIGHBOUR,
    RULE_SWING,
    RULE_UTILITY_HIGH,
    RULE_WORKSPACE,
    RULE_YIELD,
    SPENT_MARGIN,
    TOGETHER_FRAC,
    FloatArray,
)
from fistool.control.utility.structs import (
    KernelData,
    decisions,
    leg_geometry,
    utility_tables,
)
from fistool.fis.query import utilities_kernel, utilities_kernel_3d


@numba.njit(cache=True)
def _utilities(
    dims: int,
    C2: FloatArray,
    C3: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    mask: NDArray[np.bool_],
    xt: FloatArray,
    tdt: FloatArray,
    dirs: NDArray[np.int64],
    dtt: FloatArray,
    Ut: FloatArray,
    Ust: FloatArray,
) -> None:
    """U and U* from the 2D (areas) or 3D (volumes) tables."""
    if dims == 3:
        utilities_kernel_3d(C3, x0t, deltat, N, mask, xt, tdt, dirs, dtt, Ut, Ust)
    else:
        utilities_kernel(C2, x0t, deltat, N, mask, xt, tdt, dirs, dtt, Ut, Ust)


@numba.njit(cache=True)
def _support_miss(
    partner: NDArray[np.bool_],
    stance: NDArray[np.bool_],
    foot_pos: FloatArray,
    com: FloatArray,
    c: float,
    sn: float,
    shift: float,
) -> float:
    """Fore-aft distance (m, along the heading ``(c, sn)``) by which the support left by a
    lifting leg misses the CoM: the stance feet except its ``partner`` legs (itself and the legs
    that will lift with it: see :func:`_partners`), each moved by ``-shift`` along the
    heading. The
    heading line through the CoM crosses their convex hull in ``[s_lo, s_hi]``; the result is
    ``-s_hi`` if that lies behind the CoM (> 0), ``-s_lo`` if ahead (< 0), 0 if it holds the CoM
    or the line misses the hull (a lateral miss no timing can mend)."""
    n = foot_pos.shape[0]
    s_lo, s_hi = math.inf, -math.inf
    for i in range(n):
        if not stance[i] or partner[i]:
            continue
        dx, dy = foot_pos[i, 0] - com[0], foot_pos[i, 1] - com[1]
        si, li = c * dx + sn * dy - shift, -sn * dx + c * dy
        if li == 0.0:
            s_lo, s_hi = min(s_lo, si), max(s_hi, si)
        for j in range(i + 1, n):
            if not stance[j] or partner[j]:
                continue
            ex, ey = foot_pos[j, 0] - com[0], foot_pos[j, 1] - com[1]
            sj, lj = c * ex + sn * ey - shift, -sn * ex + c * ey
            if li * lj < 0.0:  # the segment crosses the heading line
                s = si + (sj - si) * li / (li - lj)
                s_lo, s_hi = min(s_lo, s), max(s_hi, s)
    if s_hi < s_lo or (s_lo <= 0.0 <= s_hi):
        return 0.0
    return -s_hi if s_hi < 0.0 else -s_lo


@numba.njit(cache=True)
def _capture_leg(
    stance: NDArray[np.bool_],
    foot_pos: FloatArray,
    com: FloatArray,
    v_err: FloatArray,
    omega: float,
    busy: NDArray[np.bool_],
) -> int:
    """The stance leg to step with because the capture point has left the support, or -1.

    The capture point ``com + v_err / omega`` (``v_err`` the body's horizontal velocity over
    the ground less the command, world; ``omega = sqrt(g / h)``) is where the CoP must lie for
    the body to come to rest over it (the linear inverted pendulum); outside the hull of the
    stance feet no force the stance legs can give stops the body, and only a step can (Pratt
    et al., the paper's [39]). The leg: of the two feet on the hull edge the capture point lies
    farthest beyond, the one nearest to it whose neighbours are in stance (``busy`` false).
    Fewer than three stance feet make no polygon (a trot's diagonal, which the gait itself
    replaces within a swing): -1."""
    n = foot_pos.shape[0]
    hx, hy, nv = stance_hull(stance, foot_pos)
    if nv < 3:
        return -1
    px, py = com[0] + v_err[0] / omega, com[1] + v_err[1] / omega
    worst, edge = 0.0, -1
    for i in range(nv):
        j = (i + 1) % nv
        ux, uy = hx[j] - hx[i], hy[j] - hy[i]
        ll = math.hypot(ux, uy)
        if ll == 0.0:
            continue
        out = (uy * (px - hx[i]) - ux * (py - hy[i])) / ll  # > 0: beyond this edge (ccw hull)
        if out > worst:
            worst, edge = out, i
    if edge < 0:
        return -1
    best, best_d = -1, math.inf
    for v in (edge, (edge + 1) % nv):
        for k in range(n):
            if stance[k] and not busy[k] and foot_pos[k, 0] == hx[v] and foot_pos[k, 1] == hy[v]:
                d = math.hypot(hx[v] - px, hy[v] - py)
                if d < best_d:
                    best, best_d = k, d
    return best


@numba.njit(cache=True)
def _catching_leg(
    k0: int,
    stance: NDArray[np.bool_],
    busy: NDArray[np.bool_],
    partner: NDArray[np.bool_],
    foot_pos: FloatArray,
    com: FloatArray,
    v_err: FloatArray,
    tol: float,
) -> int:
    """The leg to step with (it lifts with its free partners) once :func:`_capture_leg` has
    named ``k0``: the one whose lift leaves the support reaching farthest ahead of the CoM along
    the velocity error ``v_err``, where the stance feet can put the centre of pressure that
    slows the body (the linear inverted pendulum: the CoM accelerates away from it). ``k0``
    unless another reaches farther by more than ``tol`` (m), or leaves fewer than two feet.

    A push at 45 deg to a trot's diagonals: ``k0``, the foot nearest the capture point, lifted
    with its diagonal partner and left the other diagonal, a line across the push through
    where the CoM had stood; no force of those feet slows the body, which rolled over that line
    (anymal_c standing fell at 1 N s/kg). Lifting the other pair leaves the diagonal along the
    push, the leading foot still down."""
    vn = math.hypot(v_err[0], v_err[1])
    if vn == 0.0:
        return k0
    ux, uy = v_err[0] / vn, v_err[1] / vn
    n = foot_pos.shape[0]
    best, best_reach = k0, -math.inf
    reach0 = -math.inf
    for k in range(n):
        if not stance[k] or busy[k]:
            continue
        reach, left = -math.inf, 0
        for j in range(n):
            if not stance[j] or (partner[k, j] and not busy[j]) or j == k:
                continue
            left += 1
            reach = max(reach, (foot_pos[j, 0] - com[0]) * ux + (foot_pos[j, 1] - com[1]) * uy)
        if left < 2:
            continue
        if k == k0:
            reach0 = reach
        if reach > best_reach:
            best, best_reach = k, reach
    return k0 if best_reach <= reach0 + tol else best


@numba.njit(cache=True)
def _partners(
    since_s: FloatArray, neighbours: NDArray[np.int64], together_s: float
) -> NDArray[np.bool_]:
    """``(n, n)``: legs j that share leg k's stance: landed within ``together_s`` of it, and
    with it the largest set of such legs no two of which neighbour each other (layer 3 keeps
    neighbours from swinging together): a trot's diagonal pair, a hexapod's tripod. Among sets
    of that size, the one whose touchdowns lie closest to k's. Each leg is its own partner.

    From a square stance every leg landed together; without the second condition a hexapod's
    front leg took the three legs it does not neighbour (both hind legs among them, which
    neighbour each other) as one support with it."""
    n = len(since_s)
    out = np.zeros((n, n), dtype=np.bool_)
    nbr = np.zeros((n, n), dtype=np.bool_)
    for k in range(n):
        for j in neighbours[k]:
            if j >= 0:
                nbr[k, j] = True
                nbr[j, k] = True
    cand = np.empty(n, dtype=np.int64)
    for k in range(n):
        out[k, k] = True
        m = 0
        for j in range(n):
            if j != k and not nbr[k, j] and abs(since_s[j] - since_s[k]) < together_s:
                cand[m] = j
                m += 1
        m = min(m, 12)  # 4096 subsets at most; legged robots have far fewer candidates
        best, best_size, best_cost = 0, 0, math.inf
        for mask in range(1 << m):
            size, cost, ok = 0, 0.0, True
            for a in range(m):
                if mask >> a & 1:
                    size += 1
                    cost += abs(since_s[cand[a]] - since_s[k])
                    for b in range(a):
                        if mask >> b & 1 and nbr[cand[a], cand[b]]:
                            ok = False
            if ok and (size > best_size or (size == best_size and cost < best_cost)):
                best, best_size, best_cost = mask, size, cost
        for a in range(m):
            if best >> a & 1:
                out[k, cand[a]] = True
    return out


@numba.njit(cache=True)
def _liftoffs_tick(
    # UtilityTables
    u_dims: int,
    u_C2: FloatArray,
    u_C3: FloatArray,
    u_x0: FloatArray,
    u_delta: FloatArray,
    u_N: int,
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
    # Tick
    t: float,
    R: FloatArray,
    com: FloatArray,
    foot_pos: FloatArray,
    hip_pos: FloatArray,
    base_vel: FloatArray,
    surface_vel: FloatArray,
    v_cmd: FloatArray,
    swing: NDArray[np.bool_],
    landed: NDArray[np.bool_],
    since_s: FloatArray,
    out: NDArray[np.int64],
) -> int:
    """One tick of swing onset (the four layers); the legs to lift go to
    ``out`` in order, their count is returned. ``state``'s record and the decisions are
    updated in place. Parameters: the groups of ``structs``, unpacked."""
    par, st = prm[0], state[0]
    n = len(tl)
    L = len(u_x0)
    # Heading, foot x over each hip, the body's filtered speed over its feet, sweep direction.
    nrm = math.hypot(R[0, 0], R[1, 0])
    if nrm == 0:
        nrm = 1.0
    c, sn = R[0, 0] / nrm, R[1, 0] / nrm
    st["cos"], st["sin"] = c, sn
    # A stance leg whose foot has not found the ground yet (its swing ran out of time) is no
    # support: it neither counts in U* nor lets its neighbours lift (layer 3), else a diagonal
    # pair lifts over a foot still reaching down and the body has one leg left.
    stance = np.empty(n, dtype=np.bool_)
    for k in range(n):
        x[k] = c * (foot_pos[k, 0] - hip_pos[k, 0]) + sn * (foot_pos[k, 1] - hip_pos[k, 1])
        stance[k] = (not swing[k]) and landed[k]
        # U's reference: the foot where it first carries the body in this stance.
        if stance[k] and since_s[k] != since_ref[k]:
            since_ref[k] = since_s[k]
            td_x[k] = x[k]
    v_now = c * (base_vel[0] - surface_vel[0]) + sn * (base_vel[1] - surface_vel[1])
    if math.isnan(st["t_last"]):
        st["v_rel"] = v_now
    else:
        a = 1.0 - math.exp(-2.0 * math.pi * par["filter_hz"] * max(t - st["t_last"], 0.0))
        st["v_rel"] += a * (v_now - st["v_rel"])
    st["t_last"] = t
    direction = st["direction"]
    if direction == 0 and st["v_rel"] < -par["hysteresis_mps"]:
        direction = 1
    elif direction == 1 and st["v_rel"] > par["hysteresis_mps"]:
        direction = 0
    st["direction"] = direction
    v = max(abs(st["v_rel"]), par["min_speed_mps"])
    st["dt"] = delta[0] / v

    # U and U* of the stance legs (table leg order).
    xt, tdt, dtt = np.zeros(L), np.zeros(L), np.ones(L)
    mask = np.zeros(L, dtype=np.bool_)
    dirs = np.full(L, direction, dtype=np.int64)
    for k in range(n):
        l = tl[k]
        xt[l], tdt[l], dtt[l], mask[l] = x[k], td_x[k], u_delta[l] / v, stance[k]
    Ut, Ust = np.empty(L), np.empty(L)
    _utilities(u_dims, u_C2, u_C3, u_x0, u_delta, u_N, mask, xt, tdt, dirs, dtt, Ut, Ust)
    for k in range(n):
        U[k], Us[k] = Ut[tl[k]], Ust[tl[k]]

    u_bar = par["u_bar"]
    gain = par["attitude_gain"]
    shift = st["v_rel"] * 0.5 * par["swing_time_s"]  # feet over the body until mid-swing
    sgn = 1.0 if direction == 0 else -1.0
    ub_max = 0.5 * (1.0 + u_bar) if gain > 0.0 else u_bar  # highest U_bar the term may set
    together = TOGETHER_FRAC * par["swing_time_s"]
    partner = _partners(since_ref, neighbours, together)  # by their last touchdowns
    # Element by element: a slice assignment compiles numba's shape-mismatch error path, seconds
    # of a first run's compile.
    for i in range(n):
        for j in range(n):
            partners[i, j] = partner[i, j]
    swinging = np.empty(n, dtype=np.bool_)
    near = np.empty(n, dtype=np.bool_)
    key = np.empty(n)
    # The body's velocity error over the ground and its capture point's distance from the CoM
    # (m), for layer 0, the lateral workspace limit and the swings a push hastens.
    ex = base_vel[0] - surface_vel[0] - v_cmd[0]
    ey = base_vel[1] - surface_vel[1] - v_cmd[1]
    omega = math.sqrt(GRAVITY / par["hip_height_m"])
    capture_m = math.hypot(ex, ey) / omega
    lat_lim = par["lateral_workspace_frac"] * par["half_width_m"]
    if capture_m > 0.1 * par["half_width_m"]:
        # Only a body at rest (capture point within a tenth of a half-width): a foot the moving
        # body leaves behind is the capture layer's to move (lifted while go1 fell sideways
        # after a push, the foot left the body on a diagonal).
        lat_lim = 0.0
    for k in range(n):
        swinging[k] = not stance[k]
        plants[k] = False
        if direction == 0:
            near[k] = stance[k] and x[k] <= x_min[k] + margin_x[k]
        else:
            near[k] = stance[k] and x[k] >= x_max[k] - margin_x[k]
        if stance[k] and lat_lim > 0.0 and t - since_s[k] > par["swing_time_s"]:
            y_off = -sn * (foot_pos[k, 0] - hip_pos[k, 0]) + c * (foot_pos[k, 1] - hip_pos[k, 1])
            if abs(y_off - off_y[k]) > lat_lim:
                near[k] = True
        key[k] = U[k] if stance[k] else 9.0
    # Legs at their workspace limit first, then by utility, lowest first (insertion sort, stable:
    # ties keep the leg order).
    order = np.arange(n)
    for i in range(1, n):
        j = i
        while j > 0:
            a, b = order[j], order[j - 1]
            if (near[a] and not near[b]) or (near[a] == near[b] and key[a] < key[b]):
                order[j], order[j - 1] = b, a
                j -= 1
            else:
                break
    n_out = 0
    captured = np.zeros(n, dtype=np.bool_)  # lifted by layer 0 this tick
    if par["capture_step"]:
        # Layer 0: a capture point outside the support lifts the leg that can catch the body.
        # Busy: a neighbour swings, or the leg landed within half a swing (it has to carry
        # the body it was placed to catch: re-lifted at once, go1's catching foot left the
        # ground again and the body rolled over).
        busy0 = np.zeros(n, dtype=np.bool_)
        for k in range(n):
            if t - since_s[k] < 0.5 * par["swing_time_s"]:
                busy0[k] = True
            for j in neighbours[k]:
                if j >= 0 and swinging[j]:
                    busy0[k] = True
        v_err = np.empty(2)
        v_err[0], v_err[1] = ex, ey
        k0 = _capture_leg(stance, foot_pos, com, v_err, omega, busy0)
        if k0 >= 0:
            # Ties within a tenth of the stance half-width: along an axis both diagonals reach
            # equally far, and the capture point's leg stays.
            k0 = _catching_leg(
                k0, stance, busy0, partner, foot_pos, com, v_err, 0.1 * par["half_width_m"]
            )
            # With its partners, as one support (from a square stance: its diagonal).
            for k in range(n):
                if (k == k0 or partner[k0, k]) and stance[k] and not busy0[k]:
                    rule[k] = RULE_CAPTURE
                    captured[k] = True
                    u_bar_k[k], miss[k] = math.nan, math.nan
                    out[n_out] = k
                    n_out += 1
                    swinging[k] = True
                    stance[k] = False
                    mask[tl[k]] = False
    for k in order:
        if captured[k]:
            continue
        if not stance[k]:
            rule[k] = RULE_SWING
            u_bar_k[k], miss[k] = math.nan, math.nan
            continue
        busy = False
        for j in neighbours[k]:
            if j >= 0 and swinging[j]:
                busy = True
        if near[k]:
            rule[k] = RULE_WORKSPACE
            u_bar_k[k], miss[k] = math.nan, math.nan
            if busy:
                # Plant the neighbours that are past mid-swing (landing near their target); one
                # that has just lifted finishes its swing (else all legs thrash).
                for j in neighbours[k]:
                    if (
                        j >= 0
                        and swing[j]
                        and not caught[j]
                        and t - since_s[j] > 0.5 * par["swing_time_s"]
                    ):
                        plants[j] = True
                continue
            out[n_out] = k
            n_out += 1
            swinging[k] = True
            stance[k] = False
            mask[tl[k]] = False
            continue
        # The attitude term: U_bar moved by how far the support left would miss the CoM.
        e = _support_miss(partner[k], stance, foot_pos, com, c, sn, shift)
        miss[k] = e
        ub = u_bar
        span = abs(td_x[k] - x[k])
        if gain > 0.0 and span > 1e-3 and U[k] < 1.0:
            ub = u_bar + gain * sgn * e * (1.0 - U[k]) / span
            ub = min(max(ub, 0.0), ub_max)
            if ub > u_bar:
                # Sooner only for the most spent support: a fresher leg that lifts ahead of a
                # spent one leaves the spent one to carry the swing. (Clearly fresher: from a
                # square stance all four U fall together, and a tie must not veto the lift.)
                for j in range(n):
                    if stance[j] and not partner[k, j] and U[j] < U[k] - SPENT_MARGIN:
                        ub = u_bar
                        break
        u_bar_k[k] = ub
        # With the attitude term, partners are one support: a partner of a leg that has just
        # lifted follows it past layer 2, which decided for both (else the pair splits and
        # the leg left alone carries a rolling body).
        joined = False
        if gain > 0.0:
            for j in range(n):
                if j == k or not partner[k, j]:
                    continue
                if (swinging[j] and not swing[j]) or (swing[j] and t - since_s[j] < together):
                    joined = True  # lifted this tick, or within ``together`` before
        # A leg the attitude term lifts sooner (the support it leaves would trail the CoM) is
        # not held by layer 2 either: waiting lets the body run on past that support, and the
        # leg lifts later onto a support that no longer holds the CoM. go1 on the injury
        # treadmill: layer 2 held the injured leg's diagonal partner through the injured leg's
        # swing, let it go when that leg touched down, and the body rolled 0.45 rad over the
        # diagonal left (|roll| p95 0.25 rad, 0.13 with this rule).
        sooner = ub > u_bar
        if not U[k] < ub:
            rule[k] = RULE_UTILITY_HIGH
        elif not (Us[k] < par["us_bar"] or joined or sooner):
            rule[k] = RULE_MARGINAL_HIGH
        elif busy:
            rule[k] = RULE_NEIGHBOUR
        else:
            rule[k] = RULE_SWING
            out[n_out] = k
            n_out += 1
            swinging[k] = True
            # U* depends on who is in stance: once this leg is to swing, the others' U* is that
            # of the new stance set (else a diagonal partner lifts on a stale U*).
            stance[k] = False
            pending = False
            for j in range(n):
                if stance[j] and U[j] < ub_max:
                    pending = True
            if pending:  # only worth a new query if another leg might lift this tick
                mask[tl[k]] = False
                _utilities(
                    u_dims, u_C2, u_C3, u_x0, u_delta, u_N, mask, xt, tdt, dirs, dtt, Ut, Ust
                )
                for j in range(n):
                    if stance[j]:
                        Us[j] = Ust[tl[j]]
    if n_out == 0:
        # Layer 2 holds a spent leg so that another may go; when it holds every spent leg and
        # none swings, nothing would lift until the workspace rule (from a square stance at
        # U*_bar below four legs' U*, 0.58 with volumes; with an injured leg whose small FIS
        # raises the others' U*): the least needed of them, the lowest U*, goes.
        idle = True
        best = -1
        for j in range(n):
            if swinging[j]:
                idle = False
            elif rule[j] == RULE_MARGINAL_HIGH and (best < 0 or Us[j] < Us[best]):
                best = j
        if idle and best >= 0:
            rule[best] = RULE_YIELD
            out[0] = best
            n_out = 1
    for i in range(n_out):  # a swing keeps the sweep direction it started with
        swing_dir[out[i]] = direction
        caught[out[i]] = captured[out[i]]
        swing_scale[out[i]] = par["capture_swing_frac"] if captured[out[i]] else 1.0
    _hasten_swings(par, t, capture_m, swing, since_s, swing_scale)
    return n_out


@numba.njit(cache=True)
def _hasten_swings(
    par: Any,
    t: float,
    capture_m: float,
    swing: NDArray[np.bool_],
    since_s: FloatArray,
    swing_scale: FloatArray,
) -> None:
    """A push: with the capture point of the body's velocity error ``capture_m`` (m) from the
    CoM, more than ``capture_hasten_frac`` stance half-widths, the legs in swing (before this
    tick's lifts) end their swings at ``capture_swing_frac`` of the nominal swing, or now if
    past it. A diagonal support cannot hold the roll a lateral push gives; four feet down can
    (:class:`~fistool.control.params.UtilityParams`)."""
    frac = par["capture_hasten_frac"]
    if frac <= 0.0:
        return
    if not capture_m > frac * par["half_width_m"]:
        return
    T = par["swing_time_s"]
    for k in range(swing.shape[0]):
        if swing[k]:
            end = max(par["capture_swing_frac"], (t - since_s[k]) / T)
            if end < swing_scale[k]:
                swing_scale[k] = end


@numba.njit(cache=True)
def liftoffs_tick(
    d: KernelData,
    t: Any,
    R: Any,
    com: Any,
    foot_pos: Any,
    hip_pos: Any,
    base_vel: Any,
    surface_vel: Any,
    v_cmd: Any,
    swing: Any,
    landed: Any,
    since_s: Any,
    out: Any,
) -> int:
    """:func:`_liftoffs_tick` with its groups from one :class:`~fistool.control.utility.structs.
    KernelData` (one argument to unbox instead of ~45)."""
    return _liftoffs_tick(
        *utility_tables(d),
        *leg_geometry(d),
        d.prm,
        d.state,
        *decisions(d),
        t,
        R,
        com,
        foot_pos,
        hip_pos,
        base_vel,
        surface_vel,
        v_cmd,
        swing,
        landed,
        since_s,
        out,
    )
