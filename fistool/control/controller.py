"""The leg controller: state in, joint torques out, once per control tick.

Stance legs share the body wrench through :class:`~fistool.control.balance.ForceQP`; swing
legs track :func:`~fistool.control.swing.swing_reference` with Cartesian PD
(:func:`~fistool.control.swing.swing_force`) plus gravity feed-forward; a
:class:`~fistool.control.gait.GaitScheduler` decides lift-offs and touchdown targets. A swing ends at foot contact after half its nominal time (early contact), or, when the
ground is lower than expected, after the foot has reached down for a further half swing (that
stance is marked not yet ``landed`` until the foot finds the ground).
It never touches the simulator: it could run on hardware with a state estimator in front.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.balance import GRAVITY, ForceQP, friction_demand
from fistool.control.gait import (
    ClockedScheduler,
    GaitContext,
    GaitScheduler,
    LegArrays,
    LegStatus,
    StandScheduler,
    alternating_offsets,
    wave_offsets,
)
from fistool.control.kinematics import Kinematics
from fistool.control.params import ControllerParams, swing_time_for
from fistool.control.state import STANCE, SWING, Command, RobotState, yaw_of
from fistool.control.support import support_sway
from fistool.control.swing import swing_forces
from fistool.control.utility import UtilityScheduler
from fistool.kernel_entry import entry_on_first_call
from fistool.records import Field, RecordLayout, per_leg, prefixed
from fistool.robot.model import RobotModel

#: The clocked trot's stance, in swing times (Cheetah 3's 0.3 s against 0.25 s swings).
TROT_STANCE_SWINGS = 1.2
#: The pitch integral (``BalanceGains.ki_pitch``) asks at most what the PD asks at this error.
PITCH_INTEGRAL_LIMIT_RAD = 0.05

FloatArray = NDArray[np.float64]


def make_scheduler(robot: RobotModel, p: ControllerParams) -> tuple[GaitScheduler, float]:
    """The scheduler named by ``p.kind`` and the stance time it uses."""
    names = robot.leg_names
    swing = swing_time_for(p, robot.hip_height_m)
    max_step = p.max_step_frac * robot.hip_height_m
    if p.kind == "stand":
        return StandScheduler(), p.stance_time_s or TROT_STANCE_SWINGS * swing
    if p.kind == "utility":
        from fistool.fis.cache import cached_precompute
        from fistool.fis.tables import FISParams, FISTables

        how: list[str] = []

        def tables_for(nodes: int, dims: int) -> FISTables:
            params = FISParams(
                n_nodes=nodes,
                hip_height_m=robot.hip_height_m,
                sweep_limit_frac=p.utility.sweep_limit_frac,
                dims=dims,
            )
            tables, note = cached_precompute(robot, params)
            how.append(f"FIS tables ({dims}D, {nodes} nodes): {note}")
            return tables

        u = p.utility
        tables = tables_for(u.fis_nodes, 2)
        tables_3d = tables_for(u.fis_nodes_3d, 3) if u.utility_dims == 3 else None
        sched = UtilityScheduler(robot, tables, p.utility, swing, tables_3d)
        sched.notes = [*how, *sched.notes]
        return sched, p.stance_time_s or TROT_STANCE_SWINGS * swing
    hips = np.array([leg.hip_base for leg in robot.legs])
    if p.kind == "baseline-trot":  # a hexapod's tripod gait
        st = p.stance_time_s or TROT_STANCE_SWINGS * swing
        offs = alternating_offsets(hips)
    else:  # one leg at a time: stance is the other legs' swings
        st = p.stance_time_s or (len(names) - 1) * swing
        offs = wave_offsets(hips)
    sched = ClockedScheduler(
        p.kind, offs, names, swing, st, p.start_delay_s, p.raibert_gain, max_step
    )
    return sched, st


@numba.njit(cache=True)
def _add_swing_moments(
    wrench: FloatArray,
    F_swing: FloatArray,
    swing: NDArray[np.bool_],
    foot_pos: FloatArray,
    com: FloatArray,
) -> None:
    """Add to ``wrench[3:]`` the moment about the CoM each swing leg takes from the body,
    ``(foot - CoM) x F`` for its foot force ``F_swing[k]``, N m, world."""
    for k in range(swing.shape[0]):
        if swing[k]:
            fx, fy, fz = F_swing[k, 0], F_swing[k, 1], F_swing[k, 2]
            rx, ry, rz = foot_pos[k, 0] - com[0], foot_pos[k, 1] - com[1], foot_pos[k, 2] - com[2]
            wrench[3] += ry * fz - rz * fy
            wrench[4] += rz * fx - rx * fz
            wrench[5] += rx * fy - ry * fx


#: What :func:`_pd_wrench`'s ``gains`` hold, in order (``lateral``: 1 if fore-aft and lateral
#: gains differ, else 0).
WRENCH_GAINS = (
    "kp_xy", "kd_xy", "lateral", "kp_lat", "kd_lat", "kp_h", "kd_h", "kp_att", "kd_att",
    "kp_att_pushed", "kd_att_pushed", "friction_force", "mass", "ki_pitch",
)  # fmt: skip


@numba.njit(cache=True)
def _pd_wrench(
    ex: float,
    ey: float,
    ref_yaw: float,
    pos: FloatArray,
    vel: FloatArray,
    omega: FloatArray,
    v_cmd: FloatArray,
    yaw_rate_cmd: float,
    R: FloatArray,
    foot_pos: FloatArray,
    stance: NDArray[np.bool_],
    dt: float,
    base_height: float,
    gains: FloatArray,
    pitch_int: FloatArray,
    Ig: FloatArray,
    wrench: FloatArray,
    swing_reaction: bool,
    F_swing: FloatArray,
    swing: NDArray[np.bool_],
    com: FloatArray,
) -> float:
    """The body wrench from PD on the position error ``(ex, ey)`` (m, world), height, velocity
    and attitude: ``wrench[:3]`` the force (N), ``wrench[3:]`` the angular acceleration asked
    (rad/s^2, world) times the centroidal inertia ``Ig`` (base frame) turned to the world,
    ``R Ig R^T`` (N m), plus (``swing_reaction``) the moments the swing legs take from the
    body (:func:`_add_swing_moments`). The attitude gains go from ``kp_att``, ``kd_att`` to
    ``kp_att_pushed``, ``kd_att_pushed`` as the horizontal force asked nears
    ``friction_force`` (N, what friction gives all feet). ``gains``: ``(14,)`` in the order
    of :data:`WRENCH_GAINS` (one array: fourteen scalars cost more to pass than to use).
    Returns the new yaw reference."""
    kp_xy, kd_xy, lateral, kp_lat, kd_lat = gains[0], gains[1], gains[2] != 0.0, gains[3], gains[4]
    kp_h, kd_h, kp_att, kd_att = gains[5], gains[6], gains[7], gains[8]
    kp_att_pushed, kd_att_pushed, friction_force = gains[9], gains[10], gains[11]
    mass, ki_pitch = gains[12], gains[13]
    vcx, vcy = v_cmd[0], v_cmd[1]
    pz = pos[2]
    vx, vy, vz = vel[0], vel[1], vel[2]
    ref_yaw += yaw_rate_cmd * dt
    k = 0
    zsum = 0.0
    for i in range(stance.shape[0]):
        if stance[i]:
            zsum += foot_pos[i, 2]
            k += 1
    ground = zsum / k if k else pz - base_height
    evx, evy = vcx - vx, vcy - vy
    if not lateral:
        ax = kp_xy * ex + kd_xy * evx
        ay = kp_xy * ey + kd_xy * evy
    else:  # fore-aft and lateral gains differ: apply them in the heading frame
        ch, sh = math.cos(ref_yaw), math.sin(ref_yaw)
        a_f = kp_xy * (ch * ex + sh * ey) + kd_xy * (ch * evx + sh * evy)
        a_l = kp_lat * (-sh * ex + ch * ey) + kd_lat * (-sh * evx + ch * evy)
        ax, ay = ch * a_f - sh * a_l, sh * a_f + ch * a_l
    az = kp_h * (ground + base_height - pz) - kd_h * vz
    # Attitude error: rotation vector (small-angle) of R_des R^T, R_des the yaw reference;
    # the skew part of E = R_des R^T written out (R_des's last row is [0, 0, 1]).
    c, sn = math.cos(ref_yaw), math.sin(ref_yaw)
    alpha = np.empty(3)
    e0 = 0.5 * (R[1, 2] - (sn * R[2, 0] + c * R[2, 1]))
    e1 = 0.5 * ((c * R[2, 0] - sn * R[2, 1]) - R[0, 2])
    e2 = 0.5 * ((sn * R[0, 0] + c * R[0, 1]) - (c * R[1, 0] - sn * R[1, 1]))
    # The attitude gains fall from kp_att, kd_att to their pushed values as the horizontal
    # force asked nears what friction gives (as the QP's horizontal weight rises on it).
    kp, kd = kp_att, kd_att
    if kp_att_pushed != kp_att or kd_att_pushed != kd_att:
        demand = friction_demand(mass * ax, mass * ay, friction_force)
        kp += demand * (kp_att_pushed - kp_att)
        kd += demand * (kd_att_pushed - kd_att)
    alpha[0] = kp * e0 - kd * omega[0]
    alpha[1] = kp * e1 - kd * omega[1]
    alpha[2] = kp * e2 + kd * (yaw_rate_cmd - omega[2])
    if ki_pitch > 0.0:
        # Pitch about the heading's lateral axis, integrated; clamped where it alone would ask
        # what the PD asks at PITCH_INTEGRAL_LIMIT_RAD.
        ep = -sn * e0 + c * e1
        lim = kp_att * PITCH_INTEGRAL_LIMIT_RAD / ki_pitch
        pitch_int[0] = min(max(pitch_int[0] + ep * dt, -lim), lim)
        a = ki_pitch * pitch_int[0]
        alpha[0] -= sn * a
        alpha[1] += c * a
    wrench[0] = mass * ax
    wrench[1] = mass * ay
    wrench[2] = mass * (az + GRAVITY)
    RI = R @ Ig
    for i in range(3):
        acc = 0.0
        for j in range(3):
            Iij = RI[i, 0] * R[j, 0] + RI[i, 1] * R[j, 1] + RI[i, 2] * R[j, 2]
            acc += Iij * alpha[j]
        wrench[3 + i] = acc
    if swing_reaction:
        _add_swing_moments(wrench, F_swing, swing, foot_pos, com)
    return ref_yaw


@numba.njit(cache=True)
def _surface_and_landings(
    t: float,
    settle_s: float,
    alpha: float,
    foot_vel: FloatArray,
    contact: NDArray[np.bool_],
    swing_time_s: float,
    swing_scale: FloatArray,
    early_contact_phase: float,
    stance: NDArray[np.bool_],
    since_s: FloatArray,
    landed: NDArray[np.bool_],
    surface_vel: FloatArray,
    ending: NDArray[np.bool_],
) -> int:
    """The tick's start, over the leg arrays: the ground-velocity estimate ``surface_vel``
    low-passed (``alpha``) toward the mean velocity of the stance feet that have stood
    ``settle_s`` or longer; then, into ``ending``, the legs whose mode changes now: a swing
    that ends (contact after ``early_contact_phase`` of its time ``swing_time_s *
    swing_scale[k]``, or no contact by 1.5 of it) and a stance foot that touches down for
    the first time. Returns how many."""
    settled = t - settle_s
    n = 0
    vx = vy = 0.0
    for k in range(stance.shape[0]):
        if stance[k] and since_s[k] <= settled:
            n += 1
            vx += foot_vel[k, 0]
            vy += foot_vel[k, 1]
    if n:
        sx, sy = surface_vel[0], surface_vel[1]
        surface_vel[0] = sx + alpha * (vx / n - sx)
        surface_vel[1] = sy + alpha * (vy / n - sy)
    m = 0
    for k in range(stance.shape[0]):
        if not stance[k]:
            phase = (t - since_s[k]) / (swing_time_s * swing_scale[k])
            ending[k] = (contact[k] and phase > early_contact_phase) or phase > 1.5
        else:
            ending[k] = contact[k] and not landed[k]
        m += ending[k]
    return m


@numba.njit(cache=True)
def _joint_torques(
    gravity: FloatArray,
    forces: FloatArray,
    F_swing: FloatArray,
    swing: NDArray[np.bool_],
    J_act: FloatArray,
    tau_lo: FloatArray,
    tau_hi: FloatArray,
    tau: FloatArray,
) -> None:
    """One torque map for all legs, clipped to the limits: ``tau = g + J^T F`` with ``F``
    minus the ground force on stance feet and the swing PD's force on swing feet."""
    n_legs = swing.shape[0]
    for j in range(tau.shape[0]):
        acc = 0.0
        for k in range(n_legs):
            for i in range(3):
                f = F_swing[k, i] if swing[k] else -forces[k, i]
                acc += f * J_act[3 * k + i, j]
        tau[j] = min(max(gravity[j] + acc, tau_lo[j]), tau_hi[j])


@numba.njit(cache=True)
def _write_terms(
    v: FloatArray,
    c_legs: NDArray[np.intp],
    c_body: NDArray[np.intp],
    swing: NDArray[np.bool_],
    since_s: FloatArray,
    t: float,
    steps: NDArray[np.int64],
    target: FloatArray,
    forces: FloatArray,
    wrench: FloatArray,
    surface_vel: FloatArray,
    qp_iterations: int,
    qp_solved: bool,
    qp_failures: int,
    sway: FloatArray,
) -> None:
    """:meth:`Controller.write_terms`: per leg its swing flag, time in mode, steps, target and
    force asked (``c_legs``, in that order), then the body's fields (``c_body``)."""
    i = 0
    for k in range(swing.shape[0]):
        v[c_legs[i]] = 1.0 if swing[k] else 0.0
        v[c_legs[i + 1]] = t - since_s[k]
        v[c_legs[i + 2]] = steps[k]
        for j in range(3):
            v[c_legs[i + 3 + j]] = target[k, j]
            v[c_legs[i + 6 + j]] = forces[k, j]
        i += 9
    for j in range(6):
        v[c_body[j]] = wrench[j]
    for j in range(3):
        v[c_body[6 + j]] = surface_vel[j]
    v[c_body[9]] = qp_iterations
    v[c_body[10]] = 1.0 if qp_solved else 0.0
    v[c_body[11]] = qp_failures
    v[c_body[12]], v[c_body[13]] = sway[0], sway[1]


def term_fields(
    legs: tuple[str, ...], sched_leg: list[Field], sched_gait: list[Field]
) -> list[Field]:
    """The controller's logged internals for legs ``legs``, with its scheduler's per-leg and
    gait-wide fields (see :meth:`GaitScheduler.term_fields`)."""
    leg = [
        Field("swing", "", "1 while the leg swings", "int"),
        Field("mode_time_s", "s", "time since the leg's last lift-off or touchdown"),
        Field("steps", "", "touchdowns so far", "int"),
        Field("target", "m", "touchdown target of the swing, world", count=3),
        Field("force_cmd", "N", "ground force the balance QP asks of the foot, world", count=3),
    ]
    return [
        *per_leg("legs", legs, [*leg, *sched_leg]),
        Field(
            "wrench_cmd",
            "N, N m",
            "body wrench asked of the stance feet: force, then torque about the CoM, world",
            count=6,
        ),
        Field(
            "surface_vel", "m/s", "low-passed velocity of the ground under the stance feet", count=3
        ),
        Field("qp_iterations", "", "balance QP iterations this tick", "int"),
        Field("qp_solved", "", "1 if the balance QP solved this tick", "int"),
        Field("qp_failures", "", "balance QP failures so far", "int"),
        Field(
            "sway_m",
            "m",
            "shift of the body's position aim that puts the CoM inside the support the next "
            "lift-off leaves, world x, y",
            count=2,
        ),
        *prefixed("gait", sched_gait),
    ]


class Controller:
    """Torques for ``robot`` from its state and a velocity command.

    Call :meth:`step` at ``rate_hz`` (the simulator or the robot holds the torques between
    ticks); it returns the ``(nj,)`` joint torques (N m, actuated joints in Pinocchio's
    velocity order). A logger declares the internals it records with :meth:`term_fields`,
    binds them with :meth:`bind_terms` and reads them after each step with :meth:`write_terms`.
    """

    def __init__(
        self,
        robot: RobotModel,
        params: ControllerParams | None = None,
        scheduler: GaitScheduler | None = None,
        rate_hz: float = 500.0,
    ) -> None:
        self.robot = robot
        p = params or ControllerParams()
        # Resolved once: every user of the swing time below reads it from self.p.
        self.p = dataclasses.replace(p, swing_time_s=swing_time_for(p, robot.hip_height_m))
        sched, stance_time = make_scheduler(robot, self.p)
        self.scheduler = scheduler or sched
        # Layer 4's plants, where the scheduler has that rule (looked up once, not per tick).
        self._plants = getattr(self.scheduler, "plants", None)
        self.stance_time_s = stance_time
        # What the user should know about these parameters on this robot (the runner prints it).
        self.notes: list[str] = list(getattr(self.scheduler, "notes", []))
        self.kin = Kinematics(robot)
        n_legs = len(robot.legs)
        hips = np.array([leg.hip_base for leg in robot.legs])
        # Limits in actuated-joint order (leg order, hip to foot).
        order = np.argsort(np.concatenate(self.kin.leg_cols))
        self.tau_lo = np.concatenate([leg.torque_lower for leg in robot.legs])[order]
        self.tau_hi = np.concatenate([leg.torque_upper for leg in robot.legs])[order]
        self.qp = ForceQP(
            robot.mass_kg,
            robot.mu,
            self.p.balance,
            float(np.ptp(hips[:, 0])) / 2 or 0.2,
            self.kin.leg_cols,
            0.5 * (self.tau_hi - self.tau_lo),
        )
        self.legs = [LegStatus() for _ in range(n_legs)]
        self._arrays = LegArrays.of(self.legs)  # kept in step with self.legs by step()
        self._arrays.bind(self.legs)
        self.dt = 1.0 / rate_hz
        self.step_height = self.p.step_height_m or 0.25 * robot.hip_height_m
        self.kp_swing = self.p.swing_kp_per_kg * robot.mass_kg
        leg_mass = [self._leg_mass(leg.joint_names) for leg in robot.legs]
        self.kd_swing = np.array(
            [2 * self.p.swing_damping_ratio * np.sqrt(self.kp_swing * m) for m in leg_mass]
        )
        self.base_height = float(robot.q_standing[2])
        frac = self.p.balance.support_margin_frac
        self.support_margin_m = None if frac is None else frac * robot.stance_half_width_m
        self.sway = np.zeros(2)
        # A scheduler whose next support never has three feet never sways (a trot): its
        # next_support is not asked for (with the swing-time change of the same commit, a
        # clocked-trot tick went from 182 to 164 us).
        largest = getattr(self.scheduler, "largest_next_support", None)
        self._sways = self.support_margin_m is not None and (largest is None or largest >= 3)
        self._pitch_int = np.zeros(1)  # integral of the pitch error, rad s
        self.Ig = self._centroidal_inertia()
        self.surface_vel = np.zeros(3)
        self.alpha_surface = 1 - np.exp(-2 * np.pi * self.p.surface_filter_hz * self.dt)
        self.surface_settle_s = self.p.surface_settle_swings * self.p.swing_time_s
        self.tau = np.zeros(len(self.kin.act_v))
        self._ref_xy: FloatArray | None = None
        self._leg_names = robot.leg_names
        self._ref_yaw = 0.0
        self._wrench = np.zeros(6)
        self._forces = np.zeros((n_legs, 3))
        self._t = 0.0
        self._swing_scale: FloatArray | None = getattr(self.scheduler, "swing_scale", None)
        self._no_swing_forces = np.zeros((n_legs, 3))
        self._F_swing = np.zeros((n_legs, 3))  # the swing feet's forces, this tick's
        self._ones = np.ones(n_legs)  # the swing scale without a scheduler's own
        self._ending = np.zeros(n_legs, dtype=bool)  # legs whose mode changes this tick
        self._touchdown_targets = getattr(self.scheduler, "touchdown_targets", None)
        g = self.p.balance
        # The body wrench's gains, in _pd_wrench's order (WRENCH_GAINS).
        gains = {
            "kp_xy": g.kp_xy,
            "kd_xy": g.kd_xy,
            "lateral": float(g.kp_lateral is not None or g.kd_lateral is not None),
            "kp_lat": g.kp_xy if g.kp_lateral is None else g.kp_lateral,
            "kd_lat": g.kd_xy if g.kd_lateral is None else g.kd_lateral,
            "kp_h": g.kp_height,
            "kd_h": g.kd_height,
            "kp_att": g.kp_att,
            "kd_att": g.kd_att,
            "kp_att_pushed": g.kp_att if g.kp_att_pushed is None else g.kp_att_pushed,
            "kd_att_pushed": g.kd_att if g.kd_att_pushed is None else g.kd_att_pushed,
            "friction_force": self.qp.friction_force,
            "mass": robot.mass_kg,
            "ki_pitch": g.ki_pitch,
        }
        self._wrench_gains = np.array([gains[k] for k in WRENCH_GAINS])
        self._max_xy_error_m = g.max_xy_error_m
        self._v_cmd = np.zeros(3)  # the command in the world, this tick
        # What the scheduler sees, one object whose state and command step() renews each tick.
        self._ctx = GaitContext(
            RobotState(0.0, *(np.zeros(0) for _ in range(6)), np.zeros(0, bool)),
            self.kin,
            Command(),
            self.legs,
            self._v_cmd,
            self.surface_vel,
            self.p.swing_time_s,
            self.stance_time_s,
            robot.hip_height_m,
            self._arrays,
        )
        for name, kernel in (
            ("_k_surface_and_landings", _surface_and_landings),
            ("_k_pd_wrench", _pd_wrench),
            ("_k_joint_torques", _joint_torques),
            ("_k_write_terms", _write_terms),
            ("_k_swing_forces", swing_forces),
        ):
            setattr(self, name, entry_on_first_call(self, name, kernel))

    def _leg_mass(self, joints: tuple[str, ...]) -> float:
        m = self.robot.model
        return float(sum(m.inertias[m.getJointId(j)].mass for j in joints[1:])) or 0.1

    def _centroidal_inertia(self) -> FloatArray:
        import pinocchio as pin

        data = self.robot.model.createData()
        pin.ccrba(self.robot.model, data, self.robot.q_standing, np.zeros(self.robot.model.nv))
        return np.array(data.Ig.inertia)

    def reset(self, s: RobotState) -> None:
        """Start from state ``s`` with every foot in stance."""
        self.kin.update(s)
        for k, st in enumerate(self.legs):
            st.mode, st.since_s, st.steps, st.landed = STANCE, s.t_s, 0, True
            st.liftoff_pos[:] = self.kin.foot_pos[k]
            st.target[:] = self.kin.foot_pos[k]
            self._arrays.put(k, st)
        self._ref_xy = s.base_pos[:2].copy()
        self._ref_yaw = yaw_of(self.kin.R)

    def sync_legs(self) -> None:
        """Take :attr:`legs` as they are now: what :meth:`step` and the scheduler's kernels
        read is kept as arrays, current as long as only :meth:`step` changes the legs; call
        this after changing a leg's status from outside (a test setting up a swing)."""
        a = self._arrays
        for k, st in enumerate(self.legs):
            a.put(k, st)
            a.liftoff_pos[k], a.target[k] = st.liftoff_pos, st.target
        a.bind(self.legs)

    def step(self, s: RobotState, cmd: Command) -> FloatArray:
        """The joint torques for this tick (see the class docstring); :meth:`write_terms`
        then gives this tick's internals for a log."""
        if self._ref_xy is None:
            self.reset(s)
        kin = self.kin
        kin.update(s)
        t = s.t_s
        yaw = math.atan2(kin.R_list[1][0], kin.R_list[0][0])
        cy, sy = math.cos(yaw), math.sin(yaw)
        v_cmd = self._v_cmd
        v_cmd[0] = cy * cmd.vx_mps - sy * cmd.vy_mps
        v_cmd[1] = sy * cmd.vx_mps + cy * cmd.vy_mps

        # Velocity of the surface under the stance feet (leg kinematics only), low-passed.
        # Only feet that have carried the body for a while: a foot that has just landed still
        # slides with the body it catches (go1 pushed sideways at 1.5 m/s: the estimate rose
        # to 0.56 m/s after a catching step, hid 40 % of the push from the capture point and
        # held the next step back by 50 ms).
        arrays = self._arrays
        T = self.p.swing_time_s
        scale = self._swing_scale if self._swing_scale is not None else self._ones
        contact = s.foot_contact
        ending = self._k_surface_and_landings(
            t, self.surface_settle_s, self.alpha_surface, kin.foot_vel, contact, T, scale,
            self.p.early_contact_phase, arrays.stance, arrays.since_s, arrays.landed,
            self.surface_vel, self._ending,
        )  # fmt: skip
        ctx = self._ctx
        ctx.state, ctx.cmd = s, cmd
        if ending:  # a swing ends (early contact, or late and reaching down), a foot lands
            for k in np.flatnonzero(self._ending).tolist():
                st = self.legs[k]
                if st.mode == SWING:
                    st.mode, st.since_s, st.steps = STANCE, t, st.steps + 1
                    st.landed = bool(contact[k])
                else:
                    st.landed = True
                arrays.put(k, st)
        for k in self.scheduler.liftoffs(ctx):
            st = self.legs[k]
            if st.mode == STANCE:
                st.mode, st.since_s = SWING, t
                st.liftoff_pos[:] = kin.foot_pos[k]
                st.plant = False
                arrays.put(k, st)
        plants = self._plants
        if plants is not None:
            for k in plants(ctx):
                st = self.legs[k]
                if st.mode == SWING and not st.plant:
                    # Plant now: straight down from where the foot is (swing's reaching phase).
                    st.plant = True
                    st.since_s = min(st.since_s, t - self._swing_time(k, T))
                    x, y, _ = kin.foot_pos[k].tolist()
                    st.target[:] = (x, y, st.liftoff_pos[2])
                    arrays.put(k, st)

        stance_mask = tuple(arrays.stance.tolist())
        if self._sways:
            self._update_sway(ctx)
        F_swing = self._swing_forces(ctx, T)
        swing = arrays.swing  # no mode changes from here on this tick
        wrench = self._body_wrench(s, v_cmd, cmd, stance_mask, F_swing)
        gravity = kin.gravity
        if any(stance_mask):
            forces = self.qp.solve(
                wrench,
                kin.foot_rel_com,
                kin.J_act,
                gravity,
                self.tau_lo,
                self.tau_hi,
                stance_mask,
            )
        else:
            forces = np.zeros((len(self.legs), 3))
        tau = self.tau = np.empty(len(gravity))
        self._k_joint_torques(
            gravity, forces, F_swing, swing, kin.J_act, self.tau_lo, self.tau_hi, tau
        )
        self._wrench, self._forces, self._t = wrench, forces, t
        return tau

    def _swing_time(self, k: int, T: float) -> float:
        """Leg ``k``'s current swing time, s: ``T``, or the scheduler's share of it
        (``swing_scale``: the utility scheduler's capture steps are quicker)."""
        scale = self._swing_scale
        return T if scale is None else T * float(scale[k])

    def _swing_forces(self, ctx: GaitContext, T: float) -> FloatArray:
        """``(n_legs, 3)`` each swing leg's Cartesian PD force on its foot (N, world) toward
        its reference on the way to its touchdown target (re-planned here, every tick); zero
        on stance legs."""
        kin = self.kin
        arrays = self._arrays
        swing = arrays.swing
        out = self._F_swing  # the tick's own: no one keeps it past the tick
        if True not in swing.tolist():  # (a sixth of swing.any()'s cost)
            out.fill(0.0)
            return out
        batch = self._touchdown_targets
        if batch is not None:
            batch(ctx, arrays.target)
        else:
            for k, st in enumerate(self.legs):
                if st.mode != STANCE and not st.plant:
                    st.target[:] = self.scheduler.touchdown_target(ctx, k)
        scale = self._swing_scale if self._swing_scale is not None else self._ones
        self._k_swing_forces(
            swing, arrays.liftoff_pos, arrays.target, arrays.since_s, ctx.state.t_s, T, scale,
            self.step_height, self.kp_swing, self.kd_swing, kin.foot_pos, kin.foot_vel, out,
        )  # fmt: skip
        return out

    def _update_sway(self, ctx: GaitContext) -> None:
        """Sway ahead of the next lift-off (:mod:`fistool.control.support`): aim the CoM a
        margin inside the support that lift will leave, its swinging feet at their touchdown
        targets; none if that support is two feet or fewer (a trot's diagonal) or no lift-off
        is expected. The aim is held while fewer feet are down than that support has (a
        diagonal pair cannot move the CoM sideways without rolling the body)."""
        nxt = self.scheduler.next_support(ctx)
        if nxt is None or self._ref_xy is None:
            self.sway[:] = 0.0
            return
        n_next = nxt.tolist().count(True)
        if self._arrays.stance_landed.tolist().count(True) < n_next:
            return  # fewer feet down than that support: they cannot move the CoM; hold
        if n_next < 3:
            self.sway.fill(0.0)
            return
        feet = self.kin.foot_pos.copy()
        for k, st in enumerate(self.legs):
            if st.mode == SWING:
                feet[k, :2] = st.target[:2]
        # Where the position reference puts the CoM, and the shift that takes it inside.
        aim = self.kin.com.copy()
        aim[:2] += self._ref_xy - ctx.state.base_pos[:2]
        self.sway[:] = support_sway(nxt, feet, aim, self.support_margin_m)

    def _body_wrench(
        self,
        s: RobotState,
        v_cmd: FloatArray,
        cmd: Command,
        stance: tuple[bool, ...],
        F_swing: FloatArray | None = None,
    ) -> FloatArray:
        """The body wrench the stance feet are asked for (``(6,)``, N and N m, world), and
        with ``F_swing`` (``(n_legs, 3)`` the swing legs' foot forces, N, world) the moments
        those legs take from the body (``swing_reaction``)."""
        kin = self.kin
        ref = self._ref_xy
        assert ref is not None
        # The position reference, clipped to the error limit, in Python: its norm is libm's
        # pow(x, 0.5), which compiled code turns into sqrt (different in the last bit).
        dt = self.dt
        vcx, vcy, _ = v_cmd.tolist()
        px, py, _ = s.base_pos.tolist()
        rx, ry = ref.tolist()
        rx, ry = rx + vcx * dt, ry + vcy * dt
        ex, ey = rx - px, ry - py
        n = (ex * ex + ey * ey) ** 0.5
        max_error = self._max_xy_error_m
        if n > max_error:  # pushed away: the reference follows
            f = max_error / n
            ex, ey = ex * f, ey * f
            rx, ry = px + ex, py + ey
        ref[0], ref[1] = rx, ry
        if self.support_margin_m is not None:
            sx, sy = self.sway.tolist()
            ex, ey = ex + sx, ey + sy
        wrench = np.empty(6)
        self._ref_yaw = self._k_pd_wrench(
            ex, ey, self._ref_yaw, s.base_pos, s.base_lin_vel, s.base_ang_vel, v_cmd,
            cmd.yaw_rate_rps, kin.R, kin.foot_pos, self._arrays.stance, dt, self.base_height,
            self._wrench_gains, self._pitch_int, self.Ig, wrench,
            # What the swing legs take from the body, the stance feet must give as well: a leg
            # driven by force F at its foot takes the moment (foot - CoM) x F, mostly its hip
            # torque's reaction, a pitch. Without it the body met each swing's pitch only once
            # it had pitched. Only the moment: the force itself is a few per cent of the
            # weight in walking, and in a recovery step it is mostly a foot pressing on the
            # ground or joints at their limits, not momentum (with it anymal_c's clocked trot
            # survived 19 of 24 pushes of 2 N s/kg, against 22 with the moment alone).
            self.p.swing_reaction and F_swing is not None,
            self._no_swing_forces if F_swing is None else F_swing, self._arrays.swing, kin.com,
        )  # fmt: skip
        return wrench

    def term_fields(self) -> list[Field]:
        """The internals :meth:`write_terms` logs each tick (names relative to its prefix)."""
        return term_fields(self._leg_names, *self.scheduler.term_fields())

    def bind_terms(self, layout: RecordLayout, prefix: str) -> None:
        """Where :meth:`write_terms` writes in records of ``layout`` (fields under ``prefix``)."""
        c = layout.cols
        per_leg_cols = [
            np.concatenate(
                [
                    c(f"{prefix}.legs.{name}.{f}")
                    for f in ("swing", "mode_time_s", "steps", "target", "force_cmd")
                ]
            )
            for name in self._leg_names
        ]
        self._c_legs = np.concatenate(per_leg_cols)
        self._c_body = np.concatenate(
            [
                c(f"{prefix}.{f}")
                for f in (
                    "wrench_cmd",
                    "surface_vel",
                    "qp_iterations",
                    "qp_solved",
                    "qp_failures",
                    "sway_m",
                )  # fmt: skip
            ]
        )
        self.scheduler.bind_terms(layout, f"{prefix}.legs", f"{prefix}.gait")

    def write_terms(self, v: FloatArray) -> None:
        """This tick's internals into record ``v`` (after :meth:`step`, :meth:`bind_terms`)."""
        a, qp = self._arrays, self.qp
        self._k_write_terms(
            v, self._c_legs, self._c_body, a.swing, a.since_s, self._t, a.steps, a.target,
            self._forces, self._wrench, self.surface_vel, qp.last_iterations, qp.solved,
            qp.failures, self.sway,
        )  # fmt: skip
        self.scheduler.write_terms(v)
