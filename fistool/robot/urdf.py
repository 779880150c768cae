"""Checks on URDF text made before Pinocchio sees it.

urdfdom aborts on a missing effort attribute with a message on stderr and no joint name in the
exception, so the checks that a user can fix are made here, with names.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from fistool.errors import RobotModelError
from fistool.robot.macros import expand_xacro, is_xacro

ACTUATED = {"revolute", "continuous", "prismatic"}
MAX_URDF_BYTES = 64 << 20  # the largest vendor URDFs are a few MB (meshes live in other files)


def read_urdf(path: Path) -> str:
    """Text of a URDF file (a ``.xacro`` file expanded), with a clear error when it is not one."""
    if not path.exists():
        raise RobotModelError(str(path), "no such file; give a bundled robot name or a URDF path")
    if path.is_dir():
        raise RobotModelError(str(path), "is a folder; give the .urdf file inside it")
    if not path.is_file():
        raise RobotModelError(str(path), "is not a regular file (a device or a pipe); give a URDF")
    try:
        size = path.stat().st_size
        if size > MAX_URDF_BYTES:
            raise RobotModelError(
                str(path), f"{size} bytes: too large for a URDF (at most {MAX_URDF_BYTES})"
            )
        raw = path.read_bytes()
    except OSError as err:
        raise RobotModelError(str(path), f"cannot read: {err.strerror or err}") from err
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise RobotModelError(
            str(path), f"not UTF-8 text (bad byte at offset {err.start}); save it as UTF-8"
        ) from err
    if is_xacro(path):
        text = expand_xacro(path)
    if "<!ENTITY" in text:
        # URDF parsers (urdfdom) do not expand entities, and an entity "bomb" would make a
        # small file expand to gigabytes here: refuse DTD entities outright.
        raise RobotModelError(
            str(path), "declares XML entities (<!ENTITY>), which URDF does not support; expand them"
        )
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise RobotModelError(str(path), f"not a URDF: XML parse error ({err})") from err
    if root.tag != "robot":
        raise RobotModelError(str(path), f"not a URDF: root element is <{root.tag}>, not <robot>")
    if not root.get("name"):
        raise RobotModelError(str(path), 'the <robot> element has no name; add name="..."')
    if root.find("link") is None:
        raise RobotModelError(str(path), "the URDF has no <link>")
    check_tree(root, str(path))
    check_numbers(text, str(path))
    return text


def check_tree(root: ET.Element, src: str) -> None:
    """The links and joints form one tree: unique names, joints between links that exist, one
    parent per link (a second one closes a loop, which a URDF cannot state), one root."""
    # findall: the robot's own elements (a <transmission> holds <joint> elements too)
    links = [ln.get("name", "") for ln in root.findall("link")]
    joints = [j.get("name", "") for j in root.findall("joint")]
    for kind, names in (("link", links), ("joint", joints)):
        seen: set[str] = set()
        for n in names:
            if n in seen:
                raise RobotModelError(src, f"two <{kind}> elements are named {n!r}; rename one")
            seen.add(n)
    known = set(links)
    parent_of: dict[str, str] = {}
    for j in root.findall("joint"):
        name = j.get("name", "?")
        p, c = j.find("parent"), j.find("child")
        pl = p.get("link") if p is not None else None
        cl = c.get("link") if c is not None else None
        for role, link in (("parent", pl), ("child", cl)):
            if link not in known:
                raise RobotModelError(
                    src, f"joint {name!r}: its {role} link {link!r} is not a <link> of the file"
                )
        assert cl is not None
        if cl in parent_of:
            raise RobotModelError(
                src,
                f"link {cl!r} is the child of joints {parent_of[cl]!r} and {name!r}: a closed "
                "kinematic loop, which URDF cannot describe; keep one joint (fistool models "
                "open chains)",
            )
        parent_of[cl] = name
    roots = [ln for ln in links if ln not in parent_of]
    if len(roots) != 1:
        raise RobotModelError(
            src,
            f"{len(roots)} links have no parent joint ({', '.join(roots[:4])}): a URDF is one tree",
        )


# Numeric attributes a URDF parser would silently drop or misread when they are not numbers
# (urdfdom logs "mass [nan] is not a float" and leaves the link massless): (element path,
# attribute, count, lowest value allowed).
_NUMBERS: tuple[tuple[str, str, int, float | None], ...] = (
    ("inertial/mass", "value", 1, 0.0),
    *((("inertial/inertia", a, 1, None)) for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
    ("inertial/origin", "xyz", 3, None),
    ("inertial/origin", "rpy", 3, None),
    ("collision/origin", "xyz", 3, None),
    ("collision/origin", "rpy", 3, None),
    ("collision/geometry/box", "size", 3, 0.0),
    ("collision/geometry/sphere", "radius", 1, 0.0),
    ("collision/geometry/cylinder", "radius", 1, 0.0),
    ("collision/geometry/cylinder", "length", 1, 0.0),
)
_JOINT_NUMBERS: tuple[tuple[str, str, int, float | None], ...] = (
    ("origin", "xyz", 3, None),
    ("origin", "rpy", 3, None),
    ("axis", "xyz", 3, None),
    ("limit", "lower", 1, None),
    ("limit", "upper", 1, None),
    ("limit", "effort", 1, 0.0),
    ("limit", "velocity", 1, 0.0),
)


def check_numbers(text: str, src: str) -> None:
    """Every numeric attribute Pinocchio reads is a finite number in range, named when not."""
    root = ET.fromstring(text)
    for kind, table in (("link", _NUMBERS), ("joint", _JOINT_NUMBERS)):
        for el in root.findall(kind):  # the robot's own, not a <transmission>'s <joint>
            for path, attr, count, low in table:
                for sub in el.findall(path):
                    raw = sub.get(attr)
                    if raw is None:
                        continue
                    where = f'{kind} {el.get("name", "?")!r}: <{path.split("/")[-1]} {attr}="{raw[:40]}">'
                    try:
                        vals = [float(v) for v in raw.split()]
                    except ValueError:
                        vals = []
                    if len(vals) != count or not all(math.isfinite(v) for v in vals):
                        n = "a finite number" if count == 1 else f"{count} finite numbers"
                        raise RobotModelError(src, f"{where}: expected {n}")
                    if low is not None and min(vals) < low:
                        raise RobotModelError(src, f"{where}: expected values >= {low:g}")


def joints_without_effort(text: str) -> list[str]:
    """Actuated joints whose ``<limit>`` lacks an effort or states zero effort."""
    missing = []
    for j in ET.fromstring(text).iter("joint"):
        if j.get("type") not in ACTUATED:
            continue
        lim = j.find("limit")
        eff = None if lim is None else lim.get("effort")
        try:
            ok = eff is not None and float(eff) > 0
        except ValueError:
            ok = False
        if not ok:
            missing.append(j.get("name", "?"))
    return missing


CONTINUOUS_RANGE_RAD = math.pi  # a continuous joint turns through [-pi, pi] about its zero


def with_default_limits(text: str) -> str:
    """URDF text where every actuated joint has a ``<limit>`` with an effort (0 where missing),
    and continuous joints are revolute over one turn, ``[-pi, pi]``.

    Lets Pinocchio parse the file; fistool then refuses zero efforts unless an override gives
    them. Pinocchio stores a continuous joint as (cos, sin), two configuration entries for one
    velocity, where every leg computation (IK, sweeps, the simulator's hinge) takes one angle;
    one turn each way is all a leg joint can use, and an override's ``[joint_limits_rad]``
    bounds it tighter.
    """
    root = ET.fromstring(text)
    for j in root.iter("joint"):
        if j.get("type") not in ACTUATED:
            continue
        lim = j.find("limit")
        if j.get("type") == "continuous":
            j.set("type", "revolute")
            if lim is None:
                lim = ET.SubElement(j, "limit", {"velocity": "0"})
            lim.set("lower", repr(-CONTINUOUS_RANGE_RAD))
            lim.set("upper", repr(CONTINUOUS_RANGE_RAD))
        if lim is None:
            lim = ET.SubElement(j, "limit", {"velocity": "0"})
            lim.set("lower", "-3.14159")
            lim.set("upper", "3.14159")
        if lim.get("effort") is None:
            lim.set("effort", "0")
        if lim.get("velocity") is None:
            lim.set("velocity", "0")
    return ET.tostring(root, encoding="unicode")


@contextmanager
def quiet_stderr() -> Iterator[None]:
    """Silence C++ libraries that print to file descriptor 2 (urdfdom) for the duration."""
    try:
        fd = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(fd, 2)
        os.close(fd)
