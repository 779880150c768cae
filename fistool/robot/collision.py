"""Collision shapes of a robot, read from its URDF and attached to Pinocchio's joints.

The simulator builds its geoms from these, so it sees the same links, at the same places, as the
planner. Meshes are resolved from ``package://`` URIs (example-robot-data's share folder, the
URDF's folder and its parents) or paths relative to the URDF; formats MuJoCo cannot read
(``.dae``) are reported as dropped rather than guessed at.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fistool.robot.macros import find_package, package_roots
from fistool.robot.model import RobotModel

FloatArray = NDArray[np.float64]
MESH_FORMATS = (".stl", ".obj", ".msh")
DEFAULT_FOOT_RADIUS_M = 0.02


@dataclass(frozen=True)
class CollisionShape:
    """One collision primitive or mesh, placed in the frame of a Pinocchio joint.

    Attributes:
        link: URDF link it belongs to.
        joint_id: Pinocchio joint whose body carries the link (1 = base).
        pos: ``(3,)`` shape origin in the joint frame, m.
        rot: ``(3, 3)`` shape orientation in the joint frame.
        kind: ``"box" | "cylinder" | "sphere" | "mesh"``.
        size: box full extents ``(3,)``, cylinder ``(radius, length)``, sphere ``(radius,)``, m;
            mesh: scale ``(3,)``.
        mesh_file: resolved mesh path (meshes only).
    """

    link: str
    joint_id: int
    pos: FloatArray
    rot: FloatArray
    kind: str
    size: tuple[float, ...]
    mesh_file: str | None = None


@dataclass(frozen=True)
class RobotCollisions:
    """A robot's collision shapes and its feet's contact spheres.

    Attributes:
        shapes: every collision shape but the foot spheres.
        foot_radius_m: contact sphere radius per leg name, m.
        foot_center: contact sphere centre per leg name, ``(3,)`` in the frame of the joint
            carrying the foot, m (the URDF's foot sphere, else the foot frame's origin).
        dropped: one line per shape that could not be used as given, with why.
    """

    shapes: tuple[CollisionShape, ...]
    foot_radius_m: dict[str, float]
    foot_center: dict[str, FloatArray]
    dropped: tuple[str, ...]


def _floats(s: str | None, n: int, default: float = 0.0) -> list[float]:
    if not s:
        return [default] * n
    v = [float(x) for x in s.split()]
    return v if len(v) == n else [default] * n


def _search_roots(urdf: Path) -> list[Path]:
    roots = package_roots(urdf)
    try:
        from fistool.robot.registry import robots_dir

        share = robots_dir().parent.parent
        roots.insert(0, share)
    except Exception:  # example-robot-data absent: user URDFs still resolve locally
        pass
    return roots


def resolve_mesh(filename: str, urdf: Path) -> Path | None:
    """Local path of a URDF mesh reference, or None when it cannot be found."""
    if filename.startswith("file://"):
        p = Path(filename[7:])
        return p if p.exists() else None
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        pkg, _, sub = rest.partition("/")
        found = find_package(pkg, urdf)
        if found is not None and (found / sub).exists():
            return found / sub
        for root in _search_roots(urdf):
            for cand in (root / pkg / sub, root / sub):
                if cand.exists():
                    return cand
        return None
    p = Path(filename)
    p = p if p.is_absolute() else urdf.parent / p
    return p if p.exists() else None


def robot_collisions(robot: RobotModel) -> RobotCollisions:
    """Collision shapes of ``robot`` placed on its Pinocchio joints, and each foot's sphere.

    A foot's contact sphere is the URDF sphere on the body carrying the foot frame that lies
    nearest the frame (the frame inside or on the sphere, within 5 mm); vendors put the frame at
    the sphere's centre (Unitree) or at its bottom (ANYbotics). It is not repeated among the
    shapes. Without one, a sphere of :data:`DEFAULT_FOOT_RADIUS_M` is centred on the frame.
    """
    model = robot.model
    urdf = Path(robot.source)
    root = ET.fromstring(robot.urdf_text or urdf.read_text())
    foot_links = {}
    foot_bodies: dict[int, str] = {}  # BODY frame id of the link a foot frame is on -> leg
    for leg in robot.legs:
        fid = model.getFrameId(leg.foot_frame)
        f = model.frames[fid]
        foot_links[leg.name] = (f.parentJoint, f.placement)
        body = fid if f.type == pin.FrameType.BODY else f.parentFrame
        if model.frames[body].type == pin.FrameType.BODY:
            foot_bodies[body] = leg.name
    boxes: dict[str, FloatArray] = {}  # leg -> (n, 3) points of its foot link's shapes, joint frame
    shapes: list[CollisionShape] = []
    dropped: list[str] = []
    radius: dict[str, float] = {}
    center: dict[str, FloatArray] = {}
    best: dict[str, float] = {}
    for link in root.iter("link"):
        name = link.get("name", "")
        if not model.existFrame(name, pin.FrameType.BODY):
            continue
        frame = model.frames[model.getFrameId(name, pin.FrameType.BODY)]
        for col in link.iter("collision"):
            geom = col.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            org = col.find("origin")
            xyz = _floats(org.get("xyz") if org is not None else None, 3)
            rpy = _floats(org.get("rpy") if org is not None else None, 3)
            local = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))
            place = frame.placement * local
            g = geom[0]
            kind, size, mesh = g.tag, (), None
            if kind == "box":
                size = tuple(_floats(g.get("size"), 3))
            elif kind == "cylinder":
                size = (float(g.get("radius", 0)), float(g.get("length", 0)))
            elif kind == "sphere":
                size = (float(g.get("radius", 0)),)
            elif kind == "mesh":
                fn = g.get("filename", "")
                path = resolve_mesh(fn, urdf)
                if path is None:
                    dropped.append(f"{name}: mesh {fn} not found")
                    continue
                scale = np.array(_floats(g.get("scale"), 3, 1.0))
                if path.suffix.lower() == ".dae":
                    box = collada_bounds(path)
                    if box is None:
                        dropped.append(f"{name}: mesh {path.name} has no readable vertices")
                        continue
                    lo, hi = box[0] * scale, box[1] * scale
                    place = place * pin.SE3(np.eye(3), 0.5 * (lo + hi))
                    kind, size = "box", tuple(float(x) for x in np.abs(hi - lo))
                    dropped.append(f"{name}: mesh {path.name} replaced by its bounding box")
                elif path.suffix.lower() not in MESH_FORMATS:
                    dropped.append(f"{name}: mesh {path.name} ({path.suffix}) unreadable by MuJoCo")
                    continue
                else:
                    size, mesh = tuple(float(x) for x in scale), str(path)
            else:
                dropped.append(f"{name}: unsupported geometry <{kind}>")
                continue
            if kind == "sphere":
                foot, gap = _foot_of(frame.parentJoint, place, size[0], foot_links)
                if foot is not None and gap < best.get(foot, np.inf):
                    best[foot] = gap
                    radius[foot] = size[0]
                    center[foot] = np.array(place.translation)
                    continue
            fid = model.getFrameId(name, pin.FrameType.BODY)
            if kind != "sphere" and fid in foot_bodies:
                # The foot link's own box, cylinder or mesh is the foot: it becomes the contact
                # sphere below (the controller and the fall test know feet by that sphere).
                local = _local_points(kind, size, mesh)
                if local is not None:
                    pts = local @ np.asarray(place.rotation).T + np.asarray(place.translation)
                    leg = foot_bodies[fid]
                    boxes[leg] = np.vstack([boxes[leg], pts]) if leg in boxes else pts
                    continue
            shapes.append(
                CollisionShape(
                    name,
                    frame.parentJoint,
                    np.array(place.translation),
                    np.array(place.rotation),
                    kind,
                    size,
                    mesh,
                )
            )
    taken = sorted(leg for leg in boxes if leg not in radius)
    if taken:
        data = model.createData()
        pin.forwardKinematics(model, data, robot.q_standing)
    for leg in taken:
        # Standing, the sphere spans the geometry's height and touches where its lowest point
        # does: solo's feet are discs of 16 mm radius in the sagittal plane, 8 mm thick.
        pts = boxes[leg]
        down = data.oMi[foot_links[leg][0]].rotation.T @ np.array([0.0, 0.0, -1.0])
        h = pts @ down
        mid = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius[leg] = float(0.5 * (h.max() - h.min()))
        center[leg] = mid + (0.5 * (h.max() + h.min()) - mid @ down) * down
    if taken:
        r = sorted({f"{radius[leg]:.3f}" for leg in taken})
        dropped.append(
            f"feet {', '.join(taken)}: the foot link's collision geometry (not a sphere) taken "
            f"as a sphere as high as it is standing, touching at its lowest point (radius "
            f"{'-'.join([r[0], r[-1]][: len(r)])} m)"
        )
    for leg in robot.legs:
        radius.setdefault(leg.name, DEFAULT_FOOT_RADIUS_M)
        center.setdefault(leg.name, np.array(foot_links[leg.name][1].translation))
    return RobotCollisions(tuple(shapes), radius, center, tuple(dropped))


def binary_stl(raw: bytes) -> bool:
    """Whether STL bytes are binary (whose 80-byte header may well begin with "solid")."""
    n = int.from_bytes(raw[80:84], "little") if len(raw) >= 84 else -1
    return not raw.lstrip().startswith(b"solid") or len(raw) == 84 + 50 * n


def mesh_vertices(path: str) -> FloatArray | None:
    """``(n, 3)`` vertices of an STL (binary or ASCII; an ASCII one's in triangle order) or
    OBJ file in its own units, or None when the file cannot be read as one."""
    try:
        raw = Path(path).read_bytes()
    except OSError:
        return None
    suffix = Path(path).suffix.lower()
    try:
        if suffix == ".stl":
            n = int.from_bytes(raw[80:84], "little") if len(raw) >= 84 else -1
            if binary_stl(raw) and n > 0 and len(raw) >= 84 + 50 * n:
                rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
                v = np.frombuffer(raw[84 : 84 + 50 * n], dtype=rec)["v"].reshape(-1, 3)
            else:
                text = raw.decode("ascii", errors="replace").splitlines()
                v = np.array([ln.split()[1:4] for ln in text if ln.lstrip().startswith("vertex")])
        elif suffix == ".obj":
            text = raw.decode("utf-8", errors="replace").splitlines()
            v = np.array([ln.split()[1:4] for ln in text if ln.startswith("v ")])
        else:
            return None
        v = np.asarray(v, dtype=float)
    except ValueError:
        return None
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0 or not np.isfinite(v).all():
        return None
    return v


def _local_points(kind: str, size: tuple[float, ...], mesh: str | None) -> FloatArray | None:
    """Points whose bounds are a shape's, in the shape's own frame, m (None: unreadable)."""
    if kind == "box":
        half = 0.5 * np.asarray(size)
    elif kind == "cylinder":
        half = np.array([size[0], size[0], 0.5 * size[1]])
    elif kind == "mesh" and mesh is not None:
        v = mesh_vertices(mesh)
        return None if v is None else v * np.asarray(size)
    else:
        return None
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half


def collada_bounds(path: Path) -> tuple[FloatArray, FloatArray] | None:
    """Axis-aligned bounds ``(lo, hi)`` of the geometry a COLLADA file's scene places, m.

    MuJoCo reads no COLLADA; a box of the mesh's extent keeps the link collidable (enough for
    fall detection). Node ``<matrix>``, ``<translate>`` and ``<scale>`` transforms and the
    ``<unit meter>`` are applied; geometry not instanced by a scene node is used untransformed.
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    unit = root.find(".//{*}asset/{*}unit")
    meter = float(unit.get("meter", 1.0)) if unit is not None else 1.0
    sources = {el.get("id"): el for el in root.iter() if el.tag.endswith("}source")}
    geoms: dict[str, FloatArray] = {}
    for g in root.iter():
        if not g.tag.endswith("}geometry"):
            continue
        for inp in g.iter():
            if inp.tag.endswith("}input") and inp.get("semantic") == "POSITION":
                src = sources.get((inp.get("source") or "").lstrip("#"))
                fa = None if src is None else src.find("{*}float_array")
                if fa is not None and fa.text:
                    v = np.array(fa.text.split(), dtype=float)
                    if v.size and v.size % 3 == 0:
                        geoms[g.get("id", "")] = v.reshape(-1, 3)
    if not geoms:
        return None
    pts: list[FloatArray] = []

    def walk(node: ET.Element, T: FloatArray) -> None:
        for ch in node:
            tag = ch.tag.rsplit("}", 1)[-1]
            if tag == "matrix" and ch.text:
                T = T @ np.array(ch.text.split(), dtype=float).reshape(4, 4)
            elif tag == "translate" and ch.text:
                M = np.eye(4)
                M[:3, 3] = np.array(ch.text.split(), dtype=float)
                T = T @ M
            elif tag == "scale" and ch.text:
                T = T @ np.diag([*np.array(ch.text.split(), dtype=float), 1.0])
        for ch in node:
            tag = ch.tag.rsplit("}", 1)[-1]
            if tag == "instance_geometry":
                v = geoms.get((ch.get("url") or "").lstrip("#"))
                if v is not None:
                    pts.append(v @ T[:3, :3].T + T[:3, 3])
            elif tag == "node":
                walk(ch, T)

    for scene in root.iter():
        if scene.tag.endswith("}visual_scene"):
            walk(scene, np.eye(4))
    if not pts:
        pts = list(geoms.values())
    allp = np.vstack(pts) * meter
    return allp.min(axis=0), allp.max(axis=0)


def _foot_of(
    joint: int, place: pin.SE3, r: float, feet: dict[str, tuple[int, pin.SE3]]
) -> tuple[str | None, float]:
    """The leg whose foot frame lies inside (or within 5 mm of) this sphere, and how far."""
    for leg, (j, fp) in feet.items():
        d = float(np.linalg.norm(place.translation - fp.translation))
        if j == joint and d <= r + 5e-3:
            return leg, d
    return None, np.inf
