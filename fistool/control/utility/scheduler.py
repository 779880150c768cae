"""The scheduler object: the robot's tables and state in arrays, the compiled kernels called
through the :class:`~fistool.control.gait.GaitScheduler` interface, and the logged terms."""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.gait import GaitContext
from fistool.control.params import UtilityParams
from fistool.control.state import STANCE
from fistool.control.utility.onset import liftoffs_tick
from fistool.control.utility.recovery import _liftoff_x
from fistool.control.utility.rules import (
    RECOVERY_FIELDS,
    RECOVERY_TERMS,
    RULE_NAMES,
    RULE_NONE,
    FloatArray,
)
from fistool.control.utility.structs import (
    Decisions,
    KernelData,
    LegGeometry,
    SweepTables,
    UtilityTables,
    kernel_data,
    new_state,
    tick_params,
)
from fistool.control.utility.touchdown import touchdown_legs, touchdown_tick
from fistool.errors import ParameterError
from fistool.fis.query import FISQuery
from fistool.fis.sets import BACKWARD, FORWARD
from fistool.fis.tables import FISTables
from fistool.fis.threshold import marginal_utility_band
from fistool.fis.utility import leg_touchdown_ratios, touchdown_position
from fistool.kernel_entry import entry_on_first_call
from fistool.records import Field, RecordLayout, prefixed
from fistool.robot.model import RobotModel

#: A support whose legs have all been down this many swing times has carried the body for a
#: while (the half swing of ``onset``'s busy rule): only its swings are fitted to what it has left.
FRESH_SUPPORT_SWINGS = 0.5


class UtilityScheduler:
    """Swing onset and touchdown from the FIS tables (see the module docstring).

    The per-tick work runs compiled (:func:`_liftoffs_tick`, :func:`_touchdown_tick`, called with
    their arrays in one :class:`~fistool.control.utility.structs.KernelData`) on state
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
        self.swing_time_s = swing_time_s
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
        # (2, n): each leg's brake/propel setpoint per sweep direction (the paper's ratio,
        # scaled by what the leg can reach: :func:`leg_touchdown_ratios`), and the nominal
        # touchdown x it gives, m relative to the hip.
        self.touchdown_ratio = [
            [
                p.touchdown_ratio_hind if x < mid_x and p.touchdown_ratio_hind is not None else r
                for x, r in zip(
                    hip_x,
                    leg_touchdown_ratios(tables, robot.leg_names, p.touchdown_ratio, d),
                    strict=True,
                )
            ]
            for d in (FORWARD, BACKWARD)
        ]
        self.td_nominal = np.array(
            [
                [
                    touchdown_position(tables, leg, r, d)
                    for leg, r in zip(robot.leg_names, self.touchdown_ratio[d], strict=True)
                ]
                for d in (FORWARD, BACKWARD)
            ]
        )
        nb = [[robot.leg_names.index(m) for m in leg.neighbours] for leg in robot.legs]
        self.neighbours = np.full((n, max(map(len, nb), default=0)), -1, dtype=np.int64)
        for k, js in enumerate(nb):
            self.neighbours[k, : len(js)] = js
        lateral = [leg.hip_base[1] + leg.foot_offset_y for leg in robot.legs]
        self.half_width = robot.stance_half_width_m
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
        self._prm = tick_params(
            u_bar=p.utility_threshold,
            us_bar=p.marginal_utility_threshold,
            min_speed_mps=p.min_speed_mps,
            hysteresis_mps=p.direction_hysteresis_mps,
            filter_hz=p.speed_filter_hz,
            half_width_m=self.half_width,
            swing_time_s=swing_time_s,
            recovery=bool(p.recovery),
            recovery_margin_frac=p.recovery_margin_frac,
            max_horizon_s=p.max_horizon_s,
            capture_point_gain=p.capture_point_gain,
            sagittal_gain=p.sagittal_feedback_gain,
            step_in_frac=p.lateral_step_in_frac,
            step_out_frac=p.lateral_step_out_frac,
            mass_kg=self.mass,
            hip_height_m=self.h,
            attitude_gain=p.attitude_gain,
            capture_step=bool(p.capture_step),
            capture_swing_frac=p.capture_swing_frac,
            capture_hasten_frac=p.capture_hasten_frac,
            lateral_workspace_frac=p.lateral_workspace_frac,
        )
        # State.
        self._st = new_state(FORWARD)
        self._since = np.full(n, -1.0)
        self.td_x = np.zeros(n)  # foot x at each leg's last touchdown (U's reference)
        self.x = np.zeros(n)
        self.U = np.full(n, math.nan)
        self.Us = np.full(n, math.nan)
        self.u_bar_k = np.full(n, math.nan)  # each leg's U_bar after the attitude term
        self.miss = np.full(n, math.nan)  # support's fore-aft miss of the CoM if it lifted, m
        self.rule = np.full(n, RULE_NONE, dtype=np.int64)
        self.partners = np.eye(n, dtype=np.bool_)
        self._plants = np.zeros(n, dtype=np.bool_)
        self._next_support = np.zeros(n, dtype=np.bool_)  # next_support's answer, this tick
        # The highest U_bar the attitude term may set: below it a lift-off is near.
        self._u_near_liftoff = 0.5 * (1.0 + p.utility_threshold)
        self._swing_dir = np.full(n, -1, dtype=np.int64)
        self._caught = np.zeros(n, dtype=np.bool_)
        self.swing_scale = np.ones(n)  # each swing's duration, in nominal swing times
        self._lo_cache = np.full((n, 3), math.nan)
        self._rec = np.full((n, len(RECOVERY_FIELDS)), math.nan)
        self._rec[:, RECOVERY_FIELDS.index("feasible")] = 0.0
        self._out = np.zeros(n, dtype=np.int64)
        # The kernels' argument groups (the arrays above, not copies: updates show in both).
        self._ut = UtilityTables(
            self._dims_u, self._C2, self._C3, self._x0u, self._deltau, self._Nu
        )
        self._sw = SweepTables(
            self._H, self._x0t, self._deltat, self._N, self._normals, self.td_nominal,
            self._area, self._xnodes, self._xnodes_u,
        )  # fmt: skip
        self._legs = LegGeometry(
            self.tl, self.x_min, self.x_max, self.margin_x, self.delta, self.neighbours,
            self.side, self.off_y,
        )  # fmt: skip
        self._dec = Decisions(
            self._since, self.td_x, self.x, self.U, self.Us, self.u_bar_k, self.miss,
            self.rule, self.partners, self._plants, self._swing_dir, self._caught,
            self.swing_scale, self._lo_cache, self._rec,
        )  # fmt: skip
        self._kd = kernel_data(self._ut, self._sw, self._legs, self._prm, self._st, self._dec)
        for name, kernel in (
            ("_k_liftoffs_tick", liftoffs_tick),
            ("_k_next_support", _next_support),
            ("_k_touchdown_legs", touchdown_legs),
            ("_k_write_utility_terms", _write_utility_terms),
        ):
            setattr(self, name, entry_on_first_call(self, name, kernel))
        self.notes = self._threshold_notes()

    def _threshold_notes(self) -> list[str]:
        """Say so when U*_bar is above the U* band of a leg and its neighbours (it then acts on
        held-back legs only)."""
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
        lo = min(r["nbrs_fresh"] for r in band.values())
        hi = max(r["nbrs_spent"] for r in band.values())
        if not p.marginal_utility_threshold > hi:
            return []
        sizes = {1 + len(leg.neighbours) for leg in self.robot.legs}
        words = {2: "two", 3: "three", 4: "four"}
        where = f"{words.get(k := sizes.pop(), k)}-leg" if len(sizes) == 1 else "neighbour-set"
        return [
            f"controller.utility.marginal_utility_threshold {p.marginal_utility_threshold} is "
            f"above {self.robot.name}'s {where} U* band ({lo:.2f}-{hi:.2f} at U = "
            f"{p.utility_threshold}{', 3D volumes' if self._dims_u == 3 else ''}; "
            f"`fistool precompute {self.robot.name}`): layer 2 delays a lift-off "
            "with a leg's neighbours down only while they are past U_bar themselves"
        ]

    @property
    def direction(self) -> int:
        """Sweep direction of the FIS: 0 forward, 1 backward movement."""
        return int(self._st[0]["direction"])

    @property
    def v_rel(self) -> float:
        """The body's low-passed speed over its stance feet along the heading, m/s."""
        return float(self._st[0]["v_rel"])

    @property
    def dt(self) -> float:
        """FIS time scale ``delta / v`` of the first leg this tick, s."""
        return float(self._st[0]["dt"])

    def recovery_record(self, leg: int) -> dict[str, float]:
        """The last recovery decision for ``leg`` (see ``RECOVERY_FIELDS``)."""
        return dict(zip(RECOVERY_FIELDS, self._rec[leg].tolist(), strict=True))

    # --- GaitScheduler ----------------------------------------------------------------------
    def liftoffs(self, ctx: GaitContext) -> list[int]:
        kin, s = ctx.kin, ctx.state
        a = ctx.leg_arrays()
        n_out = self._k_liftoffs_tick(
            self._kd,
            s.t_s, kin.R, kin.com, kin.foot_pos, kin.hip_pos, s.base_lin_vel, ctx.surface_vel,
            ctx.v_cmd_world, a.swing, a.landed, a.since_s,
            self._out,
        )  # fmt: skip
        out = self._out[:n_out].tolist()
        if out and self.p.swing_within_support:
            self._fit_swings(ctx, out)
        return out

    def _fit_swings(self, ctx: GaitContext, lifting: list[int]) -> None:
        """Shorten the swings of ``lifting`` to what the support they leave can carry: until
        the first of the stance legs left (without the lifting legs' partners) reaches the foot
        x where its U falls to U_bar (where the tables would lift it), at the speed its foot
        now moves under its hip; never below ``capture_swing_frac`` of the nominal swing.

        Only a support that has carried the body for a while (every leg of it down for
        ``FRESH_SUPPORT_SWINGS`` of a swing or longer) is shortened. A trot's support has just
        landed when the other pair lifts, and the paper's swing stays whole: applied to every
        lift, anymal_c's leash trot had 34 of 46 swings shortened (to 0.7-0.9), its diagonal
        pairs split by 0.1 s and its |roll| p95 went from 0.006 to 0.011 rad. A support that
        has stood is where it matters: go1 on a treadmill that starts at 0.6 m/s lifted its
        first pair when the standing feet had been dragged 0.045 m behind the hips, and in a
        whole swing (0.18 s) they were dragged to 0.157 m behind, the CoM far ahead of the
        diagonal left: the body rolled 0.054 rad, 0.025 rad with this rule (the clocked trot,
        whose support had just landed, 0.008 rad).

        A support leg whose whole workspace is shorter than a swing (an injured leg's) binds
        even a fresh support: the swings end before it reaches its workspace limit, where
        layer 4 would plant them wherever they are. go1 with Fig. 8's injured RH (+-0.2 rad,
        0.10 m of sweep) lifted RF and LH as RH landed; 0.09-0.12 s later RH reached its limit
        and they were planted 0.02-0.04 m behind their hips instead of 0.04 m ahead; in the
        diagonal support they left the CoM was 0.026 m ahead of the feet's line (mean) and the
        body pitched nose-down: |pitch| p95 0.0171 rad, 4x the clocked trot's. With the
        swings ended in time (0.128 s) they land at their targets: 0.0085 rad."""
        p, legs, kin = self.p, ctx.legs, ctx.kin
        st = self._st[0]
        d = int(st["direction"])
        c, sn = float(st["cos"]), float(st["sin"])
        sign = 1.0 if d == FORWARD else -1.0  # moving forward, feet sweep toward smaller x
        bx, by, _ = ctx.state.base_lin_vel.tolist()
        fv = kin.foot_vel.tolist()
        x = self.x.tolist()
        # The support left: stance legs that neither lift now nor are partners of a leg that
        # does (they lift with it within the tick or two: a trot's diagonal).
        partner = self.partners
        t_left = math.inf  # until a leg of the support reaches its U_bar foot x
        t_ws = math.inf  # until one reaches its workspace limit (layer 4 would plant the swings)
        fresh = False
        # The workspace's clock runs at the body's filtered speed over its feet along the sweep
        # (a foot that has just landed still moves with its swing), for feet still finding the
        # ground too; feet at rest under their hips never reach it.
        v_ws = sign * float(st["v_rel"])
        for k, leg in enumerate(legs):
            if leg.mode != STANCE or k in lifting or any(partner[j, k] for j in lifting):
                continue
            if v_ws > p.min_speed_mps:
                lim = (
                    self.x_min[k] + self.margin_x[k]
                    if sign > 0
                    else self.x_max[k] - self.margin_x[k]
                )
                t_ws = min(t_ws, max(sign * (x[k] - lim), 0.0) / v_ws)
            if not leg.landed:
                continue
            if ctx.state.t_s - leg.since_s < FRESH_SUPPORT_SWINGS * self.swing_time_s:
                fresh = True  # a support that has just landed carries a whole swing
            v = sign * (c * (bx - fv[k][0]) + sn * (by - fv[k][1]))
            if v <= p.min_speed_mps:
                continue
            x_lo = _liftoff_x(
                self._area, self._xnodes_u, self._lo_cache, self.td_x, p.utility_threshold, k, d
            )
            t_left = min(t_left, max(sign * (x[k] - x_lo), 0.0) / v)
        if fresh:
            t_left = math.inf
        # A whole workspace shorter than a swing (an injured leg's) binds even a fresh support:
        # layer 4 would plant the swinging feet where they are when it reaches its limit.
        t_left = min(t_left, t_ws)
        frac = min(1.0, max(p.capture_swing_frac, t_left / self.swing_time_s))
        for k in lifting:
            self.swing_scale[k] = min(float(self.swing_scale[k]), frac)

    def next_support(self, ctx: GaitContext) -> NDArray[np.bool_] | None:
        """Every leg but the most spent stance leg (lowest U) and its partners, which lift
        with it (after :meth:`liftoffs` this tick; legs in swing now land before it lifts);
        None while no leg is near a lift-off (every U above the highest U_bar the attitude
        term may set: a robot standing still)."""
        out = self._next_support
        if not self._k_next_support(
            self.U, ctx.leg_arrays().stance, self.partners, self._u_near_liftoff, out
        ):
            return None
        return out

    def plants(self, ctx: GaitContext) -> tuple[int, ...]:
        """Swinging legs the workspace rule (layer 4) asks to plant now."""
        flags = self._plants.tolist()
        if True not in flags:  # the usual tick: nothing built
            return ()
        return tuple(k for k, p in enumerate(flags) if p)

    def touchdown_target(self, ctx: GaitContext, leg: int) -> FloatArray:
        s = ctx.state
        st = ctx.legs[leg]
        target = np.empty(3)
        touchdown_tick(
            self._kd,
            leg, s.t_s, st.since_s, float(st.liftoff_pos[2]), s.base_lin_vel, ctx.kin.hip_pos,
            ctx.v_cmd_world, ctx.leg_arrays().stance_landed, target,
        )  # fmt: skip
        return target

    def touchdown_targets(self, ctx: GaitContext, target: FloatArray) -> None:
        """:meth:`touchdown_target` of every swinging leg not planted, into ``target``."""
        s, a = ctx.state, ctx.leg_arrays()
        self._k_touchdown_legs(
            self._kd, a.swing, a.plant, s.t_s, a.since_s, a.liftoff_pos, s.base_lin_vel,
            ctx.kin.hip_pos, ctx.v_cmd_world, a.stance_landed, target,
        )  # fmt: skip

    @staticmethod
    def term_fields() -> tuple[list[Field], list[Field]]:
        rule = "; ".join(f"{i} {n}" for i, n in enumerate(RULE_NAMES))
        leg = [
            Field("utility", "1", "leg utility U of the stance leg, 0 to 1 (NaN in swing)"),
            Field("marginal_utility", "1", "marginal utility U*, 0 to 1"),
            Field("utility_threshold", "1", "the U_bar this leg lifts off at now (NaN in swing)"),
            Field(
                "support_miss_m",
                "m",
                "fore-aft distance by which the support left if this leg lifts misses the CoM "
                "(> 0: support behind it; 0: it holds; NaN in swing)",
            ),
            Field("rule", "", f"the lift-off rule that decided this tick: {rule}", "int"),
            Field("x_hip", "m", "foot from its hip along the sweep, heading frame"),
            Field("touchdown_ref_x", "m", "touchdown point from the hip (impulse ratio)"),
            *prefixed("recovery", RECOVERY_TERMS),
        ]
        gait = [
            Field("direction", "", "sweep direction of the FIS: 0 forward, 1 backward", "int"),
            Field("v_rel_mps", "m/s", "low-passed speed over the stance feet along the heading"),
            Field("dt_s", "s", "FIS time scale delta / v of the first leg"),
            Field("plants", "", "swinging legs the workspace rule plants now", "int"),
        ]
        return leg, gait

    def bind_terms(self, layout: RecordLayout, legs_prefix: str, gait_prefix: str) -> None:
        c = layout.cols
        p = f"{legs_prefix}.*"
        names = (
            "utility",
            "marginal_utility",
            "utility_threshold",
            "support_miss_m",
            "rule",
            "x_hip",
            "touchdown_ref_x",
        )
        self._c_arrays = np.array([c(f"{p}.{n}") for n in names], dtype=np.intp)
        self._c_rec = c(f"{p}.recovery.*").astype(np.intp)
        self._c_gait = c(f"{gait_prefix}.*").astype(np.intp)

    def write_terms(self, v: FloatArray) -> None:
        self._k_write_utility_terms(self._kd, v, self._c_arrays, self._c_rec, self._c_gait)


@numba.njit(cache=True)
def _next_support(
    U: FloatArray,
    stance: NDArray[np.bool_],
    partners: NDArray[np.bool_],
    u_near: float,
    out: NDArray[np.bool_],
) -> bool:
    """:meth:`UtilityScheduler.next_support` into ``out``: every leg but the stance leg of
    lowest finite ``U`` and its ``partners``; False (``out`` untouched) unless that U is
    below ``u_near``."""
    k, u_min = -1, math.inf
    for j in range(U.shape[0]):
        u = U[j]
        if stance[j] and math.isfinite(u) and u < u_min:
            k, u_min = j, u
    if not u_min < u_near:
        return False
    for j in range(U.shape[0]):
        out[j] = not partners[k, j]
    return True


@numba.njit(cache=True)
def _write_utility_terms(
    d: KernelData,
    v: FloatArray,
    c_arrays: NDArray[np.intp],
    c_rec: NDArray[np.intp],
    c_gait: NDArray[np.intp],
) -> None:
    """The scheduler's fields of record ``v``: per leg at ``c_arrays`` (rows in the order
    :meth:`UtilityScheduler.bind_terms` names them), recovery terms at ``c_rec``, gait-wide
    at ``c_gait``."""
    for k in range(d.U.shape[0]):
        v[c_arrays[0, k]] = d.U[k]
        v[c_arrays[1, k]] = d.Us[k]
        v[c_arrays[2, k]] = d.u_bar_k[k]
        v[c_arrays[3, k]] = d.miss[k]
        v[c_arrays[4, k]] = d.rule[k]
        v[c_arrays[5, k]] = d.x[k]
        v[c_arrays[6, k]] = d.td_x[k]
    m = d.rec.shape[1]
    for i in range(c_rec.shape[0]):  # the records leg by leg, as rec.ravel() lists them
        v[c_rec[i]] = d.rec[i // m, i % m]
    n_plants = 0
    for k in range(d.plants.shape[0]):
        if d.plants[k]:
            n_plants += 1
    st = d.state[0]
    v[c_gait[0]], v[c_gait[1]], v[c_gait[2]] = st["direction"], st["v_rel"], st["dt"]
    v[c_gait[3]] = n_plants
