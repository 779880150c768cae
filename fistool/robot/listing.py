"""The ``fistool robots`` table."""

from __future__ import annotations

from fistool.errors import FistoolError
from fistool.robot.model import load_robot
from fistool.robot.registry import BUNDLED, bundled_names


def robot_table() -> str:
    """Bundled robots with legs, mass and nominal hip height (one line each)."""
    lines = [f"{'robot':<9} {'legs':<12} {'mass [kg]':>9} {'hip height [m]':>14}  description"]
    for name in bundled_names():
        try:
            r = load_robot(name)
            lines.append(
                f"{name:<9} {','.join(r.leg_names):<12} {r.mass_kg:>9.1f} {r.hip_height_m:>14.3f}"
                f"  {BUNDLED[name].description}"
            )
        except FistoolError as err:
            lines.append(f"{name:<9} does not load: {err}")
    return "\n".join(lines)
