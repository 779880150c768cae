"""Stance control: a desired body wrench from PD on height, attitude and velocity, distributed
over the stance feet by a QP with friction cones and joint torque limits.

Convention as in :mod:`fistool.fis.ffs`: ``F`` is the force the ground exerts on the foot,
world-aligned, and a stance leg's joint torques are ``tau = g(q) - J^T F``.

Solver: DAQP (dual active set, Arnström et al. 2022), chosen by ``benchmarks/bench_qp.py`` on
this controller's own problems: 16 us per solve against ProxQP's 104 us, no constraint
violations where ProxQP (updated in place) returned infeasible points on stance changes, and
bit-identical results from run to run, which ProxQP's were not (so same scenario and seed
would not give the same log).
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError

FloatArray = NDArray[np.float64]
GRAVITY = 9.81
_FREE = 1e3  # "unbounded" for rows scaled to O(1)


@dataclass(frozen=True)
class BalanceGains:
    """Gains of the body PD, as accelerations per unit error (so they suit any robot's mass).

    Attributes:
        kp_height, kd_height: 1/s^2 and 1/s on base height.
        kp_xy, kd_xy: 1/s^2 and 1/s on horizontal position (vs the integrated command) and
            velocity.
        max_xy_error_m: position error is clipped to this, so a pushed robot does not spring back
            hard; the reference follows the robot beyond it.
        kp_att, kd_att: 1/s^2 and 1/s on roll, pitch and yaw.
        friction_margin: fraction of the friction coefficient the QP may use (inner pyramid).
        fz_min_frac: least normal force of a stance foot, fraction of the weight.
        fz_max_frac: largest normal force of one foot, fraction of the weight.
        regularization: weight of ``||F||^2`` against the wrench error (normalised by m g).
    """

    kp_height: float = 150.0
    kd_height: float = 25.0
    kp_xy: float = 20.0
    kd_xy: float = 8.0
    max_xy_error_m: float = 0.1
    kp_att: float = 200.0
    kd_att: float = 30.0
    friction_margin: float = 0.8
    fz_min_frac: float = 0.01
    fz_max_frac: float = 2.0
    regularization: float = 1e-4

    def __post_init__(self) -> None:
        for k, v in self.__dict__.items():
            if not np.isfinite(v) or v < 0:
                raise ParameterError(f"controller.balance.{k}", v, "a finite number >= 0")
        if not 0 < self.friction_margin <= 1:
            raise ParameterError(
                "controller.balance.friction_margin", self.friction_margin, "in (0, 1]"
            )


def skew(r: FloatArray) -> FloatArray:
    x, y, z = r.tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class ForceQP:
    """Contact-force distribution over all ``n_legs`` feet of a robot.

    One fixed-size problem (3 forces per leg); a swing leg's force is pinned to zero by its
    bounds, so the problem's shape never changes. The unknowns are forces over the weight
    ``m g`` and torque rows are divided by each joint's limit, so every quantity the solver
    sees is of order one.
    ``solve`` returns ``(n_legs, 3)`` ground forces on the feet, world-aligned, N.
    """

    def __init__(
        self,
        mass_kg: float,
        mu: float,
        gains: BalanceGains,
        body_length_m: float,
        leg_cols: list[list[int]],
        tau_span: FloatArray,
    ) -> None:
        """
        Args:
            mass_kg, mu: robot mass and friction coefficient.
            gains: limits and weights.
            body_length_m: half the hip-to-hip length, the moment arm that scales moments, m.
            leg_cols: per leg, its joints' indices in the actuated-joint vector.
            tau_span: ``(nj,)`` half-range of each joint's torque limits, N m.
        """
        joints_per_leg = [len(c) for c in leg_cols]
        self.leg_cols = leg_cols
        self.tau_span = np.maximum(np.asarray(tau_span, dtype=float), 1e-6)
        self.mg = mass_kg * GRAVITY
        self.gains = gains
        L = max(body_length_m, 0.1)
        n_legs = len(joints_per_leg)
        self.n_legs = n_legs
        n = 3 * n_legs
        self.n = n
        self.nj = joints_per_leg
        n_in = 5 * n_legs + sum(joints_per_leg)
        mu_eff = mu * gains.friction_margin
        cone = np.array(
            [[1, 0, -mu_eff], [-1, 0, -mu_eff], [0, 1, -mu_eff], [0, -1, -mu_eff], [0, 0, 1.0]]
        )
        self.C = np.zeros((n_in, n))
        self.cone_lo = np.full(n_in, -_FREE)
        self.cone_hi = np.zeros(n_in)
        self.torque_rows: list[slice] = []
        row = 0
        self.fz_rows = []
        for i, nj in enumerate(joints_per_leg):
            self.C[row : row + 5, 3 * i : 3 * i + 3] = cone
            self.fz_rows.append(row + 4)
            row += 5
            self.torque_rows.append(slice(row, row + nj))
            row += nj
        # Wrench rows over m g (forces) and m g L (moments), so both weigh alike; the vertical
        # force weighs 3x, so body height is kept when the moments cannot all be met.
        self.scale = np.array([1, 1, 3, 1 / L, 1 / L, 1 / L]) / self.mg
        self.A = np.zeros((6, n))  # maps x = F / (m g) to the scaled wrench
        for i in range(n_legs):
            self.A[0:3, 3 * i : 3 * i + 3] = np.diag(self.scale[:3] * self.mg)
        self.reg = gains.regularization * np.eye(n)
        self._sense = np.zeros(n_in, dtype=np.int32)
        self.last_iterations = 0
        self.solved = True
        self.failures = 0  # ticks where the QP found no solution (reported in the log)

    def solve(
        self,
        wrench: FloatArray,
        r: FloatArray,
        J: list[FloatArray],
        gravity: FloatArray,
        tau_lo: FloatArray,
        tau_hi: FloatArray,
        stance: list[bool],
    ) -> FloatArray:
        """Forces minimising the wrench error under friction, normal-force and torque limits.

        Args:
            wrench: ``(6,)`` desired total force (N) and moment about the CoM (N m), world.
            r: ``(n_legs, 3)`` feet relative to the CoM, world, m.
            J: per leg, ``(3, n)`` foot Jacobian on its joints, world-aligned.
            gravity, tau_lo, tau_hi: ``(nj,)`` gravity torques and torque limits, actuated
                joint order.
            stance: per leg, whether it may push.
        """
        A, C = self.A, self.C
        s = self.scale[3] * self.mg
        for i, (x, y, z) in enumerate(r.tolist()):
            c = 3 * i
            A[3, c + 1], A[3, c + 2] = -z * s, y * s
            A[4, c], A[4, c + 2] = z * s, -x * s
            A[5, c], A[5, c + 1] = -y * s, x * s
        b = wrench * self.scale
        H = A.T @ A + self.reg
        g = -(b @ A)
        lo = self.cone_lo.copy()
        hi = self.cone_hi.copy()
        fz_min, fz_max = self.gains.fz_min_frac, self.gains.fz_max_frac
        span = self.tau_span
        for i, rows in enumerate(self.torque_rows):
            cols = self.leg_cols[i]
            sp = span[cols]
            C[rows, 3 * i : 3 * i + 3] = J[i].T * (-self.mg / sp)[:, None]
            if stance[i]:
                lo[self.fz_rows[i]] = fz_min
                hi[self.fz_rows[i]] = fz_max
                lo[rows] = (tau_lo[cols] - gravity[cols]) / sp
                hi[rows] = (tau_hi[cols] - gravity[cols]) / sp
            else:
                lo[self.fz_rows[i]] = 0.0  # fz = 0 and the cone then pins fx = fy = 0
                lo[rows] = -_FREE
                hi[rows] = _FREE
        self.last_problem = (H, g, C.copy(), lo, hi)  # for benchmarks/bench_qp.py
        x, _, exitflag, info = daqp.solve(H, g, C, hi, lo, self._sense)
        self.last_iterations = int(info["iterations"])
        self.solved = exitflag > 0
        if not self.solved:
            self.failures += 1
        if not self.solved or not np.all(np.isfinite(x)):
            # No solution within the torque limits: share the weight evenly.
            k = max(sum(stance), 1)
            x = np.array([[0.0, 0.0, 1.0 / k if st else 0.0] for st in stance]).ravel()
        return self.mg * x.reshape(-1, 3)
