"""Checks on URDF text made before Pinocchio sees it.

urdfdom aborts on a missing effort attribute with a message on stderr and no joint name in the
exception, so the checks that a user can fix are made here, with names.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from fistool.errors import RobotModelError

ACTUATED = {"revolute", "continuous", "prismatic"}


def read_urdf(path: Path) -> str:
    """Text of a URDF file, with a clear error when it is not one."""
    if not path.exists():
        raise RobotModelError(str(path), "no such file; give a bundled robot name or a URDF path")
    if path.is_dir():
        raise RobotModelError(str(path), "is a folder; give the .urdf file inside it")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise RobotModelError(str(path), f"cannot read as text: {err}") from err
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
    return text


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


def with_default_limits(text: str) -> str:
    """URDF text where every actuated joint has a ``<limit>`` with an effort (0 where missing).

    Lets Pinocchio parse the file; fistool then refuses zero efforts unless an override gives them.
    """
    root = ET.fromstring(text)
    for j in root.iter("joint"):
        if j.get("type") not in ACTUATED:
            continue
        lim = j.find("limit")
        if lim is None:
            lim = ET.SubElement(j, "limit", {"velocity": "0"})
            if j.get("type") != "continuous":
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
