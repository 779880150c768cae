"""The per-tick log record: its fields, declared once, and the one function that fills them.

The runner's own fields (ground truth from the simulator, not the controller's estimate) come
first, then the controller's under ``ctrl`` (:meth:`~fistool.control.controller.Controller.
term_fields`). :func:`tick_layout` is the record's whole definition: the log schema, the
documentation (``docs/log-schema.md``) and the analysis's columns all come from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.controller import Controller
from fistool.control.state import Command
from fistool.kernel_entry import entry_on_first_call
from fistool.records import Field, RecordLayout, per_leg, prefixed, vector

if TYPE_CHECKING:
    from fistool.sim.scenario import Scenario

FloatArray = NDArray[np.float64]

#: Label of a foot that touches nothing (``foot.<LEG>.surface``).
NO_SURFACE = ""


class TickWorld(NamedTuple):
    """What the simulator saw and applied in one tick, for the log record.

    ``contact``, ``force``, ``surface``: per foot, in contact, ground force on it (N, world)
    and the label of the surface it touches (an index into :attr:`TickRecorder.labels`)."""

    contact: NDArray[np.bool_]
    force: FloatArray
    surface: NDArray[np.intp]
    R: FloatArray
    cmd: Command
    speeds: list[float]
    f_ext: FloatArray
    torque: FloatArray
    push_i: int
    tension: float
    handle: FloatArray | None
    v_surf: float
    v_over: float


def runner_fields(
    legs: Sequence[str],
    n_joints: int,
    surfaces: Sequence[str],
    belts: Sequence[str],
    leash: bool,
) -> list[Field]:
    """The simulator's side of a tick record (world frame unless a name says otherwise)."""
    foot = [
        Field("contact", "", "1 while the foot touches a surface", "int"),
        *vector("force", "N", "ground reaction force on the foot, world"),
        Field("x", "m", "foot contact point, world, x"),
        Field("y", "m", "foot contact point, world, y"),
        Field("z", "m", "foot contact point, world, z"),
        Field("x_hip", "m", "foot from its hip, heading frame, forward"),
        Field("y_hip", "m", "foot from its hip, heading frame, leftward"),
        Field("z_hip", "m", "foot from its hip, up"),
        Field("surface", "", "surface the foot touches ('' none)", "int", labels=tuple(surfaces)),
    ]
    out = [
        *vector("base.pos", "m", "base origin, world"),
        *vector("base.quat", "1", "base orientation quaternion", axes="wxyz"),
        Field("base.rpy.roll", "rad", "base roll (about x)"),
        Field("base.rpy.pitch", "rad", "base pitch (about y)"),
        Field("base.rpy.yaw", "rad", "base heading (about z)"),
        *vector("base.vel", "m/s", "base origin velocity, world"),
        *vector("base.omega", "rad/s", "base angular velocity, world"),
        Field(
            "base.v_over_surface", "m/s", "speed over the surface under the base, along the heading"
        ),
        Field("base.surface_vel_x", "m/s", "velocity of the surface under the base, world x"),
        Field("joint.q", "rad", "actuated joint positions (meta `joints` order)", count=n_joints),
        Field("joint.qd", "rad/s", "actuated joint velocities", count=n_joints),
        Field("joint.tau", "N m", "joint torques applied", count=n_joints),
        *per_leg("foot", legs, foot),
        Field("cmd.vx", "m/s", "commanded forward speed over the world, heading frame"),
        Field("cmd.vy", "m/s", "commanded leftward speed, heading frame"),
        Field("cmd.yaw_rate", "rad/s", "commanded yaw rate"),
        *[
            Field(f"belts.{b}", "m/s", f"belt {b}'s surface speed (backward positive)")
            for b in belts
        ],
        *vector("ext.force", "N", "external force on the base (pushes, leash), world"),
        *vector("ext.torque", "N m", "external torque on the base about its CoM, world"),
        Field("ext.push", "", "index of the push acting (-1: none)", "int"),
        Field("ext.leash_tension", "N", "leash tension"),
    ]
    if leash:
        out += vector("ext.handle", "m", "leash handle, world")
    return out


def tick_layout(
    controller: Controller,
    n_joints: int,
    surfaces: Sequence[str],
    belts: Sequence[str],
    leash: bool,
) -> RecordLayout:
    """The whole tick record of a run: the simulator's fields, then the controller's."""
    legs = controller.robot.leg_names
    return RecordLayout(
        (
            *runner_fields(legs, n_joints, surfaces, belts, leash),
            *prefixed("ctrl", controller.term_fields()),
        )
    )


def surface_labels(names: Sequence[str]) -> tuple[str, ...]:
    """Labels of ``foot.<LEG>.surface``: none first, then each surface once."""
    return (NO_SURFACE, *dict.fromkeys(names))


class TickRecorder:
    """Fills one preallocated record per tick (:attr:`values`, in :attr:`layout` order)."""

    def __init__(
        self,
        sc: Scenario,
        controller: Controller,
        n_joints: int,
        surfaces: Sequence[str],
        leash: bool,
    ) -> None:
        belts = [b.name for b in sc.world.belts]
        self.labels = surface_labels(surfaces)
        self._label_of = {s: i for i, s in enumerate(self.labels)}
        self.layout = L = tick_layout(controller, n_joints, self.labels, belts, leash)
        self.values = np.zeros(L.size)
        self.controller = controller
        controller.bind_terms(L, "ctrl")
        self._leash = leash
        # record() fills the simulator's fields in one pass, in the order runner_fields()
        # declares them; tick_layout() puts them first, the controller's (ctrl.*) after.
        self._n_runner = sum(1 for c in L.columns if not c.startswith("ctrl."))
        self._no_handle = np.full(3, math.nan)
        self._no_speeds = np.zeros(0)
        self._k_fill = entry_on_first_call(self, "_k_fill", _fill_runner_record)

    def record(
        self,
        qpos: FloatArray,
        qvel: FloatArray,
        q_adr: NDArray[np.intp],
        qd_adr: NDArray[np.intp],
        tau: FloatArray,
        w: TickWorld,
    ) -> FloatArray:
        """This tick's record: ``qpos``/``qvel`` MuJoCo's state, the actuated joints' at
        ``q_adr``/``qd_adr`` in it."""
        kin = self.controller.kin
        cmd = w.cmd
        handle = w.handle if w.handle is not None else self._no_handle
        filled = self._k_fill(
            self.values, qpos, qvel, q_adr, qd_adr, tau, w.R, w.v_over, w.v_surf,
            kin.foot_pos, kin.hip_pos, w.contact, w.force, w.surface,
            cmd.vx_mps, cmd.vy_mps, cmd.yaw_rate_rps, np.array(w.speeds, dtype=np.float64) if w.speeds else self._no_speeds,
            w.f_ext, w.torque,
            w.push_i, w.tension, self._leash, handle,
        )  # fmt: skip
        if filled != self._n_runner:  # _fill_runner_record and runner_fields disagree
            raise AssertionError(f"the record kernel fills {filled} of {self._n_runner} fields")
        self.controller.write_terms(self.values)
        return self.values


@numba.njit(cache=True)
def _fill_runner_record(
    v: FloatArray,
    qpos: FloatArray,
    qvel: FloatArray,
    q_adr: NDArray[np.intp],
    qd_adr: NDArray[np.intp],
    tau: FloatArray,
    R: FloatArray,
    v_over: float,
    v_surf: float,
    foot_pos: FloatArray,
    hip_pos: FloatArray,
    contact: NDArray[np.bool_],
    force: FloatArray,
    surface: NDArray[np.intp],
    vx: float,
    vy: float,
    yaw_rate: float,
    speeds: FloatArray,
    f_ext: FloatArray,
    torque: FloatArray,
    push_i: int,
    tension: float,
    leash: bool,
    handle: FloatArray,
) -> int:
    """The simulator's fields of record ``v``, in the order :func:`runner_fields` declares
    them (``TickRecorder`` puts them first and checks the count returned against the layout's;
    ``tests/sim/test_record.py`` checks each field holds its own quantity)."""
    yaw = math.atan2(R[1, 0], R[0, 0])
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    i = 0
    for j in range(7):
        v[i] = qpos[j]
        i += 1
    v[i], v[i + 1], v[i + 2] = roll, pitch, yaw
    i += 3
    for j in range(3):
        v[i] = qvel[j]
        i += 1
    for j in range(3):  # angular velocity: MuJoCo's is in the base frame
        v[i] = R[j, 0] * qvel[3] + R[j, 1] * qvel[4] + R[j, 2] * qvel[5]
        i += 1
    v[i], v[i + 1] = v_over, v_surf
    i += 2
    for j in range(q_adr.shape[0]):
        v[i] = qpos[q_adr[j]]
        i += 1
    for j in range(qd_adr.shape[0]):
        v[i] = qvel[qd_adr[j]]
        i += 1
    for j in range(tau.shape[0]):
        v[i] = tau[j]
        i += 1
    c, sn = math.cos(yaw), math.sin(yaw)
    for k in range(foot_pos.shape[0]):
        fx, fy, fz = foot_pos[k, 0], foot_pos[k, 1], foot_pos[k, 2]
        dx, dy = fx - hip_pos[k, 0], fy - hip_pos[k, 1]  # foot from hip, in the heading frame
        v[i] = 1.0 if contact[k] else 0.0
        v[i + 1], v[i + 2], v[i + 3] = force[k, 0], force[k, 1], force[k, 2]
        v[i + 4], v[i + 5], v[i + 6] = fx, fy, fz
        v[i + 7] = c * dx + sn * dy
        v[i + 8] = -sn * dx + c * dy
        v[i + 9] = fz - hip_pos[k, 2]
        v[i + 10] = surface[k]
        i += 11
    v[i], v[i + 1], v[i + 2] = vx, vy, yaw_rate
    i += 3
    for j in range(speeds.shape[0]):
        v[i] = speeds[j]
        i += 1
    for j in range(3):
        v[i + j] = f_ext[j]
        v[i + 3 + j] = torque[j]
    i += 6
    v[i], v[i + 1] = push_i, tension
    i += 2
    if leash:
        v[i], v[i + 1], v[i + 2] = handle[0], handle[1], handle[2]
        i += 3
    return i


def schema_markdown() -> str:
    """``docs/log-schema.md``: every field of ``/state``, for a quadruped on a world with a
    belt and a leash (other robots differ in their leg names and joint count only)."""
    from fistool.control.controller import term_fields
    from fistool.control.gait import ClockedScheduler, StandScheduler
    from fistool.control.utility import UtilityScheduler

    legs = ("LF", "RF", "LH", "RH")
    sim = RecordLayout(
        tuple(runner_fields(legs, 12, surface_labels(["ground", "belt"]), ["belt"], True))
    )
    common = RecordLayout(tuple(prefixed("ctrl", term_fields(legs[:1], [], []))))
    parts = [
        "# The `/state` record of a fistool log",
        "",
        "Generated from `fistool/sim/record.py` (`python -m fistool.sim.record > "
        "docs/log-schema.md`); a test keeps it current. One protobuf message per control tick "
        "(schema `fistool.State`, generated from the run's record layout; the layout with these "
        "units and meanings is in the channel's metadata under `fistool.layout`). Every value "
        "is a 32-bit float or integer; NaN where undefined. `fistool.log.frames.load_frames` "
        "reads the columns below; `LogData.records` gives nested dicts.",
        "",
        "Shown for a quadruped (legs `LF RF LH RH`, 12 joints) on a world with a belt named "
        "`belt` and a leash; `belts.*` and `ext.handle.*` exist only in such worlds.",
        "",
        "## Simulator (ground truth)",
        "",
        sim.markdown(),
        "",
        "## Controller, every scheduler (per leg shown for `LF`)",
        "",
        common.markdown(),
    ]
    for name, sched in (
        ("utility", UtilityScheduler),
        ("baseline-trot, baseline-walk", ClockedScheduler),
        ("stand", StandScheduler),
    ):
        leg, gait = sched.term_fields()
        fields = [*prefixed("ctrl.legs.LF", leg), *prefixed("ctrl.gait", gait)]
        parts += ["", f"## Controller `{name}`: its own fields", ""]
        parts.append(RecordLayout(tuple(fields)).markdown() if fields else "None.")
    return "\n".join(parts) + "\n"


if __name__ == "__main__":
    print(schema_markdown(), end="")
