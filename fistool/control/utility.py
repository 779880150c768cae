"""The leg-utility gait scheduler (Sec. III): no clock, no phase variable.

A leg lifts off because its impulse capability says so, and lands where the impulse trade-off
ratio says, or where the recovery impulse fits the combined FIS:

Swing onset, the four layers of Sec. III-B, for each stance leg every tick:
  1. ``U < U_bar``: its remaining impulse capability has run low (eq. 7);
  2. ``U* < U*_bar``: the other stance legs can do without it (eq. 6);
  3. it stays in stance while a neighbouring leg swings (footnote 4);
  4. a foot within ``workspace_margin_m`` of its sweep limit makes its swinging neighbours
     plant, then swings itself, whatever 1-2 say.

Touchdown (Sec. III-A): the foot x (relative to the hip) where the braking/propelling ratio of
the FIS equals ``touchdown_ratio`` (forward-movement FIS when the body moves forward over its
feet, backward-movement FIS when backward; switched online with hysteresis). The FIS time scale
``dt = delta / v`` uses the body's speed relative to its stance feet (leg kinematics only), so
it holds on ground, on a treadmill and on a split walkway alike.

Push recovery (Sec. III-C, Fig. 3): the recovery impulse ``(m (v_cmd - v), m g T_h)`` over the
horizon ``T_h`` until the next swing onset must lie in the combined FIS of the stance legs over
that horizon plus the swing leg's from its touchdown; the touchdown is the feasible node
closest to nominal (with a margin), re-planned every tick (N-step recovery). Lateral placement
follows the capture point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fistool.control.gait import GaitContext
from fistool.control.state import STANCE, SWING
from fistool.errors import ParameterError
from fistool.fis.query import FISQuery
from fistool.fis.sets import BACKWARD, FORWARD
from fistool.fis.tables import FISTables
from fistool.fis.utility import touchdown_position
from fistool.robot.model import RobotModel

FloatArray = NDArray[np.float64]
GRAVITY = 9.81
# Rule codes logged per leg each tick.
RULE_NONE, RULE_UTILITY_HIGH, RULE_MARGINAL_HIGH, RULE_NEIGHBOUR, RULE_SWING, RULE_WORKSPACE = (
    range(6)
)
RULE_NAMES = (
    "none",
    "utility above threshold",
    "marginal utility above threshold",
    "neighbour in swing",
    "lift-off",
    "workspace limit",
)


@dataclass(frozen=True)
class UtilityParams:
    """Parameters of the utility scheduler.

    Attributes:
        utility_threshold: ``U_bar`` (layer 1).
        marginal_utility_threshold: ``U*_bar`` (layer 2), 0.6-0.8 in the paper.
        touchdown_ratio: braking/propelling FIS ratio at touchdown (0.9 in the paper; 0.5 here:
            with 0.9, go1 and anymal_c landed their feet so far ahead (0.19 m and 0.24 m from
            the hip) that they fell within 2-7 s in 5 of 8 treadmill runs, none with 0.5).
        touchdown_ratio_hind: the same for the hind legs (hips behind the hips' centre); None
            uses ``touchdown_ratio``. The paper notes the choice "may depend on the leg and its
            intended function": a knee-forward hind leg (anymal_c) is biased to propel, its
            ratio reaching only 0.58 at its front limit, so ratio 0.5 lands it 0.21 m ahead of
            its hip, near the centre of mass. Measured on anymal_c with 0.3 (touchdown 0.03 m
            ahead): the CoT ramp and split walkway 1 then pass and the legs step evenly
            (60-63 steps each, against 45-92), but over the noise seeds of ``robustness`` 13
            of 21 anymal_c runs stay up against 17 with the default, so it is not the default.
        workspace_margin_frac: layer 4 triggers within this fraction of the sweep range from its
            limit (a leg swung from the very edge of its workspace lifts poorly).
        fis_nodes: nodes per leg of the FIS tables built at start-up.
        sweep_limit_frac: the stance workspace of those tables, ``|x| <= frac * hip height``
            (None: the whole reachable range). It sets U's and the trade-off ratios' ``lim``:
            go1 reaches 1.14 hip heights fore and aft, far into near-straight-leg
            configurations; capped at 0.8 its ratio-0.9 touchdown (+0.08 m) and U = 0.15
            lift-off (-0.087 m) are symmetric about the hip, the paper's geometry.
        min_speed_mps: speeds below this count as this in ``dt = delta / v``.
        direction_hysteresis_mps: the sweep direction switches beyond +- this speed.
        speed_filter_hz: cut-off of the low-pass on the body's speed over its feet (the FIS
            wants the average speed over a stance, not its within-stride oscillation).
        recovery: place feet by the push-recovery rule (else nominal touchdown only).
        recovery_margin_frac: required distance of the recovery impulse inside the FIS, as a
            fraction of the weight impulse ``m g T_h``.
        max_horizon_s: longest recovery horizon.
        capture_point_gain: lateral step ``gain (v_y - v_cmd_y) sqrt(h/g)``.
        sagittal_feedback_gain: the same capture-point term added fore-aft to the FIS
            touchdown (0 is the paper's pure FIS placement, which let the body run away over its
            feet within a few steps in these simulations; the recovery rule alone did not catch
            it because the nominal touchdown was already feasible).
    """

    utility_threshold: float = 0.15
    marginal_utility_threshold: float = 0.7
    touchdown_ratio: float = 0.5
    touchdown_ratio_hind: float | None = None
    workspace_margin_frac: float = 0.08
    fis_nodes: int = 30
    sweep_limit_frac: float | None = None
    min_speed_mps: float = 0.05
    direction_hysteresis_mps: float = 0.15
    speed_filter_hz: float = 0.5
    recovery: bool = True
    recovery_margin_frac: float = 0.05
    max_horizon_s: float = 0.6
    capture_point_gain: float = 1.0
    sagittal_feedback_gain: float = 1.0

    def __post_init__(self) -> None:
        for name in ("utility_threshold", "marginal_utility_threshold"):
            v = getattr(self, name)
            if not 0 <= v <= 1:
                raise ParameterError(f"controller.utility.{name}", v, "a number in [0, 1]")
        for name in ("touchdown_ratio", "touchdown_ratio_hind"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise ParameterError(f"controller.utility.{name}", v, "a ratio > 0")
        if self.fis_nodes < 5:
            raise ParameterError("controller.utility.fis_nodes", self.fis_nodes, "an integer >= 5")
        if self.sweep_limit_frac is not None and not self.sweep_limit_frac > 0:
            raise ParameterError(
                "controller.utility.sweep_limit_frac", self.sweep_limit_frac, "a fraction > 0"
            )
        if self.min_speed_mps <= 0:
            raise ParameterError("controller.utility.min_speed_mps", self.min_speed_mps, "> 0")


class UtilityScheduler:
    """Swing onset and touchdown from the FIS tables (see the module docstring)."""

    name = "utility"

    def __init__(
        self, robot: RobotModel, tables: FISTables, p: UtilityParams, swing_time_s: float
    ) -> None:
        self.robot = robot
        self.tables = tables
        self.p = p
        self.q = FISQuery(tables)
        self.swing_time_s = swing_time_s
        self.n = len(robot.legs)
        idx = {name: tables.leg_index(name) for name in robot.leg_names}
        self.tl = [idx[name] for name in robot.leg_names]  # controller leg -> table leg
        self.x_min = [float(tables.x[l, 0]) for l in self.tl]
        self.x_max = [float(tables.x[l, -1]) for l in self.tl]
        self.delta = [float(tables.spacing_m[l]) for l in self.tl]
        self.margin_x = [
            p.workspace_margin_frac * (b - a) for a, b in zip(self.x_min, self.x_max, strict=True)
        ]
        hip_x = [float(leg.hip_base[0]) for leg in robot.legs]
        mid_x = sum(hip_x) / len(hip_x)
        self.touchdown_ratio = [
            p.touchdown_ratio_hind
            if x < mid_x and p.touchdown_ratio_hind is not None
            else p.touchdown_ratio
            for x in hip_x
        ]
        self.td_nominal = [
            [
                touchdown_position(tables, leg, r, d)
                for leg, r in zip(robot.leg_names, self.touchdown_ratio, strict=True)
            ]
            for d in (FORWARD, BACKWARD)
        ]
        self.neighbours = [[robot.leg_names.index(n) for n in leg.neighbours] for leg in robot.legs]
        self.mass = robot.mass_kg
        self.h = robot.hip_height_m
        self.direction = FORWARD
        self.td_x = [0.0] * self.n  # foot x at each leg's last touchdown (U's reference)
        self._since = [-1.0] * self.n
        self._liftoff_cache: list[tuple[tuple[float, int], float] | None] = [None] * self.n
        self.x = [0.0] * self.n
        self.U = [float("nan")] * self.n
        self.Us = [float("nan")] * self.n
        self.rule = [RULE_NONE] * self.n
        self.v_rel = 0.0
        self._t_last: float | None = None
        self.dt = 0.0
        self._plants: list[int] = []
        self._swing_dir: dict[int, int] = {}
        N = tables.n_nodes
        self._H = self.q.H.reshape(2, len(tables.legs), N, -1)  # support tables per direction, leg
        self._x_nodes = [np.asarray(tables.x[l]) for l in self.tl]
        self._area = [
            [np.asarray(tables.volume[d, l]) for l in self.tl] for d in (FORWARD, BACKWARD)
        ]
        nan = float("nan")
        self._rec = {
            k: {
                "impulse_x_Ns": nan,
                "impulse_z_Ns": nan,
                "horizon_s": nan,
                "feasible": 0,
                "margin_Ns": nan,
                "nominal_x_m": nan,
                "touchdown_x_m": nan,
            }
            for k in range(self.n)
        }

    # --- per-tick geometry ------------------------------------------------------------------
    def _update(self, ctx: GaitContext) -> None:
        kin, s = ctx.kin, ctx.state
        R = kin.R_list
        n = math.hypot(R[0][0], R[1][0]) or 1.0
        c, sn = R[0][0] / n, R[1][0] / n
        fp, hp = kin.foot_pos.tolist(), kin.hip_pos.tolist()
        self.x = [c * (f[0] - h[0]) + sn * (f[1] - h[1]) for f, h in zip(fp, hp, strict=True)]
        for k, st in enumerate(ctx.legs):
            if st.mode == STANCE and st.since_s != self._since[k]:
                self._since[k] = st.since_s
                self.td_x[k] = self.x[k]
        vx, vy, _ = s.base_lin_vel.tolist()
        sx, sy, _ = ctx.surface_vel.tolist()
        v_now = c * (vx - sx) + sn * (vy - sy)  # body over its stance feet, heading x
        if self._t_last is None:
            self.v_rel = v_now
        else:
            a = 1.0 - math.exp(
                -2.0 * math.pi * self.p.speed_filter_hz * max(s.t_s - self._t_last, 0.0)
            )
            self.v_rel += a * (v_now - self.v_rel)
        self._t_last = s.t_s
        hyst = self.p.direction_hysteresis_mps
        if self.direction == FORWARD and self.v_rel < -hyst:
            self.direction = BACKWARD
        elif self.direction == BACKWARD and self.v_rel > hyst:
            self.direction = FORWARD
        self._heading = (c, sn)

    def _speed(self) -> float:
        return max(abs(self.v_rel), self.p.min_speed_mps)

    # --- GaitScheduler ----------------------------------------------------------------------
    def liftoffs(self, ctx: GaitContext) -> list[int]:
        self._update(ctx)
        p = self.p
        legs = ctx.legs
        stance = np.array([st.mode == STANCE for st in legs])
        v = self._speed()
        dts = [self.delta[k] / v for k in range(self.n)]
        self.dt = dts[0]
        xt = np.empty(len(self.tables.legs))
        tdt = np.empty(len(self.tables.legs))
        dtt = np.empty(len(self.tables.legs))
        mask = np.zeros(len(self.tables.legs), dtype=bool)
        for k, l in enumerate(self.tl):
            xt[l], tdt[l], dtt[l], mask[l] = self.x[k], self.td_x[k], dts[k], stance[k]
        res = self.q.evaluate(mask, xt, tdt, self.direction, dtt)
        U, Us = res.utility.tolist(), res.marginal_utility.tolist()
        self.U = [U[l] for l in self.tl]
        self.Us = [Us[l] for l in self.tl]
        swinging = [st.mode == SWING for st in legs]
        out: list[int] = []
        self._plants = []
        near = [
            stance[k]
            and (
                self.x[k] <= self.x_min[k] + self.margin_x[k]
                if self.direction == FORWARD
                else self.x[k] >= self.x_max[k] - self.margin_x[k]
            )
            for k in range(self.n)
        ]
        order = sorted(range(self.n), key=lambda k: (not near[k], self.U[k] if stance[k] else 9.0))
        for k in order:
            if not stance[k]:
                self.rule[k] = RULE_SWING
                continue
            busy = [j for j in self.neighbours[k] if swinging[j]]
            if near[k]:
                if busy:
                    # Plant the neighbours that are past mid-swing (landing near their target);
                    # one that has just lifted finishes its swing (else all legs thrash).
                    t = ctx.state.t_s
                    self._plants += [
                        j
                        for j in busy
                        if legs[j].mode == SWING and t - legs[j].since_s > 0.5 * self.swing_time_s
                    ]
                    self.rule[k] = RULE_WORKSPACE
                    continue
                self.rule[k] = RULE_WORKSPACE
                out.append(k)
                swinging[k] = True
                stance[k] = False
                mask[self.tl[k]] = False
                continue
            if not self.U[k] < p.utility_threshold:
                self.rule[k] = RULE_UTILITY_HIGH
            elif not self.Us[k] < p.marginal_utility_threshold:
                self.rule[k] = RULE_MARGINAL_HIGH
            elif busy:
                self.rule[k] = RULE_NEIGHBOUR
            else:
                self.rule[k] = RULE_SWING
                out.append(k)
                swinging[k] = True
                # U* depends on who is in stance: once this leg is to swing, the others' U*
                # is that of the new stance set (else a diagonal partner lifts on a stale U*).
                stance[k] = False
                pending = [
                    j for j in range(self.n) if stance[j] and self.U[j] < p.utility_threshold
                ]
                if pending:  # only worth a new query if another leg might lift this tick
                    mask[self.tl[k]] = False
                    Us2 = self.q.evaluate(
                        mask, xt, tdt, self.direction, dtt
                    ).marginal_utility.tolist()
                    self.Us = [Us2[l] if stance[j] else self.Us[j] for j, l in enumerate(self.tl)]
        for k in out:  # a swing keeps the sweep direction it started with
            self._swing_dir[k] = self.direction
        return out

    def plants(self, ctx: GaitContext) -> list[int]:
        """Swinging legs the workspace rule (layer 4) asks to plant now."""
        return sorted(set(self._plants))

    def touchdown_target(self, ctx: GaitContext, leg: int) -> FloatArray:
        s, kin = ctx.state, ctx.kin
        st = ctx.legs[leg]
        remaining = max(self.swing_time_s - (s.t_s - st.since_s), 0.0)
        d = self._swing_dir.get(leg, self.direction)
        x_td = self.td_nominal[d][leg]
        if self.p.recovery:
            x_td = self._recovery_touchdown(ctx, leg, x_td, remaining)
        vx, vy, _ = s.base_lin_vel.tolist()
        hx, hy, _ = kin.hip_pos[leg].tolist()
        c, sn = self._heading
        off_y = self.robot.legs[leg].foot_offset_y
        # Lateral: capture point (velocity error across the heading).
        vcx, vcy, _ = ctx.v_cmd_world.tolist()
        lat = -sn * (vx - vcx) + c * (vy - vcy)
        fwd = c * (vx - vcx) + sn * (vy - vcy)
        x_td += self.p.sagittal_feedback_gain * fwd * math.sqrt(self.h / GRAVITY)
        x_td = min(max(x_td, self.x_min[leg]), self.x_max[leg])
        y_td = off_y + self.p.capture_point_gain * lat * math.sqrt(self.h / GRAVITY)
        hx += vx * remaining
        hy += vy * remaining
        return np.array(
            [hx + c * x_td - sn * y_td, hy + sn * x_td + c * y_td, float(st.liftoff_pos[2])]
        )

    # --- push recovery (Sec. III-C) ---------------------------------------------------------
    def _support(self, k: int, x: FloatArray, d: int) -> FloatArray:
        """``(len(x), K)`` support rows of leg k's pFIS at foot positions x (lerp), N."""
        l = self.tl[k]
        Hl = self._H[d, l]
        N = Hl.shape[0]
        f = np.clip((x - self.x_min[k]) / self.delta[k], 0.0, N - 1.0)
        i = np.minimum(f.astype(np.int64), N - 2)
        t = (f - i)[:, None]
        return Hl[i] * (1.0 - t) + Hl[i + 1] * t

    def _liftoff_x(self, k: int, d: int) -> float:
        """Foot x where leg k's U reaches U_bar, given its touchdown x (area profile look-up)."""
        key = (self.td_x[k], d)
        hit = self._liftoff_cache[k]
        if hit is not None and hit[0] == key:  # constant over a stance: look it up once
            return hit[1]
        x_lo = self._liftoff_x_of(k, d)
        self._liftoff_cache[k] = (key, x_lo)
        return x_lo

    def _liftoff_x_of(self, k: int, d: int) -> float:
        A = self._area[d][k]
        x = self._x_nodes[k]
        a_td = float(np.interp(self.td_x[k], x, A))
        target = self.p.utility_threshold * a_td
        if d == FORWARD:  # area grows with x: the foot moves toward smaller x
            return float(np.interp(target, A, x))
        return float(np.interp(target, A[::-1], x[::-1]))

    def _recovery_touchdown(
        self, ctx: GaitContext, leg: int, x_nom: float, remaining: float
    ) -> float:
        p, d = self.p, self.direction
        v = self._speed()
        sign = -1.0 if d == FORWARD else 1.0  # feet move back relative to hips when moving forward
        legs = ctx.legs
        stance = [k for k in range(self.n) if legs[k].mode == STANCE]
        # Horizon: until the next swing onset, where a stance leg's U will reach U_bar.
        horizon = p.max_horizon_s
        for k in stance:
            horizon = min(horizon, abs(self.x[k] - self._liftoff_x(k, d)) / v)
        horizon = min(max(horizon, remaining + 0.05), p.max_horizon_s)
        s = ctx.state
        c, sn = self._heading
        vx, vy, _ = s.base_lin_vel.tolist()
        vcx, vcy, _ = ctx.v_cmd_world.tolist()
        v_err = c * (vcx - vx) + sn * (vcy - vy)
        J = (self.mass * v_err, self.mass * GRAVITY * horizon)
        dts = self.delta[leg] / v
        t_new = max(horizon - remaining, 0.0)
        # Support of the stance legs' FIS over the horizon, and of the new leg's from the
        # nominal touchdown: one gather of table rows each (support functions add up).
        stance_entries = []
        for k in stance:
            dk = self.delta[k] / v
            l = self.tl[k]
            stance_entries += [(l, self.x[k], dk), (l, self.x[k] + sign * v * horizon, -dk)]
        l = self.tl[leg]
        new_entries = [(l, x_nom, dts), (l, x_nom + sign * v * t_new, -dts)]
        nJ = np.dot(self.q.normals, J)
        h_stance = self.q.support_sum(stance_entries, d) - nJ
        h_nom = h_stance + self.q.support_sum(new_entries, d)
        m_nom = float(h_nom.min())
        need = p.recovery_margin_frac * self.mass * GRAVITY * horizon
        if m_nom >= need:
            x_td, feasible, m = x_nom, True, m_nom
        else:
            # Search the swing leg's nodes for the feasible touchdown closest to nominal.
            xc = self._x_nodes[leg]
            Hc0 = self._support(leg, xc, d)
            Hc1 = self._support(leg, xc + sign * v * t_new, d)
            margin = (h_stance + dts * (Hc0 - Hc1)).min(axis=1)
            ok = np.flatnonzero(margin >= need)
            if len(ok):
                j = int(ok[np.argmin(np.abs(xc[ok] - x_nom))])
                feasible = True
            else:
                j = int(np.argmax(margin))
                feasible = False
            x_td, m = float(xc[j]), float(margin[j])
        self._rec[leg] = {
            "impulse_x_Ns": J[0],
            "impulse_z_Ns": J[1],
            "horizon_s": horizon,
            "feasible": int(feasible),
            "margin_Ns": m,
            "nominal_x_m": x_nom,
            "touchdown_x_m": x_td,
        }
        return x_td

    def terms(self) -> dict[str, object]:
        legs = {}
        # Always the same shape (NaN where undefined), so the log reads as fixed columns.
        for k, name in enumerate(self.robot.leg_names):
            legs[name] = {
                "utility": self.U[k],
                "marginal_utility": self.Us[k],
                "rule": self.rule[k],
                "x_hip": self.x[k],
                "touchdown_ref_x": self.td_x[k],
                "recovery": self._rec[k],
            }
        return {
            "legs": legs,
            "direction": int(self.direction),
            "v_rel_mps": self.v_rel,
            "dt_s": self.dt,
            "plants": len(self._plants),
        }
