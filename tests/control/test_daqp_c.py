"""DAQP called through its C entry point gives what ``daqp.solve`` gives, to the bit."""

from __future__ import annotations

import daqp
import numpy as np
import pytest

from fistool.control import daqp_c
from fistool.control.balance import BalanceGains, ForceQP
from fistool.control.controller import Controller
from fistool.control.daqp_c import DirectQP, daqp_library
from fistool.robot import load_robot
from tests.control.standing import standing_state

LIB = daqp_library()
pytestmark = pytest.mark.skipif(
    LIB is None, reason="the installed DAQP's ABI is not one fistool.control.daqp_c knows"
)


def _problem(rng: np.random.Generator, n: int, m_rows: int, feasible: bool):
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    f = rng.normal(size=n)
    A = rng.normal(size=(m_rows, n))
    hi = np.concatenate([np.full(n, 2.0), rng.uniform(0.1, 1.0, m_rows)])
    lo = np.concatenate([np.full(n, -2.0), -rng.uniform(0.1, 1.0, m_rows)])
    if not feasible:  # a row asked to be at least 1 and at most -1
        lo[n], hi[n] = 1.0, -1.0
    return H, f, A, hi, lo, np.zeros(n + m_rows, dtype=np.intc)


@pytest.mark.parametrize("feasible", [True, False])
def test_the_direct_call_solves_as_the_wrapper_does(feasible):
    rng = np.random.default_rng(3)
    H, f, A, hi, lo, sense = _problem(rng, 6, 9, feasible)
    direct = DirectQP(LIB, H, f, A, hi, lo, sense)
    for _ in range(20):  # one solver refilled in place, as the balance QP does each tick
        H[:], f[:], A[:] = _problem(rng, 6, 9, feasible)[:3]
        x, _, flag, info = daqp.solve(H, f, A, hi, lo, sense.copy())
        got_flag, got_iter = direct.solve()
        assert (got_flag, got_iter) == (flag, info["iterations"])
        assert (flag > 0) == feasible
        if feasible:
            np.testing.assert_array_equal(direct.x, x)


def test_an_unknown_daqp_version_falls_back_to_the_wrapper(monkeypatch):
    monkeypatch.setattr(daqp_c.metadata, "version", lambda name: "99.0.0")
    assert daqp_library() is None


def test_arrays_the_structs_cannot_point_at_are_refused():
    H, f, A, hi, lo, sense = _problem(np.random.default_rng(0), 3, 2, True)
    with pytest.raises(ValueError, match="sense"):
        DirectQP(LIB, H, f, A, hi, lo, sense.astype(np.int64))
    with pytest.raises(ValueError, match="A must be a C-contiguous"):
        DirectQP(LIB, H, f, np.asfortranarray(np.ones((3, 3))), hi, lo, sense)


def test_the_balance_qp_gives_the_same_forces_either_way():
    robot = load_robot("go1")
    c = Controller(robot)
    kin, tau_lo, tau_hi = c.kin, c.tau_lo, c.tau_hi
    kin.update(standing_state(robot))
    qp = ForceQP(
        robot.mass_kg, robot.mu, BalanceGains(), 0.2, kin.leg_cols, 0.5 * (tau_hi - tau_lo)
    )
    assert qp._direct is not None
    rng = np.random.default_rng(1)
    for stance in [(True,) * 4, (True, False, False, True), (False, True, True, False)]:
        for _ in range(5):
            wrench = np.array([0, 0, qp.mg, 0, 0, 0]) + rng.normal(scale=[20, 20, 30, 3, 3, 1])
            args = (wrench, kin.foot_rel_com, kin.J_act, kin.gravity, tau_lo, tau_hi, stance)
            direct = qp.solve(*args)
            saved, qp._direct = qp._direct, None
            wrapped = qp.solve(*args)
            qp._direct = saved
            np.testing.assert_array_equal(direct, wrapped)
