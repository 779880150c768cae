"""The simulator's physics settings (the scenario's ``[sim]`` table), apart from the MuJoCo
model builder so that reading a scenario imports no simulator."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fistool.config import Bounds, NonNegative


@dataclass(frozen=True)
class SimParams:
    """Physics settings of the simulator.

    Attributes:
        contact_timeconst_s: contact stiffness as MuJoCo's ``solref`` time constant (>= 2
            timesteps); MuJoCo's default 0.02 s lets a foot sink about 1 cm.
            Not scaled with the robot: its lower bound is set by the physics timestep.
        impratio: frictional-to-normal impedance ratio; > 1 makes elliptic cones stick better.
        joint_armature_kgm2: reflected rotor inertia added to every joint, kg m^2; None
            derives it from the robot (:func:`joint_armature`, kg m^2).
        joint_damping_Nms: viscous joint damping, N m s/rad; None derives it
            (:func:`joint_damping`, N m s).
        solver_iterations: constraint solver iterations.
    """

    contact_timeconst_s: Annotated[float, Bounds(1e-4, 1.0)] = 0.005
    impratio: Annotated[float, Bounds(1e-3, 1e3)] = 10.0
    joint_armature_kgm2: NonNegative | None = None
    joint_damping_Nms: NonNegative | None = None
    solver_iterations: Annotated[int, Bounds(1, 1000)] = 50


# Fractions of each joint's own inertia (module functions below).
ARMATURE_FRAC = 0.15
DAMPING_FRAC = 1.0
GRAVITY = 9.81


def joint_armature(joint_inertia_kgm2: float) -> float:
    """Reflected rotor inertia of a joint: 0.15 times the inertia the joint itself moves (the
    diagonal of the joint-space mass matrix at the standing posture), kg m^2.

    It is inertia the controller's model does not have, so it is kept a small, equal share of
    every robot's legs. One fixed value cannot be: 0.01 kg m^2, sized for a 13 kg robot, is four
    times Solo-12's hip inertia and twenty times its knee's (its swings lagged, and it fell).
    Scaled with the robot's mass and size (``0.012 m h^2``, go1 keeping 0.01), anymal_c's
    shanks got eleven times their own inertia and it fell on the leash and with an injured leg
    in every seed; at 0.6 of each joint's inertia it still fell with the injured leg, at 0.3
    in one seed of three, at 0.15 in none. On go1 this is 0.0025 kg m^2 at the hips and 0.0009
    at the knees, on anymal_c 0.033-0.042 and 0.0024, on Solo-12 0.0004 and 0.00008.
    """
    return ARMATURE_FRAC * joint_inertia_kgm2


def joint_damping(joint_inertia_kgm2: float, hip_height_m: float) -> float:
    """Viscous joint damping: the joint's own inertia over the robot's time scale
    ``sqrt(h / g)`` (hip height h), N m s/rad: 0.1 on go1's hips (the fixed value it was tuned
    with), 0.035 on its knees, 1.2 on anymal_c's hips."""
    return DAMPING_FRAC * joint_inertia_kgm2 * (GRAVITY / hip_height_m) ** 0.5
