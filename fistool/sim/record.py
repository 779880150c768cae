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

import numpy as np
from numpy.typing import NDArray

from fistool.control.controller import Controller
from fistool.control.state import Command
from fistool.records import Field, RecordLayout, per_leg, prefixed, vector

if TYPE_CHECKING:
    from fistool.sim.scenario import Scenario

FloatArray = NDArray[np.float64]

#: Label of a foot that touches nothing (``foot.<LEG>.surface``).
NO_SURFACE = ""


class TickWorld(NamedTuple):
    """What the simulator saw and applied in one tick, for the log record."""

    contact: list[bool]
    force: list[list[float]]
    surface: list[str]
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

    def record(
        self,
        qpos: FloatArray,
        qvel: FloatArray,
        q: FloatArray,
        qd: FloatArray,
        tau: FloatArray,
        w: TickWorld,
    ) -> FloatArray:
        """This tick's record: ``qpos``/``qvel`` the free base's MuJoCo state, ``q``/``qd``
        the actuated joints'."""
        R = w.R
        yaw = math.atan2(R[1, 0], R[0, 0])
        roll = math.atan2(R[2, 1], R[2, 2])
        pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
        # The simulator's fields in layout order (checked in __init__), as one list of Python
        # floats and one slice assignment: 25 numpy assignments cost three times as much.
        vals: list[float] = qpos[0:7].tolist()
        vals += (roll, pitch, yaw)
        vals += qvel[0:3].tolist()
        vals += (R @ qvel[3:6]).tolist()
        vals += (w.v_over, w.v_surf)
        vals += q.tolist()
        vals += qd.tolist()
        vals += tau.tolist()
        kin = self.controller.kin
        c, sn = math.cos(yaw), math.sin(yaw)
        lab = self._label_of
        for k, ((fx, fy, fz), (hx, hy, hz)) in enumerate(
            zip(kin.foot_pos.tolist(), kin.hip_pos.tolist(), strict=True)
        ):
            dx, dy = fx - hx, fy - hy  # foot from hip, in the heading frame
            vals.append(w.contact[k])
            vals += w.force[k]
            vals += (fx, fy, fz, c * dx + sn * dy, -sn * dx + c * dy, fz - hz)
            vals.append(lab[w.surface[k]])
        vals += (w.cmd.vx_mps, w.cmd.vy_mps, w.cmd.yaw_rate_rps)
        vals += w.speeds
        vals += w.f_ext.tolist()
        vals += w.torque.tolist()
        vals += (w.push_i, w.tension)
        if self._leash:
            vals += w.handle.tolist() if w.handle is not None else [math.nan] * 3
        v = self.values
        v[: self._n_runner] = vals
        self.controller.write_terms(v)
        return v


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
