"""FFS: closed-form two-link leg, sign convention against Pinocchio's RNEA, variants."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from fistool import (
    ParameterError,
    feasible_force_set,
    feasible_force_sets,
    ffs_hrep,
    joint_torques,
    leg_sweep,
    load_robot,
    volume,
)
from fistool.geometry import contains, polygon_area
from fistool.robot import LegIK


def two_link_jacobian(l1: float, l2: float, q1: float, q2: float) -> np.ndarray:
    """(3, 2) Jacobian of foot = R_y(q1)(0,0,-l1) + R_y(q1+q2)(0,0,-l2), rows x, y, z."""
    c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q1 + q2), np.sin(q1 + q2)
    return np.array([[-l1 * c1 - l2 * c12, -l2 * c12], [0.0, 0.0], [l1 * s1 + l2 * s12, l2 * s12]])


def test_pinocchio_jacobian_of_planar_leg_matches_closed_form(planar_leg_urdf) -> None:  # type: ignore[no-untyped-def]
    r = load_robot(planar_leg_urdf, hip_height_m=0.3)
    leg = r.legs[0]
    ik = LegIK(r.model, leg)
    for q in ([0.3, -1.0], [-0.2, -0.5], [0.7, -2.0]):
        assert np.allclose(ik.jacobian(np.array(q)), two_link_jacobian(0.2, 0.2, *q), atol=1e-12)


@pytest.mark.parametrize(("q1", "q2"), [(0.4, -0.9), (-0.3, -1.4), (0.1, -0.4)])
def test_two_link_ffs_closed_form(q1: float, q2: float) -> None:
    l1, l2, tau = 0.25, 0.2, np.array([12.0, 18.0])
    J = two_link_jacobian(l1, l2, q1, q2)
    # Torque box mapped by -J^-T is a parallelogram symmetric about 0; Fz >= 0 keeps half of it.
    V = feasible_force_set(J, -tau, tau, mu=None, fz_max_N=1e6)
    assert polygon_area(V) == pytest.approx(
        0.5 * (2 * tau[0]) * (2 * tau[1]) / (l1 * l2 * abs(np.sin(q2)))
    )
    # With asymmetric limits, every corner -J^-T tau_c with Fz > 0 is a vertex.
    lo, hi = np.array([-5.0, -20.0]), np.array([15.0, 8.0])
    V = feasible_force_set(J, lo, hi, mu=None, fz_max_N=1e6)
    J2 = J[[0, 2]]
    for t in ([lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]):
        F = -np.linalg.solve(J2.T, np.array(t))
        if F[1] > 1e-9:
            assert np.min(np.linalg.norm(V - F, axis=1)) < 1e-9


def test_sign_convention_against_rnea_with_asymmetric_limits(go1) -> None:  # type: ignore[no-untyped-def]
    model = go1.model
    data = model.createData()
    leg = go1.leg("LF")
    lo, hi = np.array([-3.0, -25.0, -6.0]), np.array([20.0, 4.0, 30.0])
    s = leg_sweep(go1, leg, 9)
    fid = model.getFrameId(leg.foot_frame)
    for k in (2, 4, 6):
        q = pin.neutral(model)
        q[list(leg.q_idx)] = s.q[k]
        pin.framesForwardKinematics(model, data, q)
        J = s.jacobian[k]
        g = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))[list(leg.v_idx)]
        V = feasible_force_set(J, lo, hi, mu=None, fz_max_N=1e4, dims=3)
        for F in V:
            # F is the ground's force on the foot, applied at the foot point.
            p = data.oMf[fid].translation
            f_world = pin.Force(F, np.cross(p, F))
            fext = [pin.Force.Zero() for _ in range(model.njoints)]
            j = model.frames[fid].parentJoint
            fext[j] = data.oMi[j].actInv(f_world)
            tau = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv), fext)
            tau_leg = tau[list(leg.v_idx)] - g
            assert np.allclose(tau_leg, joint_torques(J, F), atol=1e-8)
            assert np.all(tau_leg >= lo - 1e-6) and np.all(tau_leg <= hi + 1e-6)
        # The opposite sign would violate the asymmetric limits for some vertex.
        assert any(
            np.any(-joint_torques(J, F) > hi + 1e-6) or np.any(-joint_torques(J, F) < lo - 1e-6)
            for F in V
        )


def test_batched_ffs_equals_cdd_per_node(go1) -> None:  # type: ignore[no-untyped-def]
    leg = go1.leg("RH")
    s = leg_sweep(go1, leg, 15)
    for dims in (2, 3):
        batch = feasible_force_sets(
            s.jacobian, leg.torque_lower, leg.torque_upper, 0.6, 500.0, dims
        )
        for J, Vb in zip(s.jacobian, batch, strict=True):
            Vc = feasible_force_set(J, leg.torque_lower, leg.torque_upper, 0.6, 500.0, dims)
            assert volume(Vb) == pytest.approx(volume(Vc), rel=1e-9)


def test_friction_unilaterality_and_cap(go1) -> None:  # type: ignore[no-untyped-def]
    leg = go1.leg("LF")
    J = leg_sweep(go1, leg, 5).jacobian[2]
    V = feasible_force_set(J, leg.torque_lower, leg.torque_upper, 0.4, 60.0)
    assert np.all(np.abs(V[:, 0]) <= 0.4 * V[:, 1] + 1e-9)
    assert np.all(V[:, 1] >= -1e-12) and V[:, 1].max() == pytest.approx(60.0)
    free = feasible_force_set(J, leg.torque_lower, leg.torque_upper, None, 60.0)
    assert polygon_area(free) > polygon_area(V)
    assert np.all(free[:, 1] >= -1e-12)
    assert contains(free, V).all()
    V3 = feasible_force_set(J, leg.torque_lower, leg.torque_upper, 0.4, 60.0, dims=3)
    assert np.all(np.abs(V3[:, :2]) <= 0.4 / np.sqrt(2) * V3[:, 2:3] + 1e-9)


def test_bad_parameters() -> None:
    J = two_link_jacobian(0.2, 0.2, 0.3, -1.0)
    for kw, name in (
        ({"mu": 0.0}, "mu"),
        ({"mu": -1.0}, "mu"),
        ({"fz_max_N": 0.0}, "fz_max_N"),
        ({"dims": 4}, "dims"),
    ):
        args = {"mu": 0.5, "fz_max_N": 100.0, "dims": 2} | kw
        with pytest.raises(ParameterError, match=name):
            ffs_hrep(J, -np.ones(2), np.ones(2), **args)
