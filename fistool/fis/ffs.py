"""Feasible Force Sets (Sec. II-A, eq. 1-4).

Convention, used throughout fistool: **F is the force the ground exerts on the foot**, world-aligned
(with the base level, world = base axes). With the leg's own inertia and gravity neglected (the
paper's "minimal inertial effects"), the joint torques that hold it are ``tau = -J^T F``, so the
full static relation is ``tau = g(q) - J^T F`` (checked against Pinocchio's RNEA in the tests).

2D sets live in the sagittal plane, ``F = (Fx, Fz)``; 3D sets are ``F = (Fx, Fy, Fz)``.
The H-representation ``P F <= b`` stacks:

* torque limits ``tau_lo <= -J^T F <= tau_hi`` (2 n rows),
* the linearised friction cone: ``|Fx| <= mu Fz`` in 2D; in 3D the pyramid inscribed in the cone,
  ``|Fx|, |Fy| <= mu / sqrt(2) Fz`` (omitted for the actuation-only variant, ``mu=None``),
* unilaterality ``Fz >= 0`` (always, also without friction), and
* an explicit cap ``Fz <= fz_max_N``: near a straight knee the torque limits do not bound the force
  along the leg, and the cap keeps the set bounded. Nodes where that happens are reported singular.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fistool.errors import ParameterError
from fistool.geometry import hrep_to_vrep, vertices_2d_batched, vertices_3d_batched

FloatArray = NDArray[np.float64]


def joint_torques(J: FloatArray, F: FloatArray) -> FloatArray:
    """Joint torques ``-J^T F`` that hold a ground force ``F`` on the foot (gravity excluded).

    Args:
        J: ``(3, n)`` translational foot Jacobian on the leg joints, world-aligned.
        F: ``(3,)`` force of the ground on the foot, world-aligned, N.

    Returns:
        ``(n,)`` joint torques, N m.
    """
    return -np.asarray(J).T @ np.asarray(F)


def _task_jacobian(J: FloatArray, dims: int) -> FloatArray:
    """``(..., d, n)`` rows of J for the force components of a ``dims``-D set (x,z or x,y,z)."""
    if dims == 2:
        return J[..., [0, 2], :]
    if dims == 3:
        return J
    raise ParameterError("dims", dims, "2 (sagittal Fx, Fz) or 3 (Fx, Fy, Fz)")


def ffs_hrep(
    J: FloatArray,
    torque_lower: FloatArray,
    torque_upper: FloatArray,
    mu: float | None,
    fz_max_N: float,
    dims: int = 2,
) -> tuple[FloatArray, FloatArray]:
    """H-representation ``P F <= b`` of the FFS at one or many leg configurations.

    Args:
        J: ``(3, n)`` or ``(B, 3, n)`` translational foot Jacobians, world-aligned.
        torque_lower, torque_upper: ``(n,)`` joint torque limits, N m.
        mu: friction coefficient (> 0), or ``None`` for the actuation-only set.
        fz_max_N: cap on the normal force, N (> 0).
        dims: 2 (sagittal) or 3.

    Returns:
        ``P`` of shape ``(..., m, dims)`` and ``b`` of shape ``(..., m)``.
    """
    if mu is not None and not mu > 0:
        raise ParameterError("mu", mu, "a friction coefficient > 0 (or friction off)")
    if not fz_max_N > 0:
        raise ParameterError("fz_max_N", fz_max_N, "a normal force cap > 0 N")
    J = np.asarray(J, dtype=float)
    Jt = _task_jacobian(J, dims)  # (..., d, n)
    JT = np.swapaxes(Jt, -1, -2)  # (..., n, d)
    lo = np.asarray(torque_lower, dtype=float)
    hi = np.asarray(torque_upper, dtype=float)
    batch = JT.shape[:-2]
    rows = [-JT, JT]
    rhs = [np.broadcast_to(hi, batch + hi.shape), np.broadcast_to(-lo, batch + lo.shape)]
    z = np.zeros(dims)
    z[-1] = 1.0
    extra = [-z, z]
    extra_b = [0.0, fz_max_N]
    if mu is not None:
        k = mu if dims == 2 else mu / np.sqrt(2.0)
        for axis in range(dims - 1):
            for sgn in (1.0, -1.0):
                r = -k * z
                r[axis] = sgn
                extra.append(r)
                extra_b.append(0.0)
    E = np.broadcast_to(np.array(extra), batch + (len(extra), dims))
    Eb = np.broadcast_to(np.array(extra_b), batch + (len(extra),))
    P = np.concatenate(rows + [E], axis=-2)
    b = np.concatenate(rhs + [Eb], axis=-1)
    return P, b


def feasible_force_set(
    J: FloatArray,
    torque_lower: FloatArray,
    torque_upper: FloatArray,
    mu: float | None,
    fz_max_N: float,
    dims: int = 2,
) -> FloatArray:
    """Vertices of the FFS at one configuration, with cddlib (the reference path).

    Returns:
        ``(V, dims)`` vertices, GRF on the foot, world-aligned, N; CCW in 2D.
    """
    P, b = ffs_hrep(J, torque_lower, torque_upper, mu, fz_max_N, dims)
    return hrep_to_vrep(P, b)


def feasible_force_sets(
    J: FloatArray,
    torque_lower: FloatArray,
    torque_upper: FloatArray,
    mu: float | None,
    fz_max_N: float,
    dims: int = 2,
) -> list[FloatArray]:
    """Vertices of the FFS at B configurations at once (the batched path precompute uses).

    Args:
        J: ``(B, 3, n)`` translational foot Jacobians, world-aligned.

    Returns:
        B arrays of ``(V_k, dims)`` vertices, N; CCW in 2D.
    """
    P, b = ffs_hrep(J, torque_lower, torque_upper, mu, fz_max_N, dims)
    if dims == 2:
        return vertices_2d_batched(P, b)
    return vertices_3d_batched(P, b)


def fz_cap_active(vertices: FloatArray, fz_max_N: float, rtol: float = 1e-9) -> bool:
    """Whether the normal-force cap shapes the set (a vertex lies on ``Fz = fz_max_N``)."""
    V = np.asarray(vertices)
    return bool(len(V) and V[:, -1].max() >= fz_max_N * (1 - rtol))
