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


# Dimensionless coefficients of the joint constants below, chosen so that go1 (13.1 kg, hip
# height 0.254 m), on which the fixed 0.01 kg m^2 and 0.1 N m s were tuned, keeps them.
ARMATURE_COEFF = 0.012
DAMPING_COEFF = 0.019
GRAVITY = 9.81


def joint_armature(mass_kg: float, hip_height_m: float) -> float:
    """Reflected rotor inertia of a joint: ``0.012 m h^2`` (robot mass m, hip height h).

    An inertia scales as mass times length squared; a fixed value sized for a 13 kg robot
    dominated a 2 kg robot's legs (0.01 kg m^2 is three times Solo-12's thigh and shank about
    the hip), so its swings lagged and it fell. ``0.012 m h^2`` gives 0.0014 kg m^2 on Solo-12,
    0.01 on go1, 0.18 on anymal_c (ANYdrive's rotor at its 50:1 gear is of that order) and 0.1
    on Cheetah 3 (45 kg, 0.5 m).
    """
    return ARMATURE_COEFF * mass_kg * hip_height_m**2


def joint_damping(mass_kg: float, hip_height_m: float) -> float:
    """Viscous joint damping: ``0.019 m h^2 sqrt(g / h)``, the armature's scaling over the
    robot's time scale ``sqrt(h / g)`` (0.1 N m s on go1, 0.015 on Solo-12, 1.2 on anymal_c)."""
    return DAMPING_COEFF * mass_kg * hip_height_m**2 * (GRAVITY / hip_height_m) ** 0.5
