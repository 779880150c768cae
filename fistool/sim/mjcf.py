"""The MuJoCo model of a robot, built from the same Pinocchio model the planner uses.

One MuJoCo body per Pinocchio joint, placed by Pinocchio's joint placements and given
Pinocchio's inertias (fixed links already merged), so mass, centre of mass and foot Jacobians
agree between planner and simulator by construction; the tests hold them to 1e-6. Inertia
tensors MuJoCo would reject (not positive definite, or breaking the triangle inequality, as
several vendor URDFs ship) are repaired by one general rule: principal moments raised to the
smallest valid values, never per robot. Torque actuators act at the (override-aware) effort
limits; joint limits are the leg's (so an injured leg's restricted range holds in both).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fistool.errors import SimulationError
from fistool.robot.collision import RobotCollisions, binary_stl, mesh_vertices, robot_collisions
from fistool.robot.model import RobotModel
from fistool.sim.params import SimParams, joint_armature, joint_damping

FloatArray = NDArray[np.float64]
ROBOT_CONTYPE = 2  # robot geoms collide with the world (conaffinity 1) but not with each other
WORLD_CONTYPE = 1
INERTIA_FLOOR = 1e-7  # kg m^2: smallest principal moment kept


@dataclass
class RobotSpec:
    """A robot placed in an ``MjSpec`` before compilation, and how its parts are named."""

    spec: mujoco.MjSpec
    robot: RobotModel
    collisions: RobotCollisions
    base_body: str
    foot_geoms: dict[str, str]  # leg name -> geom name
    joint_names: list[str]  # actuated joints, in Pinocchio's velocity order
    notes: list[str] = field(default_factory=list)


def _axis(jm: pin.JointModel) -> tuple[mujoco.mjtJoint, FloatArray]:
    short = jm.shortname()
    unit = {"X": [1.0, 0, 0], "Y": [0, 1.0, 0], "Z": [0, 0, 1.0]}
    if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return mujoco.mjtJoint.mjJNT_HINGE, np.array(unit[short[-1]])
    if short in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return mujoco.mjtJoint.mjJNT_SLIDE, np.array(unit[short[-1]])
    if short == "JointModelRevoluteUnaligned":
        return mujoco.mjtJoint.mjJNT_HINGE, np.array(jm.extract().axis)
    if short == "JointModelPrismaticUnaligned":
        return mujoco.mjtJoint.mjJNT_SLIDE, np.array(jm.extract().axis)
    raise SimulationError(
        f"joint type {short} is not supported by the simulator (revolute or prismatic only); "
        "continuous joints can be given limits in the URDF"
    )


def _quat(R: FloatArray) -> FloatArray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def ascii_stl_vertices(path: str | None) -> FloatArray | None:
    """``(3 n, 3)`` triangle vertices of an ASCII STL file, or None for a binary one (or any
    other format), which MuJoCo reads itself."""
    if path is None or not path.lower().endswith(".stl"):
        return None
    with open(path, "rb") as f:
        if binary_stl(f.read()):
            return None
    v = mesh_vertices(path)
    if v is None or len(v) < 3 or len(v) % 3:
        raise SimulationError(f"{path}: an ASCII STL without whole, finite triangles")
    return v


def collision_notes(dropped: tuple[str, ...]) -> list[str]:
    """The run's notes on collision shapes not used as the URDF gives them: one note for all
    absent mesh files (a robot description without its meshes has dozens), one per other."""
    missing = [d for d in dropped if d.endswith(" not found")]
    notes = [f"collision shape: {d}" for d in dropped if not d.endswith(" not found")]
    if missing:
        links = sorted({d.split(":", 1)[0] for d in missing})
        shown = ", ".join(links[:6]) + (f" and {len(links) - 6} more" if len(links) > 6 else "")
        notes.insert(
            0,
            f"{len(missing)} collision mesh file(s) not found, so links {shown} cannot touch "
            "the ground (only the base height then tells a fall); put the meshes where the URDF's paths "
            "point, or give those links primitive <collision> shapes",
        )
    return notes


def valid_inertia(I: FloatArray) -> tuple[FloatArray, bool]:
    """``(3, 3)`` inertia made acceptable to MuJoCo, and whether it had to change.

    Principal moments below :data:`INERTIA_FLOOR` are raised to it; if the largest exceeds the
    sum of the other two, the two smaller ones are raised until the triangle inequality holds
    (the largest moment, the one that matters most, is kept).
    """
    I = 0.5 * (I + I.T)
    w, V = np.linalg.eigh(I)
    w2 = np.maximum(w, INERTIA_FLOOR)
    if w2[0] + w2[1] < w2[2]:
        deficit = w2[2] - w2[0] - w2[1]
        w2[0] += 0.5 * deficit
        w2[1] += 0.5 * deficit
    changed = bool(np.any(np.abs(w2 - w) > 1e-12 * max(1.0, float(np.abs(w).max()))))
    return (V * w2) @ V.T, changed


def robot_spec(
    robot: RobotModel, params: SimParams | None = None, timestep_s: float = 0.001
) -> RobotSpec:
    """An ``MjSpec`` holding ``robot`` (free-floating base at the standing pose) and its options.

    ``timestep_s`` is the physics step; 1-2 ms suits legged robots with stiff contacts.

    Raises:
        SimulationError: a joint type the simulator cannot represent.
    """
    params = params or SimParams()
    model = robot.model
    col = robot_collisions(robot)
    spec = mujoco.MjSpec()
    spec.modelname = robot.name
    spec.compiler.autolimits = True
    spec.compiler.degree = False  # ranges in rad, as everywhere in fistool
    spec.option.timestep = timestep_s
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = params.impratio
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.iterations = params.solver_iterations
    notes = collision_notes(col.dropped)

    leg_of_joint = {}
    limits = {}
    for leg in robot.legs:
        for k, jn in enumerate(leg.joint_names):
            leg_of_joint[jn] = leg
            limits[jn] = (
                leg.q_lower[k],
                leg.q_upper[k],
                leg.torque_lower[k],
                leg.torque_upper[k],
            )

    # Each joint's own inertia at the standing posture, which the derived armature and
    # damping scale with.
    own = np.diag(pin.crba(model, model.createData(), robot.q_standing)).copy()
    bodies: dict[int, mujoco.MjsBody] = {}
    base_name = model.names[1]
    for j in range(1, model.njoints):
        name = model.names[j]
        parent = spec.worldbody if j == 1 else bodies[model.parents[j]]
        place = model.jointPlacements[j]
        if j == 1:
            body = parent.add_body(name=name, pos=robot.q_standing[:3])
            body.add_freejoint(name="root")
        else:
            body = parent.add_body(
                name=name, pos=np.array(place.translation), quat=_quat(place.rotation)
            )
            jtype, axis = _axis(model.joints[j])
            js = body.add_joint(name=name, type=jtype, axis=axis)
            v = model.joints[j].idx_v
            inertia = float(own[v : v + model.joints[j].nv].max())
            armature = params.joint_armature_kgm2
            damping = params.joint_damping_Nms
            js.armature = joint_armature(inertia) if armature is None else armature
            damping = joint_damping(inertia, robot.hip_height_m) if damping is None else damping
            js.damping = [damping, 0.0, 0.0]  # MuJoCo 4: polynomial coefficients
            if name in limits:
                lo, hi, tlo, thi = limits[name]
                js.range = [float(lo), float(hi)]
                js.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                act = spec.add_actuator(name=name, target=name)
                act.trntype = mujoco.mjtTrn.mjTRN_JOINT
                act.ctrlrange = [float(tlo), float(thi)]
                act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            else:
                lo, hi = (
                    model.lowerPositionLimit[model.joints[j].idx_q],
                    model.upperPositionLimit[model.joints[j].idx_q],
                )
                if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
                    js.range = [float(lo), float(hi)]
                notes.append(f"joint {name} belongs to no leg: passive")
        inert = model.inertias[j]
        body.explicitinertial = True
        body.mass = max(float(inert.mass), 0.0)
        body.ipos = np.array(inert.lever)
        I, changed = valid_inertia(np.array(inert.inertia))
        if body.mass <= 0:
            body.mass = 1e-9
            notes.append(f"body {name} has no mass in the URDF; given 1e-9 kg")
        if changed:
            notes.append(f"body {name}: inertia repaired (not positive definite or triangle)")
        body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        bodies[j] = body

    for k, s in enumerate(col.shapes):
        body = bodies[s.joint_id]
        kw = dict(
            name=f"col{k}_{s.link}",
            pos=s.pos,
            quat=_quat(s.rot),
            contype=ROBOT_CONTYPE,
            conaffinity=WORLD_CONTYPE,
            rgba=[0.55, 0.58, 0.62, 1.0],
            group=1,
            solref=[params.contact_timeconst_s, 1.0],
        )
        if s.kind == "box":
            g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=0.5 * np.array(s.size), **kw)
        elif s.kind == "cylinder":
            g = body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[s.size[0], 0.5 * s.size[1], 0], **kw
            )
        elif s.kind == "sphere":
            g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[s.size[0], 0, 0], **kw)
        else:
            mesh_name = f"mesh{k}"
            ascii_stl = ascii_stl_vertices(s.mesh_file)
            if ascii_stl is None:
                spec.add_mesh(name=mesh_name, file=s.mesh_file, scale=np.array(s.size))
            else:  # MuJoCo reads binary STL only: hand it the triangles
                spec.add_mesh(
                    name=mesh_name,
                    uservert=ascii_stl.ravel(),
                    userface=np.arange(len(ascii_stl), dtype=np.int32),
                    scale=np.array(s.size),
                )
            g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, **kw)
        g.mass = 0.0  # inertia comes from Pinocchio, not from geoms
        g.density = 0.0

    foot_geoms = {}
    for leg in robot.legs:
        f = model.frames[model.getFrameId(leg.foot_frame)]
        gname = f"foot_{leg.name}"
        bodies[f.parentJoint].add_geom(
            name=gname,
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[col.foot_radius_m[leg.name], 0, 0],
            pos=col.foot_center[leg.name],
            contype=ROBOT_CONTYPE,
            conaffinity=WORLD_CONTYPE,
            condim=3,
            friction=[robot.mu, 0.005, 0.0001],
            rgba=[0.1, 0.1, 0.1, 1.0],
            mass=0.0,
            density=0.0,
            solref=[params.contact_timeconst_s, 1.0],
        )
        # The foot frame itself (the planner's contact point), for tests and logs.
        bodies[f.parentJoint].add_site(
            name=f"site_{leg.name}", pos=np.array(f.placement.translation)
        )
        foot_geoms[leg.name] = gname

    joint_names = [model.names[j] for j in range(2, model.njoints) if model.names[j] in limits]
    return RobotSpec(spec, robot, col, base_name, foot_geoms, joint_names, notes)


def compile_spec(rs: RobotSpec) -> mujoco.MjModel:
    """Compile, turning MuJoCo's complaints into :class:`SimulationError`."""
    try:
        return rs.spec.compile()
    except ValueError as err:
        raise SimulationError(f"MuJoCo rejects the model of {rs.robot.name}: {err}") from err


@dataclass
class SimIndex:
    """Where the robot's parts sit in a compiled ``MjModel``.

    Attributes:
        qpos_adr, dof_adr: ``(nj,)`` MuJoCo addresses of the actuated joints, in Pinocchio's
            velocity order (the order of the controller's ``q``, ``qd`` and ``tau``).
        actuator_ids: ``(nj,)`` actuator of each of those joints.
        foot_geom_ids: ``(n_legs,)`` contact sphere of each leg, in the robot's leg order.
        foot_body_ids: ``(n_legs,)`` body carrying each contact sphere.
        foot_site_ids: ``(n_legs,)`` site at each foot frame (the planner's contact point).
        base_body_id: the floating base.
        robot_geom_ids: every geom of the robot (for fall detection).
    """

    qpos_adr: NDArray[np.int64]
    dof_adr: NDArray[np.int64]
    actuator_ids: NDArray[np.int64]
    foot_geom_ids: NDArray[np.int64]
    foot_body_ids: NDArray[np.int64]
    foot_site_ids: NDArray[np.int64]
    base_body_id: int
    robot_geom_ids: NDArray[np.int64]


def sim_index(rs: RobotSpec, m: mujoco.MjModel) -> SimIndex:
    """Index maps from the robot's names into the compiled model ``m``."""
    jid = [m.joint(n).id for n in rs.joint_names]
    feet = [m.geom(rs.foot_geoms[leg.name]).id for leg in rs.robot.legs]
    base = m.body(rs.base_body).id
    robot_bodies = {base}
    for b in range(m.nbody):
        r = b
        while r not in (0, base):
            r = m.body_parentid[r]
        if r == base:
            robot_bodies.add(b)
    return SimIndex(
        qpos_adr=np.array([m.jnt_qposadr[j] for j in jid]),
        dof_adr=np.array([m.jnt_dofadr[j] for j in jid]),
        actuator_ids=np.array([m.actuator(n).id for n in rs.joint_names]),
        foot_geom_ids=np.array(feet),
        foot_body_ids=np.array([m.geom_bodyid[g] for g in feet]),
        foot_site_ids=np.array([m.site(f"site_{leg.name}").id for leg in rs.robot.legs]),
        base_body_id=base,
        robot_geom_ids=np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] in robot_bodies]),
    )


def pin_to_qpos(q_pin: FloatArray, robot: RobotModel, idx: SimIndex, nq: int) -> FloatArray:
    """MuJoCo ``qpos`` of a Pinocchio configuration (quaternion xyzw -> wxyz)."""
    qpos = np.zeros(nq)
    qpos[:3] = q_pin[:3]
    qpos[3] = q_pin[6]
    qpos[4:7] = q_pin[3:6]
    qj = actuated_q_indices(robot)
    qpos[idx.qpos_adr] = q_pin[qj]
    return qpos


def actuated_q_indices(robot: RobotModel) -> list[int]:
    """Pinocchio ``q`` indices of the actuated joints, in velocity order."""
    model = robot.model
    out = []
    for j in range(2, model.njoints):
        if any(model.names[j] in leg.joint_names for leg in robot.legs):
            out.append(model.joints[j].idx_q)
    return out
