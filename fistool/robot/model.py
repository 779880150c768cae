"""A legged robot as fistool sees it: a Pinocchio model with a free-flyer base and its legs.

Frames: the base frame is the free-flyer's (x forward, y left, z up); with the base level at the
origin it is also the world frame. Leg names follow one convention across fistool: ``LF, RF, LH,
RH`` for quadrupeds (left/right, front/hind), else ``L1, L2, ...`` / ``R1, ...`` front to back.
"""

from __future__ import annotations

import hashlib
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fistool.errors import RobotModelError
from fistool.robot.leg import Leg, readonly
from fistool.robot.override import RobotOverride, bundled_override
from fistool.robot.registry import BUNDLED, bundled_names, bundled_paths
from fistool.robot.urdf import joints_without_effort, quiet_stderr, read_urdf, with_default_limits

FloatArray = NDArray[np.float64]
FOOT_PATTERN = re.compile(r"(foot|toe|_ee$|tip)", re.IGNORECASE)
DEFAULT_MU = 0.6


@dataclass(frozen=True)
class RobotModel:
    """A loaded robot.

    Attributes:
        name: bundled name, or the URDF's file stem.
        source: path of the URDF.
        model: Pinocchio model with a free-flyer root joint.
        legs: the legs, in fistool's order (LF, RF, LH, RH for quadrupeds).
        mass_kg: total mass.
        hip_height_m: nominal height of the hips above the ground.
        mu: friction coefficient used by default.
        q_standing: ``(nq,)`` standing configuration at the nominal hip height.
        fingerprint: hash of the URDF text and the override, stored with table files.
        urdf_text: the URDF the model was built from (a xacro file's expansion).
        notes: what looks wrong in the description without being an error (placeholder
            efforts), for the user to check.
    """

    name: str
    source: str
    model: pin.Model = field(repr=False)
    legs: tuple[Leg, ...]
    mass_kg: float
    hip_height_m: float
    mu: float
    q_standing: FloatArray = field(repr=False)
    fingerprint: str
    urdf_text: str = field(default="", repr=False)
    notes: tuple[str, ...] = ()

    def leg(self, name: str) -> Leg:
        """The leg called ``name``."""
        for leg in self.legs:
            if leg.name == name:
                return leg
        raise RobotModelError(
            self.name, f"no leg named {name!r}; legs: {', '.join(l.name for l in self.legs)}"
        )

    @property
    def leg_names(self) -> tuple[str, ...]:
        return tuple(l.name for l in self.legs)

    @property
    def stance_half_width_m(self) -> float:
        """The standing feet's mean lateral distance from the body's centre line, m."""
        return sum(abs(l.hip_base[1] + l.foot_offset_y) for l in self.legs) / len(self.legs)


def _resolve(name_or_path: str | Path) -> tuple[str, Path, Path | None, RobotOverride]:
    s = str(name_or_path)
    if s in BUNDLED:
        urdf, srdf = bundled_paths(s)
        return s, urdf, srdf, bundled_override(s)
    p = Path(s)
    if p.suffix.lower() not in (".urdf", ".xml", ".xacro") and not p.exists():
        raise RobotModelError(
            s, f"unknown robot; bundled: {', '.join(bundled_names())}, or give a path to a URDF"
        )
    stem = p.name[: -len(".xacro")] if p.name.lower().endswith(".xacro") else p.name
    stem = stem[: -len(".urdf")] if stem.lower().endswith(".urdf") else Path(stem).stem
    srdf = next((c for c in (p.parent / f"{stem}.srdf",) if c.exists()), None)
    return stem, p, srdf, RobotOverride()


def _srdf_feet(srdf: Path | None, model: pin.Model) -> list[str]:
    if srdf is None:
        return []

    try:
        root = ET.parse(srdf).getroot()
    except (ET.ParseError, OSError):
        return []
    feet = []
    for ee in root.iter("end_effector"):
        link, group = ee.get("parent_link", ""), ee.get("group", "")
        if ("leg" in group.lower() or FOOT_PATTERN.search(ee.get("name", ""))) and model.existFrame(
            link
        ):
            feet.append(link)
    return feet


_FOOT_SPEC = re.compile(r"\s*([^,:\s]+)\s*(?::\s*([^,]+),\s*([^,]+),\s*([^,]+))?\s*(?:,|$)")


def split_feet(text: str, source: str) -> tuple[str, ...]:
    """``"A,B:0,0,-0.02,C"`` as ``("A", "B:0,0,-0.02", "C")``: a foot is a frame or a link,
    optionally with an offset ``x,y,z`` in that link's frame, m."""
    out, pos = [], 0
    for m in _FOOT_SPEC.finditer(text):
        if m.start() != pos or not m.group(0).strip():
            break
        pos = m.end()
        xyz = ",".join(g.strip() for g in m.groups()[1:]) if m.group(2) else ""
        out.append(m.group(1) + (f":{xyz}" if xyz else ""))
    if pos != len(text) or not out:
        raise RobotModelError(
            source, f"feet {text!r}: expected FRAME or LINK:x,y,z, comma separated"
        )
    return tuple(out)


def _foot_frame(model: pin.Model, spec: str, src: str) -> str:
    """The frame name for a foot given as ``FRAME`` or ``LINK[:x,y,z]``, adding an operational
    frame to ``model`` for a link with an offset (or a link that is only a body)."""
    name, _, offset = spec.partition(":")
    if not offset and model.existFrame(name):
        return name
    if not model.existFrame(name, pin.FrameType.BODY):
        raise RobotModelError(src, f"foot frame {name!r} is not in the model")
    try:
        xyz = np.array([float(v) for v in offset.split(",")]) if offset else np.zeros(3)
    except ValueError:
        xyz = np.full(3, np.nan)
    if xyz.shape != (3,) or not np.isfinite(xyz).all():
        raise RobotModelError(src, f"foot {spec!r}: expected LINK:x,y,z with three numbers, m")
    return _add_foot_frame(model, name, xyz)


def _add_foot_frame(model: pin.Model, link: str, xyz: FloatArray) -> str:
    """An operational frame at ``xyz`` (m, in ``link``'s frame) named ``<link>_contact``."""
    body = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
    fname = f"{link}_contact"
    if not model.existFrame(fname):
        place = body.placement * pin.SE3(np.eye(3), np.asarray(xyz, dtype=float))
        model.addFrame(
            pin.Frame(
                fname,
                body.parentJoint,
                model.getFrameId(link, pin.FrameType.BODY),
                place,
                pin.FrameType.OP_FRAME,
            )
        )
    return fname


def _sphere_feet(model: pin.Model, text: str) -> list[str]:
    """Feet of a URDF whose feet exist only as collision spheres on the distal links: a frame
    at each sphere's lowest point with the legs at the neutral posture (joints clipped to
    their limits), where a standing foot touches the ground."""
    root = ET.fromstring(text)
    leaf_joints = set(range(2, model.njoints)) - set(model.parents)
    q = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    q[:7] = [0, 0, 0, 0, 0, 0, 1]
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    feet = []
    for link in root.iter("link"):
        name = link.get("name", "")
        if not model.existFrame(name, pin.FrameType.BODY):
            continue
        fid = model.getFrameId(name, pin.FrameType.BODY)
        if model.frames[fid].parentJoint not in leaf_joints:
            continue
        spheres = [
            (c, g) for c in link.iter("collision") if (g := c.find("geometry/sphere")) is not None
        ]
        if len(spheres) != 1:
            continue
        col, sphere = spheres[0]
        org = col.find("origin")
        xyz = np.array(
            [float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()]
        )
        r = float(sphere.get("radius", "0"))
        down = data.oMf[fid].rotation.T @ np.array([0.0, 0.0, -1.0])  # world down, link frame
        feet.append(_add_foot_frame(model, name, xyz + r * down))
    return feet


def _leaf_feet(model: pin.Model) -> list[str]:
    parents = {f.parentFrame for f in model.frames}
    by_joint: dict[int, str] = {}
    for i, f in enumerate(model.frames):
        if i in parents or not FOOT_PATTERN.search(f.name) or f.parentJoint <= 1:
            continue
        by_joint.setdefault(f.parentJoint, f.name)
    return list(by_joint.values())


def _chain(model: pin.Model, foot: str) -> list[int]:
    j = model.frames[model.getFrameId(foot)].parentJoint
    chain = []
    while j > 1:  # joint 1 is the free flyer
        if model.joints[j].nv > 0:
            chain.append(j)
        j = model.parents[j]
    return chain[::-1]


def _name_legs(hips: FloatArray) -> list[str]:
    """Names from hip positions in the base frame: side by y, front/hind (or rank) by x."""
    rel = hips - hips.mean(axis=0)
    side = np.where(rel[:, 1] >= 0, "L", "R")
    if len(hips) == 4 and sorted(side) == ["L", "L", "R", "R"]:
        names = []
        for k in range(4):
            same = [i for i in range(4) if side[i] == side[k]]
            front = rel[k, 0] >= max(rel[i, 0] for i in same)
            names.append(f"{side[k]}{'F' if front else 'H'}")
        return names
    if len(hips) == 2 and sorted(side) == ["L", "R"]:
        return list(side)
    names = [""] * len(hips)
    for s in ("L", "R"):
        idx = sorted((i for i in range(len(hips)) if side[i] == s), key=lambda i: -rel[i, 0])
        for rank, i in enumerate(idx, start=1):
            names[i] = f"{s}{rank}"
    return names


def _neighbours(names: list[str], hips: FloatArray) -> list[tuple[str, ...]]:
    """Lateral partner in the same row, and the adjacent legs on the same side."""
    rows: dict[str, list[int]] = {"L": [], "R": []}
    for i, n in enumerate(names):
        rows[n[0]].append(i)
    for s in rows:
        rows[s].sort(key=lambda i: -hips[i, 0])
    out = []
    for i, n in enumerate(names):
        side, other = n[0], "R" if n[0] == "L" else "L"
        r = rows[side].index(i)
        nb = [rows[side][k] for k in (r - 1, r + 1) if 0 <= k < len(rows[side])]
        if r < len(rows[other]):
            nb.append(rows[other][r])
        out.append(tuple(sorted((names[k] for k in nb), key=names.index)))
    return out


def _order(names: list[str]) -> list[int]:
    rank = {"LF": 0, "RF": 1, "LH": 2, "RH": 3, "L": 0, "R": 1}
    return sorted(range(len(names)), key=lambda i: (rank.get(names[i], 10), names[i]))


MAX_EFFORT_NM = 1e6  # N m (or N): beyond any actuator; larger values are placeholders that
# overflow the force sets (1e308 gave a leg with a zero FIS)


def check_model_physics(model: pin.Model, src: str) -> None:
    """Refuse what no physical robot has, naming the link or joint: non-finite or negative
    masses and inertias, non-finite placements, inverted or non-finite limits, huge efforts.

    Raises:
        RobotModelError: the first such value, with the fix.
    """
    for j in range(1, model.njoints):
        name = model.names[j]
        Y = model.inertias[j]
        if not np.isfinite(Y.mass) or Y.mass < 0:
            raise RobotModelError(
                src,
                f"the links moved by joint {name!r} have mass {float(Y.mass)!r} kg; "
                "give each <mass> a value >= 0",
            )
        if not (np.isfinite(Y.lever).all() and np.isfinite(Y.inertia).all()):
            raise RobotModelError(
                src,
                f"the links moved by joint {name!r} have a non-finite inertia or centre of mass",
            )
        if not np.isfinite(model.jointPlacements[j].homogeneous).all():
            raise RobotModelError(src, f"joint {name!r} has a non-finite <origin>")
    total = float(pin.computeTotalMass(model))
    if not 0 < total < 1e5:
        raise RobotModelError(
            src, f"total mass {total:g} kg is not a robot's; check the links' <mass> values"
        )
    lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    eff = np.asarray(model.effortLimit)
    for j in range(2, model.njoints):  # 1 is the free-flyer base
        jm = model.joints[j]
        name = model.names[j]
        for k in range(jm.idx_q, jm.idx_q + jm.nq):
            if np.isnan(lo[k]) or np.isnan(hi[k]) or lo[k] > hi[k]:
                raise RobotModelError(
                    src,
                    f"joint {name!r}: lower limit {float(lo[k])!r} > upper limit {float(hi[k])!r}; swap them in "
                    "the URDF or give [joint_limits_rad] in an override",
                )
        for k in range(jm.idx_v, jm.idx_v + jm.nv):
            if not np.isfinite(eff[k]) or eff[k] > MAX_EFFORT_NM:
                raise RobotModelError(
                    src,
                    f"joint {name!r}: effort limit {float(eff[k]):g} is not a real torque limit; give the "
                    f"actuator's (override: [torque_limits_Nm] {name} = 20.0)",
                )


def load_robot(
    name_or_path: str | Path,
    *,
    feet: tuple[str, ...] | list[str] | None = None,
    override: RobotOverride | None = None,
    hip_height_m: float | None = None,
) -> RobotModel:
    """Load a bundled robot by name, or any URDF by path, with a free-flyer base.

    Args:
        name_or_path: a name from :func:`bundled_names` or a path to a URDF file.
        feet: foot frame names, when they cannot be discovered (SRDF, then leaf frames named
            like feet).
        override: values that replace what the URDF says (torque and joint limits, feet, ...).
        hip_height_m: nominal hip height; default: from the override, else the SRDF's
            ``standing`` posture, else 80 % of the shortest leg's reach.

    Raises:
        RobotModelError: unknown name, not a URDF, no detectable feet, missing effort limits, or a
            hip height the legs cannot reach.
    """
    from fistool.robot.ik import leg_reach, max_hip_height, solve_leg_ik

    name, urdf, srdf, ov = _resolve(name_or_path)
    if override is not None:
        ov = ov.merged(override)
    src = str(urdf)
    text = read_urdf(urdf)
    try:
        with quiet_stderr():
            model = pin.buildModelFromXML(with_default_limits(text), pin.JointModelFreeFlyer())
    except (ValueError, RuntimeError) as err:
        raise RobotModelError(src, f"Pinocchio cannot build a model from it: {err}") from err

    check_model_physics(model, src)
    given = list(feet or ov.feet or [])
    feet_list = (
        [_foot_frame(model, f, src) for f in given]
        or _srdf_feet(srdf, model)
        or _leaf_feet(model)
        or _sphere_feet(model, text)
    )
    if not feet_list:
        raise RobotModelError(
            src,
            "no detectable feet (no SRDF end effectors, no leaf frame named like foot/toe, no "
            "collision sphere on a distal link); name them with --feet FRAME,... or "
            "--feet LINK:x,y,z,... (the contact point in the link's frame, m)",
        )
    chains = [_chain(model, f) for f in feet_list]
    for f, c in zip(feet_list, chains, strict=True):
        if not c:
            raise RobotModelError(src, f"foot frame {f!r} is attached to the base: no leg joints")
    if len({tuple(c) for c in chains}) < len(chains):
        raise RobotModelError(src, "two foot frames share one joint chain; give one frame per leg")

    q = pin.neutral(model)
    ref_name = "standing"
    if srdf is not None:
        try:
            with quiet_stderr():
                pin.loadReferenceConfigurations(model, str(srdf), False)
            refs = _reference_configurations(model)
            if ref_name in refs:
                q = refs[ref_name].copy()
        except (RuntimeError, ValueError):
            pass
    q[:7] = [0, 0, 0, 0, 0, 0, 1]

    # Torque and joint limits, after the override.
    missing = set(joints_without_effort(text)) - set(ov.torque_limits_Nm)
    tau_hi = np.array(model.effortLimit, dtype=float)
    tau_lo = -tau_hi
    q_lo = np.array(model.lowerPositionLimit, dtype=float)
    q_hi = np.array(model.upperPositionLimit, dtype=float)
    for jname, (lo, hi) in ov.torque_limits_Nm.items():
        if not model.existJointName(jname):
            raise RobotModelError(src, f"override torque_limits_Nm names unknown joint {jname!r}")
        v = model.joints[model.getJointId(jname)].idx_v
        tau_lo[v], tau_hi[v] = lo, hi
    for jname, (lo, hi) in ov.joint_limits_rad.items():
        if not model.existJointName(jname):
            raise RobotModelError(src, f"override joint_limits_rad names unknown joint {jname!r}")
        iq = model.joints[model.getJointId(jname)].idx_q
        q_lo[iq], q_hi[iq] = lo, hi
    leg_joint_names = {model.names[j] for c in chains for j in c}
    missing &= leg_joint_names
    if missing:
        raise RobotModelError(
            src,
            f"joint(s) {', '.join(sorted(missing))} have no or zero effort limit; give them in an "
            "override file ([torque_limits_Nm] JOINT = 20.0) passed with --override (precompute, "
            "run scenario, report) or named by robot_override in a scenario or suite file",
        )

    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    hips = np.array([data.oMi[c[0]].translation for c in chains])
    names = _name_legs(hips)
    nbrs = _neighbours(names, hips)
    legs = []
    for k in _order(names):
        c = chains[k]
        qi = tuple(model.joints[j].idx_q for j in c)
        vi = tuple(model.joints[j].idx_v for j in c)
        foot = data.oMf[model.getFrameId(feet_list[k])].translation
        legs.append(
            Leg(
                name=names[k],
                foot_frame=feet_list[k],
                joint_names=tuple(model.names[j] for j in c),
                q_idx=qi,
                v_idx=vi,
                hip_base=hips[k],
                torque_lower=tau_lo[list(vi)],
                torque_upper=tau_hi[list(vi)],
                q_lower=q_lo[list(qi)],
                q_upper=q_hi[list(qi)],
                q_standing=np.clip(q[list(qi)], q_lo[list(qi)], q_hi[list(qi)]),
                foot_offset_y=float(foot[1] - hips[k][1]),
                neighbours=nbrs[k],
            )
        )

    if hip_height_m is None:
        hip_height_m = ov.hip_height_m
    if hip_height_m is None and ref_name in _reference_configurations(model):
        depth = [
            data.oMi[c[0]].translation[2] - data.oMf[model.getFrameId(f)].translation[2]
            for c, f in zip(chains, feet_list, strict=True)
        ]
        if min(depth) > 0:
            hip_height_m = float(np.mean(depth))
    if hip_height_m is None:
        hip_height_m = 0.8 * min(max_hip_height(model, leg) for leg in legs)
    if not np.isfinite(hip_height_m) or hip_height_m <= 0:
        raise RobotModelError(src, f"hip height {hip_height_m!r} m: expected a positive number")

    # Standing posture: each foot under its hip at the nominal height.
    q_stand = q.copy()
    new_legs = []
    for leg in legs:
        target = np.array([0.0, leg.foot_offset_y, -hip_height_m])
        ql, ok = solve_leg_ik(model, leg, target, leg.q_standing)
        if not ok:
            reach = leg_reach(model, leg)
            raise RobotModelError(
                src,
                f"leg {leg.name} cannot reach a hip height of {hip_height_m:.3f} m within its joint "
                f"limits (reach about {reach:.3f} m); choose a smaller --hip-height",
            )
        q_stand[list(leg.q_idx)] = ql
        new_legs.append(replace(leg, q_standing=ql))
    q_stand[2] = hip_height_m - float(np.mean([leg.hip_base[2] for leg in new_legs]))

    mass = float(pin.computeTotalMass(model))
    notes = _effort_notes(model, new_legs, mass, set(ov.torque_limits_Nm))
    fp = hashlib.sha256(text.encode() + repr(ov).encode() + repr(feet_list).encode()).hexdigest()
    return RobotModel(
        name=name,
        source=src,
        model=model,
        legs=tuple(new_legs),
        mass_kg=mass,
        hip_height_m=float(hip_height_m),
        mu=float(ov.mu if ov.mu is not None else DEFAULT_MU),
        q_standing=readonly(q_stand),
        fingerprint=fp[:16],
        urdf_text=text,
        notes=notes,
    )


PLACEHOLDER_EFFORT_FACTOR = 3.0


def _effort_notes(
    model: pin.Model, legs: list[Leg], mass_kg: float, overridden: set[str]
) -> tuple[str, ...]:
    """A note when a leg's stated efforts look like placeholders.

    The yardstick is the torque that holds the whole robot's weight at the leg's full reach,
    ``m g L``: the bundled robots' strongest leg joints give 0.2-0.55 of it, so an effort above
    :data:`PLACEHOLDER_EFFORT_FACTOR` times it (Solo's URDF states 1000 N m, 145 times) is
    flagged, with the override line to write. Overridden joints are the user's word.
    """
    from fistool.robot.ik import leg_reach

    flagged = []
    for leg in legs:
        ref = mass_kg * 9.81 * leg_reach(model, leg)
        for name, lo, hi in zip(leg.joint_names, leg.torque_lower, leg.torque_upper, strict=True):
            eff = max(abs(float(lo)), abs(float(hi)))
            if name not in overridden and eff > PLACEHOLDER_EFFORT_FACTOR * ref:
                flagged.append((name, eff, ref))
    if not flagged:
        return ()
    name, eff, ref = flagged[0]
    more = f" (and {len(flagged) - 1} more joints)" if len(flagged) > 1 else ""
    return (
        f"joint {name}{more}: effort limit {eff:g} N m is {eff / ref:.0f} times the torque "
        f"that holds the robot's weight at full leg reach ({ref:.1f} N m; real actuators give "
        "0.2-0.6 of it): a placeholder? the force sets grow with it. Give the actuator's limit "
        f"in an override: [torque_limits_Nm] {name} = ...",
    )


def _reference_configurations(model: pin.Model) -> dict[str, FloatArray]:
    # Iterating Pinocchio's std::map binding yields (name, q) pairs.
    return {str(e.key()): np.array(e.data(), dtype=float) for e in model.referenceConfigurations}


def restrict_leg_motion(robot: RobotModel, leg_name: str, half_range_rad: float) -> RobotModel:
    """The robot with one leg's range of motion restricted to ``q_standing +- half_range_rad``.

    This is how an "injured" leg is modelled: the FIS sweep of that leg shrinks with its joint
    limits, and the simulator uses the same limits.
    """
    if half_range_rad <= 0:
        raise RobotModelError(robot.name, f"injury half range {half_range_rad} rad: expected > 0")
    leg = robot.leg(leg_name)
    lo = np.maximum(leg.q_lower, leg.q_standing - half_range_rad)
    hi = np.minimum(leg.q_upper, leg.q_standing + half_range_rad)
    new = replace(leg, q_lower=lo, q_upper=hi)
    legs = tuple(new if l.name == leg_name else l for l in robot.legs)
    fp = hashlib.sha256(f"{robot.fingerprint}:{leg_name}:{half_range_rad}".encode()).hexdigest()
    return replace(robot, legs=legs, fingerprint=fp[:16])
