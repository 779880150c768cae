"""Per-robot TOML overrides for what a URDF does not say or says wrong.

Example (every key optional)::

    feet = ["FL_foot", "FR_foot", "RL_foot", "RR_foot"]   # foot frame names
    hip_height_m = 0.30                                     # nominal hip height over the ground
    mu = 0.6                                                # friction coefficient
    [torque_limits_Nm]                                      # per joint: a number (symmetric) or [lo, hi]
    FL_calf_joint = [-30.0, 35.0]
    [joint_limits_rad]                                      # per joint: [lower, upper]
    FL_calf_joint = [-2.5, -1.0]
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from fistool.config import read_toml
from fistool.errors import RobotModelError, ScenarioError

_KEYS = {"feet", "hip_height_m", "mu", "torque_limits_Nm", "joint_limits_rad"}


@dataclass(frozen=True)
class RobotOverride:
    """What a user (or fistool for a bundled robot) states instead of discovering it."""

    feet: tuple[str, ...] | None = None
    hip_height_m: float | None = None
    mu: float | None = None
    torque_limits_Nm: MappingProxyType[str, tuple[float, float]] = field(
        default_factory=lambda: MappingProxyType({})
    )
    joint_limits_rad: MappingProxyType[str, tuple[float, float]] = field(
        default_factory=lambda: MappingProxyType({})
    )

    def merged(self, other: RobotOverride) -> RobotOverride:
        """This override with ``other``'s values taking precedence."""
        return RobotOverride(
            feet=other.feet or self.feet,
            hip_height_m=other.hip_height_m
            if other.hip_height_m is not None
            else self.hip_height_m,
            mu=other.mu if other.mu is not None else self.mu,
            torque_limits_Nm=MappingProxyType({**self.torque_limits_Nm, **other.torque_limits_Nm}),
            joint_limits_rad=MappingProxyType({**self.joint_limits_rad, **other.joint_limits_rad}),
        )


def _pair(src: str, key: str, joint: str, v: Any, symmetric: bool) -> tuple[float, float]:
    if symmetric and isinstance(v, int | float) and not isinstance(v, bool) and 0 < v < math.inf:
        return (-float(v), float(v))
    if (
        isinstance(v, list)
        and len(v) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        and all(math.isfinite(x) for x in v)
        and v[0] < v[1]
    ):
        return (float(v[0]), float(v[1]))
    want = (
        "a positive number or [lo, hi] with lo < hi"
        if symmetric
        else "[lower, upper] with lower < upper"
    )
    raise RobotModelError(src, f"{key}.{joint} = {v!r}: expected {want}")


def parse_override(data: dict[str, Any], src: str) -> RobotOverride:
    """Validate a parsed TOML table into a :class:`RobotOverride`; ``src`` names it in errors."""
    unknown = set(data) - _KEYS
    if unknown:
        raise RobotModelError(
            src, f"unknown key(s) {sorted(unknown)}; valid keys: {', '.join(sorted(_KEYS))}"
        )
    feet = data.get("feet")
    if feet is not None and (
        not isinstance(feet, list) or not feet or not all(isinstance(f, str) for f in feet)
    ):
        raise RobotModelError(src, "feet must be a non-empty list of frame names")
    for key in ("hip_height_m", "mu"):
        v = data.get(key)
        if v is not None and (
            not isinstance(v, int | float) or isinstance(v, bool) or not 0 < v < math.inf
        ):
            raise RobotModelError(src, f"{key} = {v!r}: expected a positive finite number")
    tl = data.get("torque_limits_Nm", {})
    jl = data.get("joint_limits_rad", {})
    for key, tab in (("torque_limits_Nm", tl), ("joint_limits_rad", jl)):
        if not isinstance(tab, dict):
            raise RobotModelError(src, f"{key} must be a table of joint = value")
    return RobotOverride(
        feet=tuple(feet) if feet else None,
        hip_height_m=float(data["hip_height_m"]) if "hip_height_m" in data else None,
        mu=float(data["mu"]) if "mu" in data else None,
        torque_limits_Nm=MappingProxyType(
            {j: _pair(src, "torque_limits_Nm", j, v, True) for j, v in tl.items()}
        ),
        joint_limits_rad=MappingProxyType(
            {j: _pair(src, "joint_limits_rad", j, v, False) for j, v in jl.items()}
        ),
    )


def load_override(path: str | Path) -> RobotOverride:
    """Read a robot override TOML file."""
    p = Path(path)
    if not p.exists():
        raise RobotModelError(str(p), "override file not found")
    try:
        data = read_toml(p, "robot override")
    except ScenarioError as err:
        raise RobotModelError(str(p), err.expected) from err
    return parse_override(data, str(p))


def bundled_override(name: str) -> RobotOverride:
    """The override fistool ships for a bundled robot (empty when there is none)."""
    f = resources.files("fistool.robot") / "overrides" / f"{name}.toml"
    if not f.is_file():
        return RobotOverride()
    return parse_override(tomllib.loads(f.read_text()), f"fistool/robot/overrides/{name}.toml")
