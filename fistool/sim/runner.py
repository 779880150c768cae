"""The scenario runner: builds robot, world and controller, steps them, hands every control
tick to a sink, and judges the run (fall, distance, speed, steps).

The runner knows nothing of log formats: it calls a :class:`TickSink` (``fistool.log``
provides the MCAP one), so ``sim`` never imports ``log``. A fall is a result, not an error;
Ctrl-C ends the run early and still finishes the sink.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import mujoco
import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.controller import Controller
from fistool.control.kinematics import as_slice
from fistool.control.state import Command, RobotState
from fistool.kernel_entry import entry_on_first_call
from fistool.records import RecordLayout
from fistool.robot.model import RobotModel, load_robot, restrict_leg_motion
from fistool.robot.override import load_override
from fistool.sim.contacts import count_steps
from fistool.sim.disturbance import LeashModel, PushSchedule
from fistool.sim.mjcf import compile_spec, pin_to_qpos, robot_spec, sim_index
from fistool.sim.record import TickRecorder, TickWorld, surface_labels
from fistool.sim.scenario import Scenario
from fistool.sim.schedules import belt_speeds_held, command_held
from fistool.sim.world import add_world, enable_belts, surface_at

FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def _add_contact_force(
    force: FloatArray, k: int, f6: FloatArray, frame: FloatArray, sign: float
) -> None:
    """Add contact force ``f6`` (normal, tangent 1, tangent 2 in the contact's ``frame``, on
    geom 2; ``sign`` -1 for the force on geom 1) to foot ``k``'s, world."""
    fn, f1, f2 = f6[0] * sign, f6[1] * sign, f6[2] * sign
    for j in range(3):  # frame rows: normal, tangent 1, tangent 2 (world)
        force[k, j] += fn * frame[j] + f1 * frame[3 + j] + f2 * frame[6 + j]


@numba.njit(cache=True)
def _foot_contacts(
    ncon: int,
    geom1: NDArray[np.int32],
    geom2: NDArray[np.int32],
    efc_address: NDArray[np.int32],
    dim: NDArray[np.int32],
    frames: FloatArray,
    efc_force: FloatArray,
    world: NDArray[np.bool_],
    foot_of: NDArray[np.int64],
    label_of: NDArray[np.int64],
    contact: NDArray[np.bool_],
    force: FloatArray,
    surface: NDArray[np.intp],
) -> int:
    """:meth:`ScenarioRun.contacts` over MuJoCo's contact arrays in one pass: each foot's
    flag, world force and surface label; returns the first non-foot robot geom touching the
    world (-1 if none). The force is what ``mj_contactForce`` gives for an elliptic cone (the
    model's): the contact's ``efc_force`` rows, none if the contact has no constraint rows."""
    contact[:] = False
    force[:] = 0.0
    surface[:] = 0
    f6 = np.zeros(6)
    bad = -1
    for i in range(ncon):
        g1, g2 = geom1[i], geom2[i]
        w1 = world[g1]
        if w1 == world[g2]:
            continue
        if w1:
            wg, rg, sign = g1, g2, 1.0
        else:
            wg, rg, sign = g2, g1, -1.0
        k = foot_of[rg]
        if k < 0:
            if bad < 0:
                bad = rg
            continue
        f6[:] = 0.0
        adr = efc_address[i]
        if adr >= 0:
            for j in range(dim[i]):
                f6[j] = efc_force[adr + j]
        _add_contact_force(force, k, f6, frames[i], sign)
        contact[k] = True
        surface[k] = label_of[wg]
    return bad


class TickSink(Protocol):
    """Receives the run: metadata and the record layout first, one record per control tick
    (a ``(layout.size,)`` array, reused: copy what you keep), then the summary."""

    def start(self, meta: dict[str, Any], mjcf_xml: str, layout: RecordLayout) -> None: ...

    def tick(self, t_s: float, record: FloatArray) -> None: ...

    def flush(self) -> None: ...

    def finish(self, summary: dict[str, Any]) -> None: ...


@dataclass
class RunSummary:
    """What a run did.

    Attributes:
        duration_s: simulated time actually run, s.
        fell, fall_time_s, fall_reason: whether, when and why the robot fell.
        distance_m: distance walked over the surface under the base, along the heading, m.
        mean_speed_mps: ``distance_m / duration_s``.
        steps: touchdowns per leg.
        interrupted: the run was stopped (Ctrl-C) before its end.
        wall_s, realtime_factor: wall-clock time and simulated s per wall s.
        notes: things the user should know (model repairs, no display for the viewer, ...).
    """

    scenario: str
    robot: str
    controller: str
    duration_s: float = 0.0
    fell: bool = False
    fall_time_s: float | None = None
    fall_reason: str = ""
    distance_m: float = 0.0
    mean_speed_mps: float = 0.0
    steps: dict[str, int] = field(default_factory=dict)
    interrupted: bool = False
    wall_s: float = 0.0
    realtime_factor: float = 0.0
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def prepare_robot(sc: Scenario) -> RobotModel:
    """The scenario's robot, with its injury applied (simulator and FIS alike)."""
    override = load_override(sc.robot_override) if sc.robot_override else None
    robot = load_robot(sc.robot, override=override)
    if sc.injury is not None:
        robot = restrict_leg_motion(robot, sc.injury.leg, sc.injury.half_range_rad)
    return robot


STOP_CHECK_TICKS = 50  # how often a run asks stop_requested() (0.1 s at 500 Hz)


class _InterruptFlag:
    """Turns SIGINT and SIGTERM into a flag the run loop checks between ticks (main thread
    only), so Ctrl-C or a job scheduler's kill still ends the run with a finished log.

    A KeyboardInterrupt raised inside the MCAP writer's chunk builder could leave a chunk half
    written, and the log then read as unfinished; the flag ends the run at a tick boundary.
    """

    def __init__(self) -> None:
        self.raised = False
        self._previous: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: object) -> None:
        self.raised = True

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            if handler is not None:  # None: the handler was not set from Python
                signal.signal(sig, handler)
        self._previous = {}


class _DataViews:
    """The MjData arrays a tick reads and writes, as views taken once: each attribute access
    on MjData builds a new numpy view (0.1-0.4 us), a dozen of them a tick. MjData's buffers
    live as long as it does and mj_step never reallocates them."""

    def __init__(self, d: mujoco.MjData, base_body: int) -> None:
        self.qpos, self.qvel, self.ctrl = d.qpos, d.qvel, d.ctrl
        self.base_R = d.xmat[base_body].reshape(3, 3)  # the base's rotation, world
        self.base_xmat = d.xmat[base_body]
        self.base_xfrc = d.xfrc_applied[base_body]
        self.base_xipos = d.xipos[base_body]


class ScenarioRun:
    """A scenario made ready to run: MuJoCo model and data, controller, disturbances."""

    def __init__(self, sc: Scenario, robot: RobotModel | None = None) -> None:
        self.sc = sc
        self.robot = robot or prepare_robot(sc)
        r = self.robot
        self.nsub = int(round(sc.rates.physics_hz / sc.rates.control_hz))
        self.rs = robot_spec(r, sc.sim, 1.0 / sc.rates.physics_hz)
        # Standing feet in the world (Pinocchio), to lay boards under legs.
        import pinocchio as pin

        data = r.model.createData()
        pin.framesForwardKinematics(r.model, data, r.q_standing)
        feet = np.array([data.oMf[r.model.getFrameId(l.foot_frame)].translation for l in r.legs])
        self.surfaces = add_world(self.rs.spec, sc.world, r, feet[:, :2], sc.sim)
        self.m = compile_spec(self.rs)
        self.d = mujoco.MjData(self.m)
        self.idx = sim_index(self.rs, self.m)
        self.mjcf_xml = self.rs.spec.to_xml()
        m = self.m
        self.belt_geoms = [m.geom(f"belt_{b.name}").id for b in sc.world.belts]
        if self.belt_geoms:
            enable_belts(m)
        self._belt_of_surface = {b.name: i for i, b in enumerate(sc.world.belts)}
        self.world_geom = np.zeros(m.ngeom, dtype=bool)
        for g in range(m.ngeom):
            self.world_geom[g] = m.geom_bodyid[g] == 0
        self.foot_of_geom = np.full(m.ngeom, -1)
        for k, g in enumerate(self.idx.foot_geom_ids):
            self.foot_of_geom[g] = k
        self.surface_of_geom = {
            m.geom(f"board_{b.name}").id: s
            for b, s in zip(sc.world.boards, self.surfaces, strict=False)
        }
        for b, gid in zip(sc.world.belts, self.belt_geoms, strict=True):
            self.surface_of_geom[gid] = next(
                s for s in self.surfaces if s.kind == "belt" and s.name == b.name
            )
        # Surface labels as the log's records number them ('' none, then each surface once).
        self.surface_labels = surface_labels([s.name for s in self.surfaces])
        label = {name: i for i, name in enumerate(self.surface_labels)}
        self._label_of_geom = {g: label[s.name] for g, s in self.surface_of_geom.items()}
        self._ground_label = label.get("ground", 0)
        n_legs = len(self.robot.legs)
        self.contact = np.zeros(n_legs, dtype=bool)
        self.force = np.zeros((n_legs, 3))
        self.surface = np.zeros(n_legs, dtype=np.intp)
        # Each world geom's surface label (the ground's for geoms that are no surface).
        self._label_of = np.full(m.ngeom, self._ground_label, dtype=np.int64)
        for g, lab in self._label_of_geom.items():
            self._label_of[g] = lab
        # The actuated joints' addresses in qpos and qvel (slices where contiguous: cheaper)
        self._q_adr = as_slice(self.idx.qpos_adr)
        self._qd_adr = as_slice(self.idx.dof_adr)
        self._leg_names = self.robot.leg_names
        self._place_robot()
        self.controller = Controller(r, sc.controller, rate_hz=sc.rates.control_hz)
        self.pushes = PushSchedule(sc.pushes, 1.0 / sc.rates.control_hz, r.mass_kg)
        hips = np.array([l.hip_base for l in r.legs])
        attach = np.array([hips[:, 0].max(), 0.0, 0.0])
        self.leash = LeashModel(sc.leash, attach, self.d.qpos[:3].copy()) if sc.leash else None
        self.rng = np.random.default_rng(sc.seed)
        n = sc.sensor_noise
        self._noisy = bool(n.base_vel_mps or n.base_omega_rps or n.joint_pos_rad or n.joint_vel_rps)
        self._last_cmd, self._last_cmd_values = Command(), (0.0, 0.0, 0.0)
        self._cmd_until = -math.inf
        self.base_height0 = float(self.d.qpos[2])
        self._views = _DataViews(self.d, self.idx.base_body_id)
        # MuJoCo's contact fields are strided views, contiguous when there is one contact.
        self._k_foot_contacts = entry_on_first_call(
            self, "_k_foot_contacts", _foot_contacts, any_layout=True
        )
        self.notes = list(self.robot.notes) + list(self.rs.notes) + self.controller.notes

    def _place_robot(self) -> None:
        """Standing pose, lowered or raised so no foot is inside its surface and the lowest
        just touches (0.2 mm deep, so feet are in contact from the first tick); feet over a
        higher board set the height, the others drop the difference."""
        m, d, idx, r = self.m, self.d, self.idx, self.robot
        d.qpos[:] = pin_to_qpos(r.q_standing, r, idx, m.nq)
        mujoco.mj_kinematics(m, d)
        gaps = []
        for g in idx.foot_geom_ids:
            x, y, z = d.geom_xpos[g]
            top = self.surfaces[surface_at(self.surfaces, x, y)].height_m
            gaps.append(z - m.geom_size[g][0] - top)
        d.qpos[2] -= min(gaps) + 2e-4
        mujoco.mj_forward(m, d)

    # One tick's state, as the robot's sensors would give it (plus optional noise).
    def state(self, contact: NDArray[np.bool_]) -> RobotState:
        v = self._views
        R = v.base_R
        # One copy of each state vector, the fields views into it (a tick's state is its own).
        qpos, qvel = v.qpos.copy(), v.qvel.copy()
        s = RobotState(
            self.d.time,
            qpos[0:3],
            qpos[3:7],
            qvel[0:3],
            R.dot(qvel[3:6]),  # (R @ v: the same BLAS call, at twice the dispatch cost)
            qpos[self._q_adr],
            qvel[self._qd_adr],
            contact.copy(),
        )
        if self._noisy:
            n = self.sc.sensor_noise
            rng = self.rng
            s.base_lin_vel = s.base_lin_vel + rng.normal(0, n.base_vel_mps, 3)
            s.base_ang_vel = s.base_ang_vel + rng.normal(0, n.base_omega_rps, 3)
            s.q = s.q + rng.normal(0, n.joint_pos_rad, s.q.shape)
            s.qd = s.qd + rng.normal(0, n.joint_vel_rps, s.qd.shape)
        return s

    def contacts(self) -> str:
        """Per foot, into :attr:`contact`, :attr:`force` and :attr:`surface`: in contact, the
        ground force on it (world, N) and the label of the surface it touches (an index into
        :attr:`surface_labels`). Returns the name of a non-foot robot geom touching the world
        ('' if none)."""
        m, d = self.m, self.d
        c = d.contact
        rg = self._k_foot_contacts(
            d.ncon, c.geom1, c.geom2, c.efc_address, c.dim, c.frame, d.efc_force,
            self.world_geom, self.foot_of_geom, self._label_of, self.contact, self.force,
            self.surface,
        )  # fmt: skip
        if rg < 0:
            return ""
        return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, rg) or f"geom {rg}"

    def run(
        self,
        sink: TickSink | None = None,
        progress: Callable[[float], None] | None = None,
        viewer: bool = False,
        video: str | None = None,
        meta: dict[str, Any] | None = None,
        stop_requested: Callable[[], bool] | None = None,
    ) -> RunSummary:
        """Run the scenario, handing each tick to ``sink``. SIGINT or SIGTERM, or
        ``stop_requested()`` turning true (checked every 0.1 simulated s: a suite's stop
        event, which a worker still starting up cannot miss as it can a signal), ends the run
        between ticks with a finished log."""
        sc, m, d, idx = self.sc, self.m, self.d, self.idx
        r = self.robot
        summary = RunSummary(sc.name, r.name, sc.controller.kind, notes=self.notes)
        legs = r.leg_names
        n_legs = len(legs)
        recorder = None
        if sink is not None:
            recorder = TickRecorder(
                sc,
                self.controller,
                len(idx.qpos_adr),
                [s.name for s in self.surfaces],
                self.leash is not None,
            )
            sink.start(
                meta or {},
                self.mjcf_xml,
                recorder.layout,
            )
        view = self._open_viewer(summary) if viewer else None
        frames, renderer = self._open_renderer(video, summary)
        dt = 1.0 / sc.rates.control_hz
        n_ticks = int(round(sc.duration_s * sc.rates.control_hz))
        # Each logged tick's contact flags, for the step count (the analysis's own rule).
        tick_t = np.zeros(n_ticks)
        tick_contact = np.zeros((n_ticks, n_legs), dtype=bool)
        n_logged = 0
        distance = 0.0
        next_flush = 1.0
        next_progress = 0.0
        next_frame = 0.0
        views = self._views
        qpos, qvel, ctrl, R = views.qpos, views.qvel, views.ctrl, views.base_R
        base_xmat, base_xfrc = views.base_xmat, views.base_xfrc
        act = as_slice(idx.actuator_ids)
        belts = sc.world.belts
        speeds: list[float] = []
        belts_until = -math.inf
        wall0 = time.perf_counter()
        t = 0.0
        stop = _InterruptFlag()
        no_torque = np.zeros(3)  # the torque on the base without a leash (never written)
        xfrc_set = False  # the base's external force was set last tick (not yet zeroed)
        try:
            for tick in range(n_ticks):
                if stop_requested is not None and tick % STOP_CHECK_TICKS == 0 and stop_requested():
                    stop.raised = True
                if stop.raised:  # Ctrl-C: end between ticks, never inside a log write
                    summary.interrupted = True
                    break
                t = d.time
                bad = self.contacts()
                contact = self.contact
                # Fall?
                bx, by, bz = qpos[0:3].tolist()
                under = self.surfaces[surface_at(self.surfaces, bx, by)]
                low = bz - under.height_m < sc.fall.min_height_frac * (self.base_height0)
                if (bad and sc.fall.non_foot_contact) or low:
                    summary.fell = True
                    summary.fall_time_s = t
                    summary.fall_reason = f"{bad} touched the ground" if bad else "base too low"
                    break
                tick_t[n_logged] = t
                tick_contact[n_logged] = contact
                n_logged += 1
                # World at this tick.
                if belts and t >= belts_until:  # (between their changes the speeds stand)
                    speeds, belts_until = belt_speeds_held(belts, t)
                    for gid, v in zip(self.belt_geoms, speeds, strict=True):
                        m.geom_surfacevel[gid, 0] = -v
                cmd = self._command(t)
                s = self.state(contact)
                tau = self.controller.step(s, cmd)
                ctrl[act] = tau
                r00, _, _, r10 = base_xmat[:4].tolist()
                yaw = math.atan2(r10, r00)
                f_push, push_i = self.pushes.force(tick, yaw)
                tension = 0.0
                handle = None
                if self.leash is not None:
                    f_ext = f_push.copy()
                    att = qpos[0:3] + R @ self.leash.attach_base
                    att_vel = qvel[0:3] + np.cross(R @ qvel[3:6], att - qpos[0:3])
                    f_l, tension, handle = self.leash.force(t, att, att_vel)
                    f_ext += f_l
                    torque = np.cross(att - views.base_xipos, f_l)
                else:  # the push alone (it is not changed here: no copy)
                    f_ext, torque = f_push, no_torque
                if push_i >= 0 or self.leash is not None or xfrc_set:
                    base_xfrc[:3] = f_ext
                    base_xfrc[3:] = torque
                    # Written again next tick, zero or not, until nothing acts.
                    xfrc_set = push_i >= 0 or self.leash is not None
                # Speed over the surface under the base, along the heading.
                b_i = self._belt_of_surface.get(under.name) if under.kind == "belt" else None
                v_surf = -speeds[b_i] if b_i is not None else 0.0
                c, sn = math.cos(yaw), math.sin(yaw)
                vx, vy = qvel[:2].tolist()
                v_over = (vx - v_surf) * c + vy * sn
                distance += v_over * dt
                if recorder is not None:
                    world = TickWorld(
                        contact,
                        self.force,
                        self.surface,
                        R,
                        cmd,
                        speeds,
                        f_ext,
                        torque,
                        push_i,
                        tension,
                        handle,
                        v_surf,
                        v_over,
                    )
                    rec = recorder.record(qpos, qvel, idx.qpos_adr, idx.dof_adr, tau, world)
                    sink.tick(t, rec)
                    if t >= next_flush:
                        sink.flush()
                        next_flush += 1.0
                mujoco.mj_step(m, d, self.nsub)
                if progress is not None and t >= next_progress:
                    progress(t)
                    next_progress += 0.1
                if view is not None:
                    if not view.is_running():
                        break
                    view.sync()
                if renderer is not None and t >= next_frame:
                    renderer.update_scene(d, camera=self._camera)
                    frames.append(renderer.render().copy())
                    next_frame += 1 / 30
            t = d.time
        except KeyboardInterrupt:
            summary.interrupted = True
            t = d.time
        finally:
            stop.restore()
        summary.duration_s = float(t)
        summary.distance_m = distance
        summary.mean_speed_mps = distance / t if t > 0 else 0.0
        summary.steps = {
            leg: count_steps(tick_t[:n_logged], tick_contact[:n_logged, k])
            for k, leg in enumerate(legs)
        }
        summary.wall_s = time.perf_counter() - wall0
        summary.realtime_factor = summary.duration_s / summary.wall_s if summary.wall_s else 0.0
        if video and frames:
            self._save_video(frames, video, summary)
        if view is not None:
            view.close()
        if sink is not None:
            sink.finish(summary.as_dict())
        return summary

    def _command(self, t: float) -> Command:
        if t < self._cmd_until:  # the schedule holds this command until its next change
            return self._last_cmd
        v, self._cmd_until = command_held(self.sc.command, t, self.sc.command_ramp_s)
        if v != self._last_cmd_values:  # the same command as last tick: the same object
            self._last_cmd, self._last_cmd_values = Command(*v), v
        return self._last_cmd

    def _open_viewer(self, summary: RunSummary) -> Any:
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            summary.notes.append("--viewer: no display here (DISPLAY unset); ran without it")
            return None
        try:
            import mujoco.viewer

            return mujoco.viewer.launch_passive(self.m, self.d)
        except Exception as err:  # any GL/GUI failure: run on without the viewer
            summary.notes.append(
                f"--viewer: could not open MuJoCo's viewer ({err}); ran without it"
            )
            return None

    def _open_renderer(self, video: str | None, summary: RunSummary) -> tuple[list[Any], Any]:
        if not video:
            return [], None
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = self.idx.base_body_id
        cam.distance = 6.0 * self.robot.hip_height_m
        cam.elevation = -15.0
        cam.azimuth = 135.0
        self._camera = cam
        try:
            return [], mujoco.Renderer(self.m, 360, 480)
        except Exception as err:  # no OpenGL (EGL/OSMesa/GLFW) on this machine
            summary.notes.append(
                f"--video: offscreen rendering is not available here ({str(err).splitlines()[0]}); "
                "set MUJOCO_GL=egl or osmesa where installed. The run went on without video."
            )
            return [], None

    def _save_video(self, frames: list[Any], path: str, summary: RunSummary) -> None:
        from PIL import Image

        imgs = [Image.fromarray(f) for f in frames]
        imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=33, loop=0)
        summary.notes.append(f"video: {len(imgs)} frames written to {path}")


def run_scenario(
    sc: Scenario,
    sink: TickSink | None = None,
    progress: Callable[[float], None] | None = None,
    **kw: Any,
) -> RunSummary:
    """Build and run ``sc``; see :class:`ScenarioRun`."""
    return ScenarioRun(sc).run(sink, progress, **kw)
