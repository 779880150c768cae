"""The legged robots bundled through example-robot-data, found from the installed distribution.

example-robot-data 6 ships no Python loader, so its ``robots/`` folder is located from the
distribution's file list. The FIS needs kinematics only, so meshes (``package://`` URIs) are not
resolved here.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from fistool.errors import RobotModelError


@dataclass(frozen=True)
class BundledRobot:
    """Where a bundled robot's files live inside example-robot-data's ``robots/`` folder."""

    name: str
    urdf: str  # relative to robots/
    srdf: str | None
    description: str


BUNDLED: dict[str, BundledRobot] = {
    r.name: r
    for r in (
        BundledRobot(
            "a1", "a1_description/urdf/a1.urdf", "a1_description/srdf/a1.srdf", "Unitree A1"
        ),
        BundledRobot(
            "anymal_b",
            "anymal_b_simple_description/robots/anymal.urdf",
            "anymal_b_simple_description/srdf/anymal.srdf",
            "ANYbotics ANYmal B (simplified geometry)",
        ),
        BundledRobot(
            "anymal_c",
            "anymal_c_simple_description/urdf/anymal.urdf",
            "anymal_c_simple_description/srdf/anymal.srdf",
            "ANYbotics ANYmal C (simplified geometry)",
        ),
        BundledRobot(
            "b1", "b1_description/urdf/b1.urdf", "b1_description/srdf/b1.srdf", "Unitree B1"
        ),
        BundledRobot(
            "go1", "go1_description/urdf/go1.urdf", "go1_description/srdf/go1.srdf", "Unitree Go1"
        ),
        BundledRobot(
            "go2", "go2_description/urdf/go2.urdf", "go2_description/srdf/go2.srdf", "Unitree Go2"
        ),
        BundledRobot(
            "hyq",
            "hyq_description/robots/hyq_no_sensors.urdf",
            "hyq_description/srdf/hyq.srdf",
            "IIT HyQ",
        ),
        BundledRobot("laikago", "laikago_description/urdf/laikago.urdf", None, "Unitree Laikago"),
        BundledRobot(
            "solo",
            "solo_description/robots/solo.urdf",
            "solo_description/srdf/solo.srdf",
            "ODRI Solo-8 (planar legs)",
        ),
        BundledRobot(
            "solo12",
            "solo_description/robots/solo12.urdf",
            "solo_description/srdf/solo.srdf",
            "ODRI Solo-12",
        ),
    )
}


@cache
def robots_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data distribution."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as err:
        raise RobotModelError(
            "example-robot-data", "not installed; `pip install example-robot-data`"
        ) from err
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "robots" in parts and parts[-1].endswith(".urdf"):
            root = Path(str(dist.locate_file(f)))
            while root.name != "robots":
                root = root.parent
            return root
    raise RobotModelError("example-robot-data", "installed, but its robots/ folder holds no URDF")


def bundled_names() -> list[str]:
    """Names of the bundled robots, sorted."""
    return sorted(BUNDLED)


def bundled_paths(name: str) -> tuple[Path, Path | None]:
    """URDF and SRDF paths of a bundled robot."""
    r = BUNDLED[name]
    base = robots_dir()
    return base / r.urdf, (base / r.srdf if r.srdf else None)
