"""Gait schedulers: which legs lift off now, and where a swinging foot should land.

A scheduler is the one part of the controller that differs between the conventional, clocked
gaits here and the utility-driven gait of the FIS controller: everything else (stance QP, swing
tracking, contact handling) is shared. The controller asks it every tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.kinematics import Kinematics
from fistool.control.state import STANCE, Command, RobotState
from fistool.kernel_entry import entry_on_first_call
from fistool.records import Field, RecordLayout

FloatArray = NDArray[np.float64]
GRAVITY = 9.81


@dataclass
class LegStatus:
    """What the controller knows of one leg's gait state.

    Attributes:
        mode: ``"stance"`` or ``"swing"``.
        since_s: time the current mode began, s.
        liftoff_pos: ``(3,)`` foot position at the last lift-off, world, m.
        target: ``(3,)`` current touchdown target, world, m.
        steps: completed swings.
        plant: the swing was cut short (workspace rule): land straight down.
        landed: the foot has touched the ground since this stance began (a swing that ran out
            of time without contact ends in a stance that does not yet carry the body).
    """

    mode: str = STANCE
    since_s: float = 0.0
    liftoff_pos: FloatArray = field(default_factory=lambda: np.zeros(3))
    target: FloatArray = field(default_factory=lambda: np.zeros(3))
    steps: int = 0
    plant: bool = False
    landed: bool = True


@dataclass
class LegArrays:
    """The legs' :class:`LegStatus` as arrays, what compiled kernels take (leg order); the
    controller keeps them in step with its legs as modes change.

    Attributes:
        swing: ``(n_legs,)`` the leg swings.
        stance: ``(n_legs,)`` the leg is in stance (``~swing``).
        landed: ``(n_legs,)`` its :attr:`LegStatus.landed`.
        stance_landed: ``(n_legs,)`` in stance and landed (it carries the body).
        plant: ``(n_legs,)`` its :attr:`LegStatus.plant`.
        since_s: ``(n_legs,)`` its :attr:`LegStatus.since_s`, s.
        steps: ``(n_legs,)`` its :attr:`LegStatus.steps`.
        liftoff_pos, target: ``(n_legs, 3)`` its :attr:`LegStatus.liftoff_pos` and
            :attr:`LegStatus.target`, world, m. The controller's legs hold views of these
            rows (see :meth:`bind`), so they are current without :meth:`put`.
    """

    swing: NDArray[np.bool_]
    stance: NDArray[np.bool_]
    landed: NDArray[np.bool_]
    stance_landed: NDArray[np.bool_]
    plant: NDArray[np.bool_]
    since_s: FloatArray
    steps: NDArray[np.int64]
    liftoff_pos: FloatArray
    target: FloatArray

    @classmethod
    def of(cls, legs: list[LegStatus]) -> LegArrays:
        """The arrays of ``legs`` as they are now (a copy)."""
        n = len(legs)
        out = cls(
            *(np.zeros(n, bool) for _ in range(5)),
            np.zeros(n),
            np.zeros(n, np.int64),
            np.array([st.liftoff_pos for st in legs], dtype=float).reshape(n, 3),
            np.array([st.target for st in legs], dtype=float).reshape(n, 3),
        )
        for k, st in enumerate(legs):
            out.put(k, st)
        return out

    def bind(self, legs: list[LegStatus]) -> None:
        """Give each of ``legs`` views of its rows of :attr:`liftoff_pos` and :attr:`target`
        (whoever then writes them writes in place)."""
        for k, st in enumerate(legs):
            st.liftoff_pos, st.target = self.liftoff_pos[k], self.target[k]

    def put(self, k: int, st: LegStatus) -> None:
        """Leg ``k``'s scalar entries from its status ``st``."""
        swing = st.mode != STANCE
        self.swing[k] = swing
        self.stance[k] = not swing
        self.landed[k] = st.landed
        self.stance_landed[k] = st.landed and not swing
        self.plant[k] = st.plant
        self.since_s[k] = st.since_s
        self.steps[k] = st.steps


@dataclass
class GaitContext:
    """Everything a scheduler may look at in one tick.

    Attributes:
        state, kin, cmd: the state, its kinematics and the command.
        legs: each leg's :class:`LegStatus`, in the robot's leg order.
        v_cmd_world: ``(3,)`` commanded velocity, world, m/s.
        surface_vel: ``(3,)`` velocity of the ground under the stance feet, estimated from leg
            kinematics (stance foot velocities), world, m/s. Zero on still ground; the belt speed on
            a treadmill.
        swing_time_s, stance_time_s: nominal durations.
        hip_height_m: nominal hip height.
        arrays: ``legs`` as arrays, kept current by whoever changes ``legs`` (the controller);
            None: :meth:`leg_arrays` builds them from ``legs``.
    """

    state: RobotState
    kin: Kinematics
    cmd: Command
    legs: list[LegStatus]
    v_cmd_world: FloatArray
    surface_vel: FloatArray
    swing_time_s: float
    stance_time_s: float
    hip_height_m: float
    arrays: LegArrays | None = None

    def leg_arrays(self) -> LegArrays:
        """:attr:`arrays`, or (none given) the arrays of :attr:`legs` as they are now."""
        return self.arrays if self.arrays is not None else LegArrays.of(self.legs)


class GaitScheduler(Protocol):
    """The interface between the controller and a gait: lift-offs and touchdown targets."""

    name: str

    def liftoffs(self, ctx: GaitContext) -> list[int]:
        """Legs (indices) that should start a swing now; only stance legs are considered."""
        ...

    def touchdown_target(self, ctx: GaitContext, leg: int) -> FloatArray:
        """``(3,)`` touchdown target of swinging leg ``leg``, world, m (re-planned every tick).

        A scheduler may also have ``touchdown_targets(ctx, target)``: the same for every
        swinging leg not planted (``ctx.leg_arrays()``), into its row of ``(n_legs, 3)``
        ``target``, in leg order (the controller then calls it once a tick instead)."""
        ...

    def next_support(self, ctx: GaitContext) -> NDArray[np.bool_] | None:
        """``(n,)`` the legs that will be down when the next lift-off happens (after
        :meth:`liftoffs` this tick): every leg but those that lift then, legs in swing now
        counted as landed; None if no lift-off is expected. A scheduler may also have
        ``largest_next_support`` (int): the most legs this can ever hold (the controller
        never sways ahead of a lift that leaves two feet or fewer, so a trot skips it)."""
        ...

    @staticmethod
    def term_fields() -> tuple[list[Field], list[Field]]:
        """The internals it logs: per-leg fields, then gait-wide ones (see ``fistool.records``)."""
        ...

    def bind_terms(self, layout: RecordLayout, legs_prefix: str, gait_prefix: str) -> None:
        """Where :meth:`write_terms` writes: its per-leg fields under ``{legs_prefix}.<LEG>``,
        its gait-wide ones under ``gait_prefix``."""
        ...

    def write_terms(self, v: FloatArray) -> None:
        """This tick's internals into record ``v``."""
        ...


def raibert_target(ctx: GaitContext, leg: int, gain: float, max_step_m: float) -> FloatArray:
    """Raibert-style foot placement over a possibly moving surface.

    The foot lands ahead of where its hip will be at touchdown by half the stance travel,
    ``(v_base - v_surface) T_stance / 2``, plus a correction ``gain sqrt(h/g) (v - v_cmd)`` that
    steps toward a velocity error; the step is limited to ``max_step_m`` from the hip. The foot's
    standing lateral offset from its hip is kept, in the heading frame.
    """
    s, kin = ctx.state, ctx.kin
    status = ctx.legs[leg]
    target = np.empty(3)
    _raibert(
        ctx.swing_time_s - (s.t_s - status.since_s), s.base_lin_vel, kin.hip_pos[leg], kin.R,
        kin.robot.legs[leg].foot_offset_y, ctx.surface_vel, ctx.v_cmd_world,
        gain * (ctx.hip_height_m / GRAVITY) ** 0.5, 0.5 * ctx.stance_time_s, max_step_m,
        float(status.liftoff_pos[2]), target,
    )  # fmt: skip
    return target


@numba.njit(cache=True)
def _raibert(
    remaining: float,
    v: FloatArray,
    hip: FloatArray,
    R: FloatArray,
    off_y: float,
    v_surface: FloatArray,
    v_cmd: FloatArray,
    k: float,
    half_stance: float,
    max_step_m: float,
    z: float,
    target: FloatArray,
) -> None:
    """:func:`raibert_target` into ``target``: ``remaining`` swing time (s, clipped at 0),
    ``k`` the velocity-error gain (s), ``half_stance`` half the stance time (s)."""
    remaining = max(remaining, 0.0)
    vx, vy = v[0], v[1]
    c, sn = R[0, 0], R[1, 0]
    norm = (c * c + sn * sn) ** 0.5 or 1.0
    hx = hip[0] + vx * remaining - sn / norm * off_y
    hy = hip[1] + vy * remaining + c / norm * off_y
    dx = half_stance * (vx - v_surface[0]) + k * (vx - v_cmd[0])
    dy = half_stance * (vy - v_surface[1]) + k * (vy - v_cmd[1])
    n = (dx * dx + dy * dy) ** 0.5
    if n > max_step_m:
        dx, dy = dx * max_step_m / n, dy * max_step_m / n
    target[0], target[1], target[2] = hx + dx, hy + dy, z


@numba.njit(cache=True)
def _raibert_legs(
    swing: NDArray[np.bool_],
    plant: NDArray[np.bool_],
    t: float,
    since_s: FloatArray,
    swing_time_s: float,
    v: FloatArray,
    hip_pos: FloatArray,
    R: FloatArray,
    off_y: FloatArray,
    v_surface: FloatArray,
    v_cmd: FloatArray,
    k: float,
    half_stance: float,
    max_step_m: float,
    liftoff_pos: FloatArray,
    target: FloatArray,
) -> None:
    """:func:`_raibert` of every swinging leg not planted, into its row of ``target``."""
    for leg in range(swing.shape[0]):
        if swing[leg] and not plant[leg]:
            _raibert(
                swing_time_s - (t - since_s[leg]), v, hip_pos[leg], R, off_y[leg], v_surface,
                v_cmd, k, half_stance, max_step_m, liftoff_pos[leg, 2], target[leg],
            )  # fmt: skip


def _side_ranks(hips: FloatArray) -> list[tuple[int, int, int]]:
    """Per leg: side (0 left, 1 right), rank front to back on its side, legs on that side."""
    side = [0 if y >= 0 else 1 for y in hips[:, 1]]
    out = []
    for k, s in enumerate(side):
        mine = [j for j in range(len(side)) if side[j] == s]
        order = sorted(mine, key=lambda j: -hips[j, 0])
        out.append((s, order.index(k), len(mine)))
    return out


def alternating_offsets(hips: FloatArray) -> list[float]:
    """Lift-off phases of two alternating supports: a leg is half a cycle from its neighbours
    along its side and across (a quadruped's trot, a hexapod's tripod gait).

    Args:
        hips: ``(n_legs, 3)`` hip positions, base frame, m (x forward, y left).
    """
    return [0.5 * ((rank + s) % 2) for s, rank, _ in _side_ranks(hips)]


def wave_offsets(hips: FloatArray) -> list[float]:
    """Lift-off phases of a wave gait, one leg at a time: the left side hind to front, then the
    right side (a quadruped's lateral-sequence walk LH, LF, RH, RF; a hexapod's wave)."""
    n = len(hips)
    ranks = _side_ranks(hips)
    n_left = sum(1 for s, _, _ in ranks if s == 0)
    return [((n_side - 1 - rank) + (n_left if s else 0)) / n for s, rank, n_side in ranks]


class StandScheduler:
    """Never steps: all feet stay in stance (the QP alone balances the robot)."""

    name = "stand"

    def liftoffs(self, ctx: GaitContext) -> list[int]:
        return []

    def touchdown_target(self, ctx: GaitContext, leg: int) -> FloatArray:
        return ctx.legs[leg].liftoff_pos

    def touchdown_targets(self, ctx: GaitContext, target: FloatArray) -> None:
        a = ctx.leg_arrays()
        for k in np.flatnonzero(a.swing & ~a.plant):
            target[k] = a.liftoff_pos[k]

    def next_support(self, ctx: GaitContext) -> NDArray[np.bool_] | None:
        return None

    @staticmethod
    def term_fields() -> tuple[list[Field], list[Field]]:
        return [], []

    def bind_terms(self, layout: RecordLayout, legs_prefix: str, gait_prefix: str) -> None:
        pass

    def write_terms(self, v: FloatArray) -> None:
        pass


class ClockedScheduler:
    """Time-based gait: each leg lifts off at a fixed phase of a fixed period.

    The conventional baseline the utility controller is compared with. ``offsets`` gives each
    leg's lift-off phase in [0, 1), in leg order; the period is swing + stance time.
    """

    def __init__(
        self,
        name: str,
        offsets: list[float],
        leg_names: tuple[str, ...],
        swing_time_s: float,
        stance_time_s: float,
        start_s: float,
        raibert_gain: float,
        max_step_m: float,
    ) -> None:
        self.name = name
        if len(offsets) != len(leg_names):
            raise ValueError(f"{len(offsets)} lift-off phases for {len(leg_names)} legs")
        self.offsets = list(offsets)
        self.period = swing_time_s + stance_time_s
        self.start_s = start_s
        self.gain = raibert_gain
        self.max_step_m = max_step_m
        self.last_cycle = [-1] * len(leg_names)
        self._foot_offset_y: FloatArray | None = None  # per leg, from the robot (first use)
        self._supports: dict[tuple[bool, ...], NDArray[np.bool_]] = {}
        self.phase = 0.0
        self._k_raibert_legs = entry_on_first_call(self, "_k_raibert_legs", _raibert_legs)

    @property
    def largest_next_support(self) -> int:
        """The most legs a :meth:`next_support` can hold: all but the fewest legs the clock
        lifts together (a quadruped's trot: 2, so it never sways; a walk: 3)."""
        phases = sorted(off % 1.0 for off in self.offsets)
        n = len(phases)
        # Groups of lift-off phases within next_support's thousandth of a period, the circle
        # closed (a phase just below 1 lifts with one at 0).
        sizes, size = [], 1
        for a, b in zip(phases, phases[1:], strict=False):
            if b - a <= 1e-3:
                size += 1
            else:
                sizes.append(size)
                size = 1
        sizes.append(size)
        if len(sizes) > 1 and phases[0] + 1.0 - phases[-1] <= 1e-3:
            sizes[0] += sizes.pop()
        return n - min(sizes)

    def liftoffs(self, ctx: GaitContext) -> list[int]:
        t = ctx.state.t_s - self.start_s
        if t < 0:
            return []
        self.phase = (t / self.period) % 1.0
        out = []
        for i, off in enumerate(self.offsets):
            x = t / self.period - off
            cycle = math.floor(x)
            if cycle >= 0 and cycle != self.last_cycle[i] and ctx.legs[i].mode == STANCE:
                self.last_cycle[i] = cycle
                out.append(i)
        return out

    def touchdown_target(self, ctx: GaitContext, leg: int) -> FloatArray:
        return raibert_target(ctx, leg, self.gain, self.max_step_m)

    def touchdown_targets(self, ctx: GaitContext, target: FloatArray) -> None:
        """:meth:`touchdown_target` of every swinging leg not planted, into ``target``."""
        s, kin, a = ctx.state, ctx.kin, ctx.leg_arrays()
        off_y = self._foot_offset_y
        if off_y is None:
            off_y = self._foot_offset_y = np.array([leg.foot_offset_y for leg in kin.robot.legs])
        self._k_raibert_legs(
            a.swing, a.plant, s.t_s, a.since_s, ctx.swing_time_s, s.base_lin_vel, kin.hip_pos,
            kin.R, off_y, ctx.surface_vel, ctx.v_cmd_world,
            self.gain * (ctx.hip_height_m / GRAVITY) ** 0.5, 0.5 * ctx.stance_time_s,
            self.max_step_m, a.liftoff_pos, target,
        )  # fmt: skip

    def next_support(self, ctx: GaitContext) -> NDArray[np.bool_] | None:
        """Every leg but the stance legs the clock lifts next (those whose next lift-off falls
        within a thousandth of a period of the earliest)."""
        tp = (ctx.state.t_s - self.start_s) / self.period
        # Periods until each stance leg's next lift-off (plain floats: a tick's worth of numpy
        # calls on four numbers cost 10 us).
        nxt = [
            math.floor(tp - off) + 1.0 - (tp - off) if st.mode == STANCE else math.inf
            for off, st in zip(self.offsets, ctx.legs, strict=True)
        ]
        first = min(nxt)
        if first == math.inf:
            return None
        support = tuple([not n <= first + 1e-3 for n in nxt])
        mask = self._supports.get(support)
        if mask is None:  # one read-only array per support, made once
            mask = self._supports[support] = np.array(support)
            mask.flags.writeable = False
        return mask

    @staticmethod
    def term_fields() -> tuple[list[Field], list[Field]]:
        return [], [Field("phase", "1", "phase of the gait cycle, 0 to 1")]

    def bind_terms(self, layout: RecordLayout, legs_prefix: str, gait_prefix: str) -> None:
        self._c_phase = int(layout.cols(f"{gait_prefix}.phase")[0])

    def write_terms(self, v: FloatArray) -> None:
        v[self._c_phase] = self.phase


__all__ = [
    "ClockedScheduler",
    "alternating_offsets",
    "wave_offsets",
    "GaitContext",
    "GaitScheduler",
    "LegArrays",
    "LegStatus",
    "StandScheduler",
    "raibert_target",
]
