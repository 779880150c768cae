"""Closed-loop behaviour: the baseline stands, trots and walks in place without falling."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from fistool.control.params import BalanceGains
from fistool.sim.runner import ScenarioRun
from fistool.sim.scenario import list_scenarios, load_scenario


class ListSink:
    def __init__(self) -> None:
        self.records: list[dict[str, Any]] = []
        self.meta: dict[str, Any] | None = None
        self.summary: dict[str, Any] | None = None
        self.mjcf = ""

    def start(self, meta, mjcf_xml, layout):
        self.meta, self.mjcf, self.layout = meta, mjcf_xml, layout

    def tick(self, t_s, record):
        # The record array is reused between ticks: keep a decoded copy, with the tick's time.
        self.records.append({**self.layout.unflatten(record), "t": t_s})

    def flush(self):
        pass

    def finish(self, summary):
        self.summary = summary


def _run(name, sets=(), **kw):
    sc, _, _ = load_scenario(name, list(sets), **kw)
    sink = ListSink()
    summary = ScenarioRun(sc).run(sink)
    return summary, sink


def _series(sink, f):
    return np.array([f(r) for r in sink.records])


# One test per scenario (not one looping over all): xdist spreads them over its workers, where
# the one test took 12-17 s on one worker, often the session's last.
@pytest.mark.parametrize("name", [name for name, _ in list_scenarios()])
def test_every_shipped_scenario_runs_a_second(name):
    summary, sink = _run(name, ["duration_s=1.0"])
    assert not summary.fell, name
    assert len(sink.records) == 500 and sink.summary is not None
    assert sink.mjcf.startswith("<mujoco")


def test_stand_holds_still():
    summary, sink = _run("stand", ["duration_s=2"])
    z = _series(sink, lambda r: r["base"]["pos"]["z"])
    assert not summary.fell and sum(summary.steps.values()) == 0
    assert np.ptp(z[250:]) < 0.005
    fz = _series(sink, lambda r: sum(f["force"]["z"] for f in r["foot"].values()))
    assert fz[-1] == pytest.approx(9.81 * 12.7, rel=0.1)  # the feet carry the robot's weight


@pytest.mark.parametrize("robot", ["go1", "anymal_c"])
def test_baseline_trot_tracks_speed_on_ground(robot):
    summary, sink = _run("trot", ["duration_s=5"], robot=robot)
    t = _series(sink, lambda r: r["t"])
    v = _series(sink, lambda r: r["base"]["v_over_surface"])
    assert not summary.fell
    assert np.mean(v[t > 2.5]) == pytest.approx(0.5, rel=0.1)
    assert min(summary.steps.values()) >= 6


def test_treadmill_trot_walks_in_place_while_the_belt_moves_its_feet():
    summary, sink = _run("treadmill-trot", ["duration_s=5"])
    t = _series(sink, lambda r: r["t"])
    x = _series(sink, lambda r: r["base"]["pos"]["x"])
    late = t > 2.5
    assert not summary.fell
    assert abs(x[late][-1] - x[late][0]) < 0.15  # holds its place over the world
    # Physically: a foot in contact moves backward with the belt.
    lf_x = _series(sink, lambda r: r["foot"]["LF"]["x"])
    lf_c = _series(sink, lambda r: r["foot"]["LF"]["contact"])
    dx = np.diff(lf_x) / 0.002
    both = (lf_c[1:] == 1) & (lf_c[:-1] == 1) & late[1:]
    assert np.median(dx[both]) == pytest.approx(-0.5, abs=0.05)
    v = _series(sink, lambda r: r["base"]["v_over_surface"])
    assert np.mean(v[late]) == pytest.approx(0.5, rel=0.1)
    assert summary.steps["LF"] >= 6


def test_same_scenario_and_seed_give_identical_records():
    sets = ["duration_s=1.5", "sensor_noise.joint_vel_rps=0.05"]
    a = _run("trot", sets, seed=3)[1].records
    b = _run("trot", sets, seed=3)[1].records
    c = _run("trot", sets, seed=4)[1].records
    assert a == b
    assert a != c


def test_a_large_push_is_a_fall_with_its_time_not_an_error():
    summary, _ = _run(
        "stand", ["duration_s=3", "pushes=[{t_s=1.0, impulse_Ns=[0, 60, 0], duration_s=0.1}]"]
    )
    assert summary.fell and summary.fall_time_s > 1.0 and summary.fall_reason
    assert summary.duration_s == pytest.approx(summary.fall_time_s, abs=0.01)


def test_push_is_logged_as_applied():
    _, sink = _run(
        "stand", ["duration_s=1.5", "pushes=[{t_s=1.0, impulse_Ns=[3, 0, 0], duration_s=0.1}]"]
    )
    fx = _series(sink, lambda r: r["ext"]["force"]["x"])
    assert fx.sum() * 0.002 == pytest.approx(3.0, rel=1e-6)
    vx = _series(sink, lambda r: r["base"]["vel"]["x"])
    assert vx[int(1.1 / 0.002)] > 0.1  # it moved


def test_leash_pulls_the_robot_along():
    summary, sink = _run(
        "trot",
        ["duration_s=5", "command=[]", "leash={rest_length_m=0.6, start_s=0.5, speed_mps=0.4}"],
    )
    x = _series(sink, lambda r: r["base"]["pos"]["x"])
    tension = _series(sink, lambda r: r["ext"]["leash_tension"])
    assert not summary.fell
    assert tension.max() > 1.0 and x[-1] - x[0] > 0.8


def test_injury_restricts_the_simulated_joint_range():
    sc, _, _ = load_scenario("stand", ["injury={leg='RH', half_range_rad=0.1}"])
    run = ScenarioRun(sc)
    leg = run.robot.leg("RH")
    for k, jn in enumerate(leg.joint_names):
        lo, hi = run.m.jnt_range[run.m.joint(jn).id]
        assert hi - lo <= 0.2 + 1e-9
        assert lo <= leg.q_standing[k] <= hi


def test_baseline_walk_steps_every_leg_evenly():
    summary, _ = _run(
        "trot", ["duration_s=4", "command=[{t_s=0.5, vx_mps=0.3}]"], controller="baseline-walk"
    )
    assert not summary.fell
    steps = summary.steps.values()
    assert min(steps) >= 3 and max(steps) - min(steps) <= 1  # no bounces counted as steps


def test_on_split_walkway_2_the_body_sways_towards_the_board_legs_and_stays_level():
    """The board legs (left) stand and the belt legs step one at a time, so every lift leaves
    three feet whose diagonal edge runs under the centre. The body sways left, into each
    triangle, ahead of the lift (``controller.balance.support_margin_frac``); aimed at the
    very edge (margin 0) it does not sway, and leans towards the swinging side: 0.0021 rad on
    average with Cheetah 3's 0.25 s swings, 0.0008 with the sway (0.0074 and 0.0040 with the
    softer attitude gains kp_att 200, kd_att 30; 0.05 without the sway before the QP let the
    horizontal force give way to the moments)."""
    lean = {}
    for margin in (0.2, 0.0):
        sets = [
            "duration_s=4",
            f"controller.balance.support_margin_frac={margin}",
            "controller.swing_time_s=0.25",
        ]
        summary, sink = _run("split-walkway-2", sets, robot="go1")
        assert not summary.fell and summary.steps["LF"] == summary.steps["LH"] == 0
        t = _series(sink, lambda r: r["t"])
        roll = _series(sink, lambda r: r["base"]["rpy"]["roll"])[t > 2]
        sway_y = _series(sink, lambda r: r["ctrl"]["sway_m"][1])[t > 2]
        lean[margin] = (float(roll.mean()), float(sway_y.mean()))
    assert lean[0.2][1] > 0.01 and abs(lean[0.0][1]) < 1e-3  # it sways left, by 1-2 cm
    assert lean[0.0][0] > 0.0015 and abs(lean[0.2][0]) < 0.6 * lean[0.0][0]


def test_a_sideways_push_on_a_standing_robot_is_caught_by_a_step():
    """Standing still, a sideways push moves no foot along its sweep, so U stays at 1 and no
    utility layer lifts a leg: go1 rolls over a 1 N s/kg push on four planted feet. Layer 0
    (the capture point outside the support) steps the legs that catch it."""
    push = "pushes=[{t_s=1.0, direction_deg=90, impulse_Ns_per_kg=1.0, duration_s=0.1}]"
    out = {}
    for on in (True, False):
        sets = ["duration_s=3", push, f"controller.utility.capture_step={str(on).lower()}"]
        summary, sink = _run("push-standing", sets, robot="go1")
        rule = _series(sink, lambda r: [r["ctrl"]["legs"][k]["rule"] for k in ("LF", "LH")])
        out[on] = summary.fell, sum(summary.steps.values()), bool((rule == 7).any())
    assert out[False] == (True, 0, False)
    fell, steps, captured = out[True]
    assert not fell and steps >= 2 and captured


def test_a_capture_step_is_quicker_than_a_swing():
    """The body falls while the catching foot is in the air: go1 standing, pushed sideways at
    2 N s/kg, rolls over before a whole swing lands and is caught by swings of 0.65."""
    push = "pushes=[{t_s=1.0, direction_deg=90, impulse_Ns_per_kg=2.0, duration_s=0.1}]"
    fell = {}
    for frac in (1.0, 0.65):
        sets = ["duration_s=3", push, f"controller.utility.capture_swing_frac={frac}"]
        summary, _ = _run("push-standing", sets, robot="go1")
        fell[frac] = summary.fell
    assert fell == {1.0: True, 0.65: False}


def test_a_diagonal_push_is_caught_with_the_diagonal_along_it_down():
    """Pushed at 45 deg (forward left), the catch lifts RF and LH: LF and RH, the diagonal
    along the push, stay down, LF ahead of the CoM to slow it. Lifting LF (nearest the capture
    point) with RH left a line across the push, and go1 fell at 1 N s/kg."""
    push = "pushes=[{t_s=1.0, direction_deg=45, impulse_Ns_per_kg=2.0, duration_s=0.1}]"
    summary, sink = _run("push-standing", ["duration_s=3", push], robot="go1")
    rule = _series(sink, lambda r: [r["ctrl"]["legs"][k]["rule"] for k in ("LF", "RF", "LH", "RH")])
    first = rule[np.flatnonzero((rule == 7).any(axis=1))[0]]
    assert first.tolist() == [1, 7, 7, 1] and not summary.fell


def test_the_pitch_integral_removes_the_leash_s_static_nose_down():
    """The leash pulls at a point above the CoM: a moment the body PD does not model, which it
    meets only with a static pitch error (go1, clocked trot: 0.0011 rad nose down; 0.005 with
    the softer attitude gains kp_att 200, 0.011 with the swings' pitch also unmodelled, before
    ``swing_reaction``). The integral of the pitch error, at kp_att over 0.5 s, takes it out."""
    mean = {}
    ki_on = BalanceGains().kp_att / 0.5
    for ki in (0.0, ki_on):
        sets = ["duration_s=4.5", f"controller.balance.ki_pitch={ki}"]
        summary, sink = _run("leash", sets, robot="go1")
        assert not summary.fell
        t = _series(sink, lambda r: r["t"])
        pitch = _series(sink, lambda r: r["base"]["rpy"]["pitch"])[t > 2.5]
        mean[ki] = float(pitch.mean())
    assert mean[0.0] > 0.0008 and abs(mean[ki_on]) < 0.2 * mean[0.0]


def test_utility_controller_walks_in_place_on_a_treadmill():
    sets = [
        "duration_s=6",
        "world.belts=[{name='belt', ramp_s=1.0, speed=[{t_s=0.5, speed_mps=0.5}]}]",
    ]
    summary, sink = _run("treadmill-trot", sets, robot="go1", controller="utility")
    assert not summary.fell
    assert min(summary.steps.values()) >= 5
    u = _series(sink, lambda r: r["ctrl"]["legs"]["LF"]["utility"])
    swing = _series(sink, lambda r: r["ctrl"]["legs"]["LF"]["swing"])
    # Clock-free: a leg lifts off when its utility has run low, not on a schedule.
    onsets = np.flatnonzero(np.diff(swing) > 0) + 1  # the ticks the swings began
    assert len(onsets) >= 4
    # Each onset: utility run low (layer 1, below U_bar as the attitude term moved it), or
    # the workspace limit (layer 4, rule 5).
    ub = _series(sink, lambda r: r["ctrl"]["legs"]["LF"]["utility_threshold"])
    rule = _series(sink, lambda r: r["ctrl"]["legs"]["LF"]["rule"])
    assert all(u[i] < ub[i] or rule[i] == 5 for i in onsets)
    assert all(0.0 <= ub[i] <= 0.575 for i in onsets if rule[i] != 5)


def test_utility_controller_keeps_the_board_leg_still_on_a_split_walkway():
    summary, _ = _run("split-walkway-1", ["duration_s=8"], robot="go1")
    assert not summary.fell
    assert summary.steps["LF"] <= 2  # on the board
    assert min(summary.steps["RF"], summary.steps["LH"], summary.steps["RH"]) >= 6  # on the belt


@pytest.mark.parametrize(
    ("attitude_gain", "gait_slow"), [(0.0, "three-beat"), (1.0, "trot")], ids=["paper", "attitude"]
)
def test_the_gait_at_low_marginal_utility_threshold_and_the_attitude_term(
    tmp_path, attitude_gain, gait_slow
):
    """go1 at U*_bar 0.6 (volumes): both trot at 0.6 m/s. Back at 0.3 m/s the paper's onset
    rule holds a diagonal partner (three beats, the paper's "half-trot", from the pairs locked
    about a quarter cycle apart), and the attitude term spaces the pairs half a cycle apart
    (a trot) with less roll. Nothing in the controller names a gait."""
    from fistool.analysis.report import analyze
    from fistool.log.record import run_and_log

    sets = [
        "duration_s=26",
        "world.belts=[{name='belt', ramp_s=1.0, speed=[{t_s=0.5, speed_mps=0.3}, "
        "{t_s=6.0, speed_mps=0.6}, {t_s=14.0, speed_mps=0.3}]}]",
        "sensor_noise.joint_pos_rad=0.0001",
        "controller.utility.marginal_utility_threshold=0.6",
        f"controller.utility.attitude_gain={attitude_gain}",
    ]
    log = tmp_path / "ramp.mcap"
    run_and_log("speed-ramp-mu60", sets, robot="go1", seed=1, out=log)
    s = analyze(log).summary
    assert not s["fell"]
    fast, slow = s["segments"][2], s["segments"][3]
    assert fast["walking_speed_mps"] == pytest.approx(0.6)
    assert slow["walking_speed_mps"] == pytest.approx(0.3)
    assert fast["gait"] == "trot" and fast["beats"] == 2
    assert slow["gait"] == gait_slow and slow["strides"] >= 8
    if attitude_gain > 0:
        phase = slow["limb_phase"]  # LF against LH: the other diagonal pair
        assert abs(phase["LF"] - 0.5) < 0.05 and slow["attitude"]["roll_p95_rad"] < 0.06


def test_a_robot_with_continuous_leg_joints_trots(tmp_path):
    # Pinocchio stores continuous joints as (cos, sin); fistool takes them as one angle over
    # one turn, so such a URDF walks unedited (it gave "hip height 0.0 m" before).
    import re

    from tests.conftest import QUAD, make_urdf

    text = make_urdf(QUAD, abduction=True).replace('type="revolute"', 'type="continuous"')
    urdf = tmp_path / "cont.urdf"
    urdf.write_text(re.sub(r'lower="[^"]*" upper="[^"]*" ', "", text))
    summary, sink = _run("trot", ["duration_s=4"], robot=str(urdf))
    v = _series(sink, lambda r: r["base"]["v_over_surface"])
    assert not summary.fell and min(summary.steps.values()) >= 5
    assert np.mean(v[len(v) // 2 :]) == pytest.approx(0.5, rel=0.25)


@pytest.mark.parametrize(("scenario", "robot"), [("split-walkway-1", "go1"), ("trot", "anymal_c")])
def test_the_run_and_its_analysis_count_the_same_steps(tmp_path, scenario, robot):
    # One definition of a step (fistool.sim.contacts): the run's summary, summary.json and a
    # suite's table cannot disagree (go1's board leg was 0 steps in one and 1 in the other).
    from fistool.analysis.report import analyze
    from fistool.log.record import run_and_log

    lr = run_and_log(scenario, ["duration_s=6"], robot=robot, out=tmp_path / "r.mcap")
    assert lr.summary.steps == analyze(lr.log_path).summary["steps"]
    assert sum(lr.summary.steps.values()) > 10


def test_solo8_trots_with_no_abduction_joint(tmp_path):
    """Solo-8's legs push only in their own planes. The clocked trot fell at 2 s while the QP
    planned sideways forces no torque makes (fistool.control.balance), and leaned 0.15 rad
    with leg utility before the horizontal force gave way to the moments."""
    from fistool.log.frames import load_frames
    from fistool.log.record import run_and_log

    lr = run_and_log("trot", ["duration_s=4"], robot="solo", out=tmp_path / "s.mcap")
    assert not lr.summary.fell and min(lr.summary.steps.values()) >= 8
    roll = load_frames(lr.log_path, topics=("/state",)).frames["/state"]["base.rpy.roll"]
    assert float(np.percentile(np.abs(roll), 95)) < 0.03


@pytest.mark.parametrize("controller", ["baseline-trot", "utility"])
def test_a_generated_hexapod_walks_half_a_metre_a_second(tmp_path, controller):
    """Its swings are Cheetah 3's scaled to its 0.12 m hips (0.12 s). With 0.25 s swings the
    utility run's stance tripod ran out of sweep while the other still swung, and it fell at
    0.4 m/s (the clocked tripod, its stance fixed at 0.3 s, kept up)."""
    from fistool.log.record import run_and_log
    from tests.robots import HEXAPOD, legged_urdf

    urdf = tmp_path / "hexapod.urdf"
    urdf.write_text(legged_urdf(HEXAPOD))
    sets = ["duration_s=4", "command=[{t_s=0.5, vx_mps=0.5}]", "controller.utility.fis_nodes_3d=8"]
    lr = run_and_log("trot", sets, robot=str(urdf), controller=controller, out=tmp_path / "h.mcap")
    assert not lr.summary.fell and min(lr.summary.steps.values()) >= 10
    assert lr.summary.distance_m > 1.3  # 0.5 m/s for 3.5 s, less the command's ramp


@pytest.mark.parametrize(
    ("controller", "gait"), [("baseline-trot", "tripod"), ("utility", "tripod")]
)
def test_a_generated_hexapod_walks_in_a_tripod(tmp_path, controller, gait):
    # A 3 kg hexapod (tests/robots.py) walks with the clocked tripod and with leg utility,
    # whose partners are its tripods; U stays in [0, 1] (it reached 5.98 before it was bounded).
    # Leg utility's gait was a tripod until the QP let the horizontal force give way to the
    # moments; then one tripod lifted whole and the other in two (its hind leg L3 0.15 s ahead
    # of L1 and R2, its sweep spent sooner): three beats, which no hexapod class fits. With the
    # stiffer attitude gains (kp_att 1000 against 200) both tripods lift whole again.
    from fistool.analysis.report import analyze
    from fistool.log.record import run_and_log
    from tests.robots import HEXAPOD, legged_urdf

    urdf = tmp_path / "hexapod.urdf"
    urdf.write_text(legged_urdf(HEXAPOD))
    sets = [
        "duration_s=5",
        "command=[{t_s=0.5, vx_mps=0.2}]",
        "controller.utility.fis_nodes_3d=8",  # a 6-leg mixed-volume tensor at 16 takes 5-9 s
    ]
    lr = run_and_log("trot", sets, robot=str(urdf), controller=controller, out=tmp_path / "h.mcap")
    assert not lr.summary.fell and min(lr.summary.steps.values()) >= 6
    rep = analyze(lr.log_path)
    walk = rep.summary["segments"][1]
    assert walk["gait"] == gait and walk["speed_mps"] == pytest.approx(0.2, rel=0.2)
    assert walk["beats"] == (2 if gait == "tripod" else 3)
    if controller == "utility":
        from fistool.log.frames import load_frames

        f = load_frames(lr.log_path, topics=("/state",)).frames["/state"]
        U = f[[c for c in f.columns if c.endswith(".utility") and c.startswith("ctrl.legs.")]]
        assert U.notna().any().all() and float(np.nanmax(U.to_numpy())) <= 1.0
        assert float(np.nanmin(U.to_numpy())) >= 0.0
