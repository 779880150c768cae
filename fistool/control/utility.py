"""The leg-utility gait scheduler (Sec. III): no clock, no phase variable.

A leg lifts off because its impulse capability says so, and lands where the impulse trade-off
ratio says, or where the recovery impulse fits the combined FIS:

Swing onset, the four layers of Sec. III-B, for each stance leg every tick:
  1. ``U < U_bar``: its remaining impulse capability has run low (eq. 7), ``U_bar`` moved by
     the attitude term below;
  2. ``U* < U*_bar``: the other stance legs can do without it (eq. 6);
  3. it stays in stance while a neighbouring leg swings (footnote 4);
  4. a foot within ``workspace_margin_m`` of its sweep limit makes its swinging neighbours
     plant, then swings itself, whatever 1-2 say;
  and when layer 2 holds every spent leg while none swings, the least needed of them (lowest
  U*) lifts (else nothing would, until layer 4).

The attitude term (footnote 5, Sec. V: a leg may lift when the legs left can hold the body's
attitude). Lifting leg k leaves the other stance feet to carry the body over the swing, less
k's partners: the legs that landed with it (within ``TOGETHER_FRAC`` of a swing time) and are
not its neighbours, which lift with it as one support (a trot's diagonal pair, a tripod).
Where the body's heading line through the CoM crosses the support left (the segment of a
diagonal pair, the polygon of three or more feet), predicted at mid-swing with the feet moving
at the body's speed over them, gives the fore-aft distance ``e`` by which it misses the CoM (0
when it holds the CoM; :func:`_support_miss`). The gravity moment ``m g e`` is what a line
support cannot resist, and ``e`` only grows while k waits, so k's ``U_bar`` moves by
``attitude_gain e (1 - U) / (x_touchdown - x)`` (``e`` in units of k's own U per metre of its
stance so far; gain 1 cancels the miss in one step), within ``[0, (1 + U_bar) / 2]``: up when
the support left would trail the CoM (k lifts sooner), down when it would lead (k waits). It
moves up only for the most spent support (no stance leg outside k's partners has a lower U): a
fresher pair lifting first leaves the spent one to carry the swing. Partners are one support:
a partner of a leg that has just lifted follows it past layer 2, which decided for both (with
``attitude_gain = 0`` layer 2 judges each leg alone, as in the paper, and may hold a diagonal
partner: the "half-trot" of Fig. 5).

Why: without the term the onset rule has no preferred phase between legs, only bounds. A
trot's diagonal pairs drift until the neighbour rule holds one pair, and lock one swing apart
with the pair left in stance late in its own stance (go1 on a 0.3 m/s belt: pair offset 0.26 of
a cycle, |roll| p95 0.26 rad against 0.06 for the clocked trot; 0.50 and 0.03 rad with it).
From a square stance, where all four feet lose utility together, it lifts the first diagonal
pair early, before the pair left trails the CoM.

Touchdown (Sec. III-A): the foot x (relative to the hip) where the braking/propelling ratio of
the FIS equals ``touchdown_ratio`` (forward-movement FIS when the body moves forward over its
feet, backward-movement FIS when backward; switched online with hysteresis). The FIS time scale
``dt = delta / v`` uses the body's speed relative to its stance feet (leg kinematics only), so
it holds on ground, on a treadmill and on a split walkway alike.

Push recovery (Sec. III-C, Fig. 3): the recovery impulse ``(m (v_cmd - v), m g T_h)`` over the
horizon ``T_h`` until the next swing onset must lie in the combined FIS of the stance legs over
that horizon plus the swing leg's from its touchdown; the touchdown is the feasible node
closest to nominal (with a margin), re-planned every tick (N-step recovery). Lateral placement
follows the capture point, limited so the legs never cross.

A stance leg counts as support once its foot has touched the ground (a swing that ran out of
time ends in a stance still reaching down). The per-tick work is compiled with numba (one
kernel for swing onset, one for a touchdown), on state kept in arrays by the scheduler object:
``benchmarks/bench_utility.py`` measures it against the explicit Minkowski sums.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.gait import GaitContext
from fistool.control.params import UtilityParams
from fistool.control.state import STANCE, SWING
from fistool.errors import ParameterError
from fistool.fis.query import FISQuery, add_support, utilities_kernel, utilities_kernel_3d
from fistool.fis.sets import BACKWARD, FORWARD
from fistool.fis.tables import FISTables
from fistool.fis.threshold import marginal_utility_band
from fistool.fis.utility import touchdown_position
from fistool.robot.model import RobotModel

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
def _partners(
    since_s: FloatArray, neighbours: NDArray[np.int64], together_s: float
) -> NDArray[np.bool_]:
    """``(n, n)``: legs j that share leg k's stance: landed within ``together_s`` of it and not
    its neighbours (which layer 3 keeps from swinging with it): a trot's diagonal pair, a
    hexapod's tripod. Each leg is its own partner."""
    n = len(since_s)
    out = np.zeros((n, n), dtype=np.bool_)
    for k in range(n):
        for j in range(n):
            out[k, j] = abs(since_s[j] - since_s[k]) < together_s
        for j in neighbours[k]:
            if j >= 0:
                out[k, j] = False
        out[k, k] = True
    return out


@numba.njit(cache=True)
def _liftoffs_tick(
    dims: int,
    C: FloatArray,
    C3: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    tl: NDArray[np.int64],
    x_min: FloatArray,
    x_max: FloatArray,
    margin_x: FloatArray,
    delta: FloatArray,
    neighbours: NDArray[np.int64],
    prm: FloatArray,
    st: FloatArray,
    since_ref: FloatArray,
    td_x: FloatArray,
    x: FloatArray,
    U: FloatArray,
    Us: FloatArray,
    u_bar_k: FloatArray,
    miss: FloatArray,
    rule: NDArray[np.int64],
    plants: NDArray[np.bool_],
    swing_dir: NDArray[np.int64],
    t: float,
    R: FloatArray,
    com: FloatArray,
    foot_pos: FloatArray,
    hip_pos: FloatArray,
    base_vel: FloatArray,
    surface_vel: FloatArray,
    swing: NDArray[np.bool_],
    landed: NDArray[np.bool_],
    since_s: FloatArray,
    out: NDArray[np.int64],
) -> int:
    """One tick of swing onset (the four layers); the legs to lift go to
    ``out`` in order, their count is returned. State arrays are updated in place."""
    n = len(tl)
    L = len(x0t)
    # Heading, foot x over each hip, the body's filtered speed over its feet, sweep direction.
    nrm = math.hypot(R[0, 0], R[1, 0])
    if nrm == 0:
        nrm = 1.0
    c, sn = R[0, 0] / nrm, R[1, 0] / nrm
    st[S_COS], st[S_SIN] = c, sn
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
    if math.isnan(st[S_T_LAST]):
        st[S_V_REL] = v_now
    else:
        a = 1.0 - math.exp(-2.0 * math.pi * prm[P_FILTER_HZ] * max(t - st[S_T_LAST], 0.0))
        st[S_V_REL] += a * (v_now - st[S_V_REL])
    st[S_T_LAST] = t
    direction = int(st[S_DIRECTION])
    if direction == 0 and st[S_V_REL] < -prm[P_HYST]:
        direction = 1
    elif direction == 1 and st[S_V_REL] > prm[P_HYST]:
        direction = 0
    st[S_DIRECTION] = direction
    v = max(abs(st[S_V_REL]), prm[P_MIN_SPEED])
    st[S_DT] = delta[0] / v

    # U and U* of the stance legs (table leg order).
    xt, tdt, dtt = np.zeros(L), np.zeros(L), np.ones(L)
    mask = np.zeros(L, dtype=np.bool_)
    dirs = np.full(L, direction, dtype=np.int64)
    for k in range(n):
        l = tl[k]
        xt[l], tdt[l], dtt[l], mask[l] = x[k], td_x[k], deltat[l] / v, stance[k]
    Ut, Ust = np.empty(L), np.empty(L)
    _utilities(dims, C, C3, x0t, deltat, N, mask, xt, tdt, dirs, dtt, Ut, Ust)
    for k in range(n):
        U[k], Us[k] = Ut[tl[k]], Ust[tl[k]]

    u_bar = prm[P_U_BAR]
    gain = prm[P_ATT_GAIN]
    shift = st[S_V_REL] * 0.5 * prm[P_SWING_TIME]  # feet over the body until mid-swing
    sgn = 1.0 if direction == 0 else -1.0
    together = TOGETHER_FRAC * prm[P_SWING_TIME]
    partner = _partners(since_ref, neighbours, together)  # by their last touchdowns
    swinging = np.empty(n, dtype=np.bool_)
    near = np.empty(n, dtype=np.bool_)
    key = np.empty(n)
    for k in range(n):
        swinging[k] = not stance[k]
        plants[k] = False
        if direction == 0:
            near[k] = stance[k] and x[k] <= x_min[k] + margin_x[k]
        else:
            near[k] = stance[k] and x[k] >= x_max[k] - margin_x[k]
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
    for k in order:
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
                    if j >= 0 and swing[j] and t - since_s[j] > 0.5 * prm[P_SWING_TIME]:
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
            ub = min(max(ub, 0.0), 0.5 * (1.0 + u_bar))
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
        if not U[k] < ub:
            rule[k] = RULE_UTILITY_HIGH
        elif not (Us[k] < prm[P_US_BAR] or joined):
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
                if stance[j] and U[j] < 0.5 * (1.0 + u_bar):
                    pending = True
            if pending:  # only worth a new query if another leg might lift this tick
                mask[tl[k]] = False
                _utilities(dims, C, C3, x0t, deltat, N, mask, xt, tdt, dirs, dtt, Ut, Ust)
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
    return n_out


@numba.njit(cache=True)
def _interp(x: float, xp: FloatArray, fp: FloatArray, reverse: bool) -> float:
    """``np.interp(x, xp, fp)`` for one ``x`` (``xp[::-1], fp[::-1]`` if ``reverse``), clamped
    to the ends. Written out because numba's np.interp takes 4 s to compile, for a 30-node look-up
    done once per stance."""
    n = len(xp)
    j0, j1 = (n - 1, 0) if reverse else (0, n - 1)
    if x <= xp[j0]:
        return fp[j0]
    if x >= xp[j1]:
        return fp[j1]
    for i in range(n - 1):
        a, b = (n - 1 - i, n - 2 - i) if reverse else (i, i + 1)
        if x <= xp[b]:
            span = xp[b] - xp[a]
            t = (x - xp[a]) / span if span > 0 else 0.0
            return fp[a] + t * (fp[b] - fp[a])
    return fp[j1]


@numba.njit(cache=True)
def _liftoff_x(
    area: FloatArray,
    xnodes: FloatArray,
    lo_cache: FloatArray,
    td_x: FloatArray,
    u_bar: float,
    k: int,
    d: int,
) -> float:
    """Foot x where leg k's U reaches U_bar, given its touchdown x (area profile look-up);
    constant over a stance, so cached on ``(touchdown x, direction)``."""
    if lo_cache[k, 0] == td_x[k] and lo_cache[k, 1] == d:
        return lo_cache[k, 2]
    A = area[d, k]
    xn = xnodes[k]
    target = u_bar * _interp(td_x[k], xn, A, False)
    # Forward, the area grows with x (the foot moves toward smaller x); backward, the reverse.
    x_lo = _interp(target, A, xn, d != 0)
    lo_cache[k, 0], lo_cache[k, 1], lo_cache[k, 2] = td_x[k], d, x_lo
    return x_lo


@numba.njit(cache=True)
def _add_fis(
    H: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    l: int,
    x_from: float,
    x_to: float,
    dt: float,
    d: int,
    out: FloatArray,
) -> None:
    """Add the support values of table leg l's FIS over the sweep from ``x_from`` to ``x_to``,
    ``dt (P(x_from) - P(x_to))``, to ``out``."""
    L = len(x0t)
    add_support(H, x0t, deltat, N, L, l, x_from, dt, d, out)
    add_support(H, x0t, deltat, N, L, l, x_to, -dt, d, out)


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


@numba.njit(cache=True)
def _recovery(
    H: FloatArray,
    x0t: FloatArray,
    deltat: FloatArray,
    N: int,
    normals: FloatArray,
    tl: NDArray[np.int64],
    delta: FloatArray,
    area: FloatArray,
    xnodes: FloatArray,
    xnodes_u: FloatArray,
    prm: FloatArray,
    st: FloatArray,
    x: FloatArray,
    td_x: FloatArray,
    lo_cache: FloatArray,
    rec: FloatArray,
    leg: int,
    x_nom: float,
    remaining: float,
    v_err: float,
    stance: NDArray[np.bool_],
) -> float:
    """Push recovery (Sec. III-C): the feasible touchdown closest to ``x_nom``."""
    g = GRAVITY
    d = int(st[S_DIRECTION])
    v = max(abs(st[S_V_REL]), prm[P_MIN_SPEED])
    sign = -1.0 if d == 0 else 1.0  # feet move back relative to hips when moving forward
    n = len(tl)
    max_h = prm[P_MAX_HORIZON]
    # Horizon: until the next swing onset, where a stance leg's U will reach U_bar.
    horizon = max_h
    for k in range(n):
        if stance[k]:
            x_lo = _liftoff_x(area, xnodes_u, lo_cache, td_x, prm[P_U_BAR], k, d)
            horizon = min(horizon, abs(x[k] - x_lo) / v)
    horizon = min(max(horizon, remaining + 0.05), max_h)
    mass = prm[P_MASS]
    J0, J1 = mass * v_err, mass * g * horizon
    dts = delta[leg] / v
    t_new = max(horizon - remaining, 0.0)
    # Support of the stance legs' FIS over the horizon, and of the new leg's from the nominal
    # touchdown (support functions add up), less the impulse's.
    K = normals.shape[0]
    h_stance = np.zeros(K)
    for k in range(n):
        if stance[k]:
            _add_fis(H, x0t, deltat, N, tl[k], x[k], x[k] + sign * v * horizon, delta[k] / v, d,
                     h_stance)  # fmt: skip
    for j in range(K):
        h_stance[j] -= normals[j, 0] * J0 + normals[j, 1] * J1
    h_nom = h_stance.copy()
    _add_fis(H, x0t, deltat, N, tl[leg], x_nom, x_nom + sign * v * t_new, dts, d, h_nom)
    m_nom = h_nom.min()
    need = prm[P_REC_MARGIN] * mass * g * horizon
    feasible = True
    x_td, m = x_nom, m_nom
    if m_nom < need:
        # Search the swing leg's nodes for the feasible touchdown closest to nominal; if none is
        # feasible, the largest margin, and among nodes that tie on it (a plateau where another
        # edge of the combined FIS binds) again the one closest to nominal.
        margin = np.empty(N)
        h = np.empty(K)
        for i in range(N):
            xc = xnodes[leg, i]
            h[:] = h_stance
            _add_fis(H, x0t, deltat, N, tl[leg], xc, xc + sign * v * t_new, dts, d, h)
            margin[i] = h.min()
        m_best = margin.max()
        feasible = m_best >= need
        bar = need if feasible else m_best - 1e-9 * (1.0 + abs(m_best))
        best = -1
        for i in range(N):
            if margin[i] >= bar and (
                best < 0 or abs(xnodes[leg, i] - x_nom) < abs(xnodes[leg, best] - x_nom)
            ):
                best = i
        x_td, m = xnodes[leg, best], margin[best]
    r = rec[leg]
    r[0], r[1], r[2], r[3], r[4], r[5], r[6] = (
        J0,
        J1,
        horizon,
        1.0 if feasible else 0.0,
        m,
        x_nom,
        x_td,
    )
    return x_td


class UtilityScheduler:
    """Swing onset and touchdown from the FIS tables (see the module docstring).

    The per-tick work runs compiled (:func:`_liftoffs_tick`, :func:`_touchdown_tick`) on state
    kept in arrays here; the methods are the :class:`~fistool.control.gait.GaitScheduler`
    interface and the logged terms.
    """

    name = "utility"

    def __init__(
        self,
        robot: RobotModel,
        tables: FISTables,
        p: UtilityParams,
        swing_time_s: float,
        utility_tables: FISTables | None = None,
    ) -> None:
        """``tables``: the 2D tables (touchdown, recovery, and U/U* unless ``utility_tables``);
        ``utility_tables``: 3D tables with mixed volumes for U and U* (``p.utility_dims`` 3)."""
        self.robot = robot
        self.tables = tables
        self.p = p
        if tables.dims != 2:
            raise ParameterError("tables", tables.dims, "2D tables (sagittal touchdown, recovery)")
        if (utility_tables is not None) != (p.utility_dims == 3):
            raise ParameterError(
                "utility_tables",
                None if utility_tables is None else utility_tables.dims,
                "3D tables exactly when controller.utility.utility_dims is 3",
            )
        q = FISQuery(tables)
        self.utility_tables = utility_tables or tables
        qu = q if utility_tables is None else FISQuery(utility_tables)
        n = len(robot.legs)
        self.tl = np.array([tables.leg_index(name) for name in robot.leg_names], dtype=np.int64)
        self.x_min = np.array([float(tables.x[l, 0]) for l in self.tl])
        self.x_max = np.array([float(tables.x[l, -1]) for l in self.tl])
        self.delta = np.array([float(tables.spacing_m[l]) for l in self.tl])
        self.margin_x = p.workspace_margin_frac * (self.x_max - self.x_min)
        hip_x = [float(leg.hip_base[0]) for leg in robot.legs]
        mid_x = sum(hip_x) / len(hip_x)
        self.touchdown_ratio = [
            p.touchdown_ratio_hind
            if x < mid_x and p.touchdown_ratio_hind is not None
            else p.touchdown_ratio
            for x in hip_x
        ]
        # (2, n): nominal touchdown x per sweep direction and leg, m relative to the hip.
        self.td_nominal = np.array(
            [
                [
                    touchdown_position(tables, leg, r, d)
                    for leg, r in zip(robot.leg_names, self.touchdown_ratio, strict=True)
                ]
                for d in (FORWARD, BACKWARD)
            ]
        )
        nb = [[robot.leg_names.index(m) for m in leg.neighbours] for leg in robot.legs]
        self.neighbours = np.full((n, max(map(len, nb), default=0)), -1, dtype=np.int64)
        for k, js in enumerate(nb):
            self.neighbours[k, : len(js)] = js
        lateral = [leg.hip_base[1] + leg.foot_offset_y for leg in robot.legs]
        self.half_width = sum(abs(y) for y in lateral) / n
        self.side = np.array([1.0 if y >= 0 else -1.0 for y in lateral])
        self.off_y = np.array([leg.foot_offset_y for leg in robot.legs])
        self.mass = robot.mass_kg
        self.h = robot.hip_height_m
        # Tables the compiled tick reads: the 2D ones for touchdown and recovery, U's own
        # (2D or 3D) for U, U* and where U reaches U_bar.
        self._H, self._normals = q.H, q.normals
        self._x0t, self._deltat, self._N = q.x0, q.delta, tables.n_nodes
        self._dims_u = qu.dims
        self._C2 = qu.C if qu.dims == 2 else np.zeros((1, 1))
        self._C3 = qu.C if qu.dims == 3 else np.zeros((1, 1, 1))
        self._x0u, self._deltau, self._Nu = qu.x0, qu.delta, qu.N
        ut = self.utility_tables
        self._xnodes = np.array([tables.x[l] for l in self.tl])
        self._xnodes_u = np.array([ut.x[l] for l in self.tl])
        self._area = np.array([[ut.volume[d, l] for l in self.tl] for d in (FORWARD, BACKWARD)])
        self._prm = np.array(
            [
                p.utility_threshold,
                p.marginal_utility_threshold,
                p.min_speed_mps,
                p.direction_hysteresis_mps,
                p.speed_filter_hz,
                self.half_width,
                swing_time_s,
                float(p.recovery),
                p.recovery_margin_frac,
                p.max_horizon_s,
                p.capture_point_gain,
                p.sagittal_feedback_gain,
                p.lateral_step_in_frac,
                p.lateral_step_out_frac,
                self.mass,
                self.h,
                p.attitude_gain,
            ]
        )
        # State.
        self._st = np.array([0.0, math.nan, float(FORWARD), 0.0, 1.0, 0.0])
        self._since = np.full(n, -1.0)
        self.td_x = np.zeros(n)  # foot x at each leg's last touchdown (U's reference)
        self.x = np.zeros(n)
        self.U = np.full(n, math.nan)
        self.Us = np.full(n, math.nan)
        self.u_bar_k = np.full(n, math.nan)  # each leg's U_bar after the attitude term
        self.miss = np.full(n, math.nan)  # support's fore-aft miss of the CoM if it lifted, m
        self.rule = np.full(n, RULE_NONE, dtype=np.int64)
        self._plants = np.zeros(n, dtype=np.bool_)
        self._swing_dir = np.full(n, -1, dtype=np.int64)
        self._lo_cache = np.full((n, 3), math.nan)
        self._rec = np.full((n, len(RECOVERY_FIELDS)), math.nan)
        self._rec[:, RECOVERY_FIELDS.index("feasible")] = 0.0
        self._out = np.zeros(n, dtype=np.int64)
        self.notes = self._threshold_notes()

    def _threshold_notes(self) -> list[str]:
        """Say so when U*_bar is above the three-leg U* band (it then acts on held-back legs only)."""
        p, n = self.p, len(self.robot.legs)
        if n < 3 or not 0 < p.utility_threshold < 1:
            return []
        band = marginal_utility_band(
            self.utility_tables,
            {leg.name: leg.neighbours for leg in self.robot.legs},
            p.utility_threshold,
            touchdown_x_m={
                name: float(self.td_nominal[FORWARD, k])
                for k, name in enumerate(self.robot.leg_names)
            },
        )
        lo = min(r["three_fresh"] for r in band.values())
        hi = max(r["three_spent"] for r in band.values())
        if not p.marginal_utility_threshold > hi:
            return []
        return [
            f"controller.utility.marginal_utility_threshold {p.marginal_utility_threshold} is "
            f"above {self.robot.name}'s three-leg U* band ({lo:.2f}-{hi:.2f} at U = "
            f"{p.utility_threshold}{', 3D volumes' if self._dims_u == 3 else ''}; "
            f"`fistool precompute {self.robot.name}`): layer 2 delays a lift-off "
            "with three legs down only while the other two are past U_bar themselves"
        ]

    @property
    def direction(self) -> int:
        """Sweep direction of the FIS: 0 forward, 1 backward movement."""
        return int(self._st[S_DIRECTION])

    @property
    def v_rel(self) -> float:
        """The body's low-passed speed over its stance feet along the heading, m/s."""
        return float(self._st[S_V_REL])

    @property
    def dt(self) -> float:
        """FIS time scale ``delta / v`` of the first leg this tick, s."""
        return float(self._st[S_DT])

    def recovery_record(self, leg: int) -> dict[str, float]:
        """The last recovery decision for ``leg`` (see ``RECOVERY_FIELDS``)."""
        return dict(zip(RECOVERY_FIELDS, self._rec[leg].tolist(), strict=True))

    # --- GaitScheduler ----------------------------------------------------------------------
    def liftoffs(self, ctx: GaitContext) -> list[int]:
        kin, s, legs = ctx.kin, ctx.state, ctx.legs
        swing = np.array([st.mode == SWING for st in legs])
        landed = np.array([st.landed for st in legs])
        since = np.array([st.since_s for st in legs])
        n_out = _liftoffs_tick(
            self._dims_u, self._C2, self._C3, self._x0u, self._deltau, self._Nu, self.tl, self.x_min, self.x_max,
            self.margin_x, self.delta, self.neighbours, self._prm, self._st, self._since,
            self.td_x, self.x, self.U, self.Us, self.u_bar_k, self.miss, self.rule,
            self._plants, self._swing_dir, s.t_s, kin.R, kin.com, kin.foot_pos, kin.hip_pos, s.base_lin_vel, ctx.surface_vel,
            swing, landed, since, self._out,
        )  # fmt: skip
        return self._out[:n_out].tolist()

    def plants(self, ctx: GaitContext) -> list[int]:
        """Swinging legs the workspace rule (layer 4) asks to plant now."""
        return np.flatnonzero(self._plants).tolist()

    def touchdown_target(self, ctx: GaitContext, leg: int) -> FloatArray:
        s, legs = ctx.state, ctx.legs
        st = legs[leg]
        stance = np.array([lg.mode == STANCE and lg.landed for lg in legs])
        target = np.empty(3)
        _touchdown_tick(
            self._H, self._x0t, self._deltat, self._N, self._normals, self.tl, self.x_min,
            self.x_max, self.delta, self.td_nominal, self._area, self._xnodes, self._xnodes_u,
            self.side,
            self.off_y, self._prm, self._st, self.x, self.td_x, self._swing_dir, self._lo_cache,
            self._rec, leg, s.t_s, st.since_s, float(st.liftoff_pos[2]), s.base_lin_vel,
            ctx.kin.hip_pos, ctx.v_cmd_world, stance, target,
        )  # fmt: skip
        return target

    def terms(self) -> dict[str, object]:
        legs = {}
        U, Us, rule, x, td, ub, miss = (
            a.tolist()
            for a in (self.U, self.Us, self.rule, self.x, self.td_x, self.u_bar_k, self.miss)
        )
        # Always the same shape (NaN where undefined), so the log reads as fixed columns.
        for k, name in enumerate(self.robot.leg_names):
            rec = self.recovery_record(k)
            rec["feasible"] = int(rec["feasible"])
            legs[name] = {
                "utility": U[k],
                "marginal_utility": Us[k],
                "utility_threshold": ub[k],
                "support_miss_m": miss[k],
                "rule": rule[k],
                "x_hip": x[k],
                "touchdown_ref_x": td[k],
                "recovery": rec,
            }
        return {
            "legs": legs,
            "direction": self.direction,
            "v_rel_mps": self.v_rel,
            "dt_s": self.dt,
            "plants": int(self._plants.sum()),
        }
