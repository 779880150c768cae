"""Stance control: a desired body wrench from PD on height, attitude and velocity, distributed
over the stance feet by a QP with friction cones and joint torque limits.

Convention as in :mod:`fistool.fis.ffs`: ``F`` is the force the ground exerts on the foot,
world-aligned, and a stance leg's joint torques are ``tau = g(q) - J^T F``.

Solver: DAQP (dual active set, Arnstrom et al. 2022), chosen by ``benchmarks/bench_qp.py`` on
this controller's own recorded problems: 17 us per solve against ProxQP's 174 us and
quadprog's 83 us (which rejects a third of them as inconsistent), and bit-identical results
from run to run, which ProxQP's are not (so same scenario and seed would not give the same
log). With an earlier formulation ProxQP, updated in place, also returned infeasible points
after stance changes.
"""

from __future__ import annotations

import math
from typing import Any

import daqp
import numba
import numpy as np
from numpy.typing import NDArray

from fistool.control.daqp_c import DirectQP, daqp_library
from fistool.control.params import FRICTION_PYRAMIDS, BalanceGains
from fistool.errors import ParameterError
from fistool.kernel_entry import entry_on_first_call

FloatArray = NDArray[np.float64]
GRAVITY = 9.81
_FREE = 1e3  # "unbounded" for rows scaled to O(1)


def friction_pyramid(mu: float, shape: str, mu_cone: float | None = None) -> FloatArray:
    """Rows ``A`` with ``A F <= 0`` for a linearised friction cone.

    ``"square"``: ``(4, 3)``, ``|F_x|, |F_y| <= mu F_z`` (corners at ``sqrt(2) mu``).
    ``"inscribed"``: ``(8, 3)``, the octagon with its vertices on the cone ``|F_t| <= mu F_z``,
    so every force it admits sticks.
    ``"clipped"``: ``(8, 3)``, the square with its corners cut where its edges meet the cone
    ``|F_t| <= mu_cone F_z`` (the true friction coefficient, default ``mu``): the same
    fore-aft and lateral limits as the square, and nothing beyond the cone.
    """
    if shape == "square":
        return np.array([[1.0, 0, -mu], [-1.0, 0, -mu], [0, 1.0, -mu], [0, -1.0, -mu]])
    if shape == "clipped":
        R = mu if mu_cone is None else max(mu_cone, mu)
        # Diagonal face through the points where the edges |F_x| = mu meet the circle R (no cut
        # when the whole square lies inside it).
        cut = min((mu + math.sqrt(R * R - mu * mu)) / math.sqrt(2.0), math.sqrt(2.0) * mu)
        rows = [
            [math.cos(a), math.sin(a), -(mu if k % 2 == 0 else cut)]
            for k, a in ((k, k * math.pi / 4) for k in range(8))
        ]
        return np.array(rows)
    if shape != "inscribed":
        raise ParameterError("friction_pyramid", shape, " or ".join(FRICTION_PYRAMIDS))
    m = mu * math.cos(math.pi / 8)  # face distance of the octagon with vertices on the circle
    rows = [[math.cos(a), math.sin(a), -m] for a in (k * math.pi / 4 for k in range(8))]
    return np.array(rows)


@numba.njit(cache=True)
def friction_demand(fx: float, fy: float, friction_force: float) -> float:
    """The share of what friction gives all feet (``friction_force``, N) that a horizontal
    force ``(fx, fy)`` (N) asks, at most 1 (1 on frictionless ground): the signal on which the
    QP's horizontal weight rises and the body PD's attitude gains fall in a push."""
    if friction_force <= 0.0:
        return 1.0
    return min(math.hypot(fx, fy) / friction_force, 1.0)


@numba.njit(cache=True)
def _fill_problem(
    A: FloatArray,
    C: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    r: FloatArray,
    k: float,
    J_act: FloatArray,
    torque_factor: FloatArray,
    lo_b: FloatArray,
    hi_b: FloatArray,
    swing_joint: NDArray[np.bool_],
    tau_lo: FloatArray,
    tau_hi: FloatArray,
    gravity: FloatArray,
    inv_span: FloatArray,
    n_cone: int,
    wrench: FloatArray,
    scale: FloatArray,
    horizontal_weight: float,
    friction_force: float,
    reg: float,
    H: FloatArray,
    g: FloatArray,
) -> None:
    """The tick's QP, in place: moment rows of ``A`` (``r_i x F_i`` over the moment scale
    ``k``), torque rows of ``C``, every row bound, and the cost ``H = A'^T A' + reg I``,
    ``g = -A'^T b'`` of the wrench error, ``b' = wrench * scale`` and ``A'`` with its horizontal
    rows weighted as :meth:`ForceQP.solve` says."""
    for i in range(r.shape[0]):
        x, y, z = r[i, 0], r[i, 1], r[i, 2]
        c = 3 * i
        A[3, c], A[3, c + 1], A[3, c + 2] = 0.0, -z * k, y * k
        A[4, c], A[4, c + 1], A[4, c + 2] = z * k, 0.0, -x * k
        A[5, c], A[5, c + 1], A[5, c + 2] = -y * k, x * k, 0.0
    n, nj = J_act.shape
    for j in range(nj):
        f = torque_factor[j]
        for i in range(n):
            C[n_cone + j, i] = J_act[i, j] * f
    nb = lo_b.shape[0]
    for i in range(nb):  # not lo[:nb] = lo_b: see onset._liftoffs_tick
        lo[i] = lo_b[i]
        hi[i] = hi_b[i]
    for j in range(nj):
        if swing_joint[j]:  # a swing leg's joints: torque rows left free
            lo[nb + j], hi[nb + j] = -_FREE, _FREE
        else:
            lo[nb + j] = (tau_lo[j] - gravity[j]) * inv_span[j]
            hi[nb + j] = (tau_hi[j] - gravity[j]) * inv_span[j]
    # The horizontal force weighs `horizontal_weight` in walking, rising to 1 as the force
    # asked nears what friction gives all feet: a push needs that force before the attitude.
    kh = 1.0
    if horizontal_weight < 1.0:
        demand = friction_demand(wrench[0], wrench[1], friction_force)
        kh = (horizontal_weight + (1.0 - horizontal_weight) * demand) / horizontal_weight
    m = A.shape[0]
    As = np.empty_like(A)
    b = np.empty(m)
    for i in range(m):
        f = kh if i < 2 else 1.0
        b[i] = wrench[i] * scale[i] * f
        for c in range(n):
            As[i, c] = A[i, c] * f
    for a in range(n):
        acc = 0.0
        for i in range(m):
            acc += b[i] * As[i, a]
        g[a] = -acc
        for c in range(a, n):
            acc = 0.0
            for i in range(m):
                acc += As[i, a] * As[i, c]
            H[a, c] = acc
            H[c, a] = acc
        H[a, a] += reg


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
        self.leg_cols = leg_cols
        self.tau_span = np.maximum(np.asarray(tau_span, dtype=float), 1e-6)
        self.mg = mass_kg * GRAVITY
        self.gains = gains
        L = max(body_length_m, 0.1)
        n_legs = len(leg_cols)
        self.n_legs = n_legs
        n = 3 * n_legs
        nj = len(self.tau_span)
        self.n = n
        # A leg of fewer than three joints (Solo-8's, no abduction) pushes only in the span of
        # its Jacobian: a force along the rest asks no torque, so no torque makes it, and what
        # the ground gives there is the structure's passive reaction. The QP plans it as zero
        # (one equality row per missing direction) rather than count on it.
        self._short_legs = [(i, 3 - len(c)) for i, c in enumerate(leg_cols) if len(c) < 3]
        n_null = sum(k for _, k in self._short_legs)
        # Rows: friction pyramid (4 or 8 per leg), one per joint (torque limits), then the short
        # legs' missing directions. Normal-force limits are simple bounds on the unknowns.
        cone = friction_pyramid(mu * gains.friction_margin, gains.friction_pyramid, mu)
        nc = len(cone)
        self.n_cone = nc * n_legs
        self._null_row0 = self.n_cone + nj
        self.C = np.zeros((self.n_cone + nj + n_null, n))
        for i in range(n_legs):
            self.C[nc * i : nc * i + nc, 3 * i : 3 * i + 3] = cone
        self._torque_factor = -self.mg / self.tau_span
        # Wrench rows over m g (forces) and m g L (moments), so both weigh alike; the vertical
        # force weighs 3x, so body height is kept when the moments cannot all be met, and the
        # horizontal force gives way to the moments (BalanceGains.horizontal_force_weight).
        hw = gains.horizontal_force_weight
        self.scale = np.array([hw, hw, 3, 1 / L, 1 / L, 1 / L]) / self.mg
        self.friction_force = gains.friction_margin * mu * self.mg  # N, all feet together
        self.A = np.zeros((6, n))  # maps x = F / (m g) to the scaled wrench
        for i in range(n_legs):
            self.A[0:3, 3 * i : 3 * i + 3] = np.diag(self.scale[:3] * self.mg)
        self._moment_scale = self.scale[3] * self.mg
        self._reg = gains.regularization
        self._H = np.zeros((n, n))  # the cost, filled each tick
        self._g = np.zeros(n)
        self._sense = np.zeros(n + self.n_cone + nj + n_null, dtype=np.int32)
        self._lo = np.zeros(n + self.n_cone + nj + n_null)
        self._hi = np.zeros(n + self.n_cone + nj + n_null)
        self._inv_span = 1.0 / self.tau_span
        self.keep_problems = False  # benchmarks/bench_qp.py records every problem
        lib = daqp_library()
        self._direct = (
            DirectQP(lib, self._H, self._g, self.C, self._hi, self._lo, self._sense)
            if lib is not None
            else None
        )
        self._bounds: dict[tuple[bool, ...], Any] = {}
        self.last_iterations = 0
        self.solved = True
        self.failures = 0  # ticks where the QP found no solution (reported in the log)
        self._k_fill_problem = entry_on_first_call(self, "_k_fill_problem", _fill_problem)

    def _stance_bounds(
        self, stance: tuple[bool, ...]
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Simple bounds on the unknowns, cone-row bounds, and which joints belong to swing
        legs (their torque rows are left free), for one set of stance legs."""
        b = self._bounds.get(stance)
        if b is None:
            lo = np.full(self.n + self.n_cone, -_FREE)
            hi = np.full(self.n + self.n_cone, _FREE)
            hi[self.n :] = 0.0  # friction pyramid rows: <= 0
            joint_stance = np.zeros(len(self.tau_span), dtype=bool)
            for i, st in enumerate(stance):
                if st:
                    lo[3 * i + 2] = self.gains.fz_min_frac
                    hi[3 * i + 2] = self.gains.fz_max_frac
                    joint_stance[self.leg_cols[i]] = True
                else:  # swing: no force at all
                    lo[3 * i : 3 * i + 3] = 0.0
                    hi[3 * i : 3 * i + 3] = 0.0
            b = (lo, hi, ~joint_stance)
            self._bounds[stance] = b
        return b

    def _fill_null_rows(self, J_act: FloatArray, stance: tuple[bool, ...]) -> None:
        """Rows ``u . F_i = 0`` for each direction ``u`` a short leg's Jacobian misses (the
        left singular vectors beyond its rank); free on swing legs, whose forces are zero."""
        row = self._null_row0
        for i, k in self._short_legs:
            u = np.linalg.svd(J_act[3 * i : 3 * i + 3, self.leg_cols[i]])[0]  # (3, 3)
            bound = 0.0 if stance[i] else _FREE
            for d in range(3 - k, 3):
                self.C[row, 3 * i : 3 * i + 3] = u[:, d]
                self._lo[self.n + row], self._hi[self.n + row] = -bound, bound
                row += 1

    def solve(
        self,
        wrench: FloatArray,
        r: FloatArray,
        J_act: FloatArray,
        gravity: FloatArray,
        tau_lo: FloatArray,
        tau_hi: FloatArray,
        stance: tuple[bool, ...],
    ) -> FloatArray:
        """Forces minimising the wrench error under friction, normal-force and torque limits.

        Args:
            wrench: ``(6,)`` desired total force (N) and moment about the CoM (N m), world.
            r: ``(n_legs, 3)`` feet relative to the CoM, world, m.
            J_act: ``(3 n_legs, nj)`` foot Jacobians (feet in leg order, stacked) on the
                actuated joints, world-aligned; joint torques are ``g - J_act^T F``.
            gravity, tau_lo, tau_hi: ``(nj,)`` gravity torques and torque limits, actuated
                joint order.
            stance: per leg, whether it may push.
        """
        A, C, H, g = self.A, self.C, self._H, self._g
        lo_b, hi_b, swing_joint = self._stance_bounds(stance)
        self._k_fill_problem(
            A, C, self._lo, self._hi, r, self._moment_scale, J_act, self._torque_factor,
            lo_b, hi_b, swing_joint, tau_lo, tau_hi, gravity, self._inv_span, self.n_cone,
            wrench, self.scale, self.gains.horizontal_force_weight, self.friction_force,
            self._reg, H, g,
        )  # fmt: skip
        if self._short_legs:
            self._fill_null_rows(J_act, stance)
        lo, hi = self._lo, self._hi
        if self.keep_problems:
            self.last_problem = (H.copy(), g.copy(), C.copy(), lo.copy(), hi.copy())
        if self._direct is not None:
            exitflag, self.last_iterations = self._direct.solve()
            x = self._direct.x
        else:
            x, _, exitflag, info = daqp.solve(H, g, C, hi, lo, self._sense)
            self.last_iterations = int(info["iterations"])
        self.solved = exitflag > 0
        if not self.solved:
            self.failures += 1
        if not self.solved or not math.isfinite(sum(x.tolist())):  # (x.sum(): 5 us a tick)
            # No solution within the torque limits: share the weight evenly.
            k = max(sum(stance), 1)
            x = np.array([[0.0, 0.0, 1.0 / k if st else 0.0] for st in stance]).ravel()
        return self.mg * x.reshape(-1, 3)
