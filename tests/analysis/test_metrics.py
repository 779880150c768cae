"""CoT, recovery and segments on synthetic logs with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fistool.analysis.contacts import contact_events
from fistool.analysis.cot import cost_of_transport
from fistool.analysis.recovery import RecoveryParams, recovery_metrics
from fistool.analysis.segments import command_segments, scenario_of
from fistool.sim.schedules import disturbances

RATE = 500.0


def _frame(duration, **cols):
    t = np.arange(int(duration * RATE)) / RATE
    return pd.DataFrame(
        {k: (v(t) if callable(v) else np.full(len(t), v)) for k, v in cols.items()},
        index=pd.Index(t, name="t"),
    )


def test_cost_of_transport_of_known_work_and_distance():
    # Joint 0 does +tau*w, joint 1 does -tau*w/2 (braking); 10 s at 0.5 m/s.
    state = _frame(
        10.0,
        **{
            "joint.tau.0": 4.0,
            "joint.qd.0": 2.0,
            "joint.tau.1": -1.0,
            "joint.qd.1": 4.0,
            "base.v_over_surface": 0.5,
        },
    )
    m = 12.0
    c = cost_of_transport(state, m, 0.0, 10.0)
    d = 0.5 * 10.0
    assert c["distance_m"] == pytest.approx(d, rel=1e-3)
    assert c["abs"] == pytest.approx((8.0 + 4.0) * 10.0 / (m * 9.81 * d), rel=1e-3)
    assert c["positive"] == pytest.approx(8.0 * 10.0 / (m * 9.81 * d), rel=1e-3)
    still = _frame(2.0, **{"joint.tau.0": 1.0, "joint.qd.0": 1.0, "base.v_over_surface": 0.0})
    assert cost_of_transport(still, m, 0, 2)["abs"] is None  # no distance: undefined


def _standing_frame(vx, z):  # type: ignore[no-untyped-def]
    """10 s of a level base at height ``z`` over one foot, moving at ``vx(t)`` (no command)."""
    return _frame(
        10.0,
        **{
            "base.vel.x": vx,
            "base.vel.y": 0.0,
            "cmd.vx": 0.0,
            "cmd.vy": 0.0,
            "base.rpy.yaw": 0.0,
            "base.rpy.roll": 0.0,
            "base.rpy.pitch": 0.0,
            "base.pos.x": 0.0,
            "base.pos.y": 0.0,
            "base.pos.z": z,
            "foot.LF.contact": 1.0,
            "foot.LF.x": 0.0,
            "foot.LF.y": 0.0,
            "foot.LF.surface": "ground",
        },
    )


def test_recovery_time_of_an_exponential_decay():
    A, tau, band, td = 0.8, 0.4, 0.15, 2.0

    def vx(t):
        return np.where(t >= td, A * np.exp(-(t - td) / tau), 0.0)

    z = 0.3
    state = _standing_frame(vx, z)
    ev = contact_events(state)
    r = recovery_metrics(
        state,
        ev,
        {"kind": "push", "t_s": td, "description": ""},
        None,
        RecoveryParams(band_mps=band, hold_s=0.5),
    )
    # Judged on the error averaged over a centred 0.5 s window: past td + 0.25 s that is the
    # decay times sinh(x) / x, x = 0.25 / tau.
    x = 0.25 / tau
    assert r["recovered"]
    assert r["time_s"] == pytest.approx(tau * np.log(A * np.sinh(x) / x / band), abs=0.003)
    assert r["peak_velocity_error_mps"] == pytest.approx(A, rel=1e-6)
    assert r["capture_point_excursion_m"] == pytest.approx(A * np.sqrt(z / 9.81), rel=1e-6)
    assert r["steps"] == 0 and not r["fell"]


def test_a_belt_start_is_judged_once_its_drag_has_peaked():
    # The body is still while the belt ramps (0.5-1.5 s), then dragged back and recovers: the
    # recovery is timed from the start, past the peak, not at the first quiet moment (0.00 s).
    t_d, t_e, tau = 0.5, 1.5, 0.3

    def vx(t):
        return np.where(t >= 2.0, -0.6 * np.exp(-(t - 2.0) / tau) * (t - 2.0) / tau * np.e, 0.0)

    state = _standing_frame(vx, 0.3)
    belt = {"kind": "belt start", "t_s": t_d, "effective_s": t_e, "description": ""}
    r = recovery_metrics(state, contact_events(state), belt, None, RecoveryParams(hold_s=0.5))
    assert r["recovered"] and 1.6 < r["time_s"] < 3.0
    assert r["peak_velocity_error_mps"] == pytest.approx(0.6, rel=1e-3)
    # A gait's within-stride swing (0.2 m/s at 2 Hz, over a 0.15 m/s band) is no disturbance.
    swing = _standing_frame(lambda t: 0.2 * np.sin(2 * np.pi * 2.0 * t), 0.3)
    r = recovery_metrics(swing, contact_events(swing), belt, None, RecoveryParams(hold_s=0.5))
    assert r["recovered"] and r["time_s"] < 1.5


def test_segments_and_disturbances_from_parameters():
    params = {
        "command": [{"t_s": 0.5, "vx_mps": 0.3, "vy_mps": 0.0, "yaw_rate_rps": 0.0}],
        "command_ramp_s": 0.5,
        "world": {
            "belts": [
                {
                    "name": "belt",
                    "ramp_s": 1.0,
                    "speed": [{"t_s": 5.0, "speed_mps": 0.4}, {"t_s": 8.0, "speed_mps": 0.0}],
                }
            ]
        },
        "pushes": [{"t_s": 3.0, "impulse_Ns": [1, 0, 0], "duration_s": 0.1, "frame": "body"}],
    }
    sc = scenario_of(params)  # the log's params, read back with the simulator's schema
    segs = command_segments(sc, 10.0, settle_s=1.0)
    assert [(s.start_s, s.end_s) for s in segs] == [(0.0, 0.5), (0.5, 5.0), (5.0, 8.0), (8.0, 10.0)]
    assert segs[1].walking_speed_mps == 0.3 and segs[2].walking_speed_mps == pytest.approx(0.7)
    assert segs[2].settled_s == pytest.approx(5.0 + 1.0 + 1.0)
    kinds = [d.kind for d in disturbances(sc, 10.0)]
    assert kinds == ["push", "belt start", "belt stop"]
    # Each with the time it has fully acted by: the push's end, the belt ramp's end.
    assert [d.effective_s for d in disturbances(sc, 10.0)] == [3.1, 6.0, 9.0]
    # Named for a reader: the belt called "belt" read "belt belt: 0.0 -> 0.4 m/s".
    assert disturbances(sc, 10.0)[1].description == "belt start (belt): 0 -> 0.4 m/s"


def test_attitude_excursions_of_a_sinusoidal_roll():
    """|A sin(w t)| sampled over whole periods: its q-quantile is A sin(q pi / 2)."""
    from fistool.analysis.attitude import attitude_excursions

    t = np.arange(0.0, 10.0, 0.001)
    A = 0.2
    state = pd.DataFrame(
        {"base.rpy.roll": A * np.sin(2 * np.pi * t), "base.rpy.pitch": -0.05 + 0 * t}, index=t
    )
    a = attitude_excursions(state, 2.0, 8.0)
    assert a["roll_p95_rad"] == pytest.approx(A * np.sin(0.95 * np.pi / 2), rel=1e-3)
    assert a["roll_max_rad"] == pytest.approx(A, rel=1e-6)
    assert a["pitch_max_rad"] == pytest.approx(0.05) and a["pitch_p95_rad"] == pytest.approx(0.05)
    assert attitude_excursions(state, 20.0, 30.0)["roll_max_rad"] is None
