"""Robot models from URDF (Pinocchio): leg discovery, IK to sweep nodes, Jacobians, limits."""

from fistool.robot.ik import LegIK, leg_reach, solve_leg_ik
from fistool.robot.leg import Leg
from fistool.robot.model import RobotModel, load_robot, restrict_leg_motion
from fistool.robot.override import RobotOverride, load_override
from fistool.robot.registry import BUNDLED, bundled_names
from fistool.robot.sweep import LegSweep, leg_sweep

__all__ = [
    "BUNDLED",
    "Leg",
    "LegIK",
    "LegSweep",
    "RobotModel",
    "RobotOverride",
    "bundled_names",
    "leg_reach",
    "leg_sweep",
    "load_override",
    "load_robot",
    "restrict_leg_motion",
    "solve_leg_ik",
]
