"""Gait metrics on synthetic contact sequences of known gaits (with and without jitter)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fistool.analysis.contacts import ContactParams, contact_events, steps_per_leg
from fistool.analysis.gait import classify, count_beats, segment_gait, strides

LEGS = ["LF", "RF", "LH", "RH"]
RATE = 500.0

GAITS = {
    # touchdown phase of each leg relative to LH, duty factor
    "lateral-sequence walk": ({"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75}, 0.75),
    "diagonal-sequence walk": ({"LH": 0.0, "RF": 0.25, "RH": 0.5, "LF": 0.75}, 0.75),
    "trot": ({"LH": 0.0, "RF": 0.0, "RH": 0.5, "LF": 0.5}, 0.55),
    "pace": ({"LH": 0.0, "LF": 0.0, "RH": 0.5, "RF": 0.5}, 0.55),
    "bound": ({"LH": 0.0, "RH": 0.0, "LF": 0.5, "RF": 0.5}, 0.4),
    "pronk": ({"LH": 0.0, "RH": 0.0, "LF": 0.0, "RF": 0.0}, 0.4),
    "three-beat": ({"LH": 0.0, "RF": 0.0, "RH": 0.45, "LF": 0.65}, 0.6),
}


def synthetic_state(phases, duty, period=0.6, duration=6.0, jitter=0.0, seed=0, stand=False):
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * RATE)) / RATE
    cols = {}
    for leg in phases:
        c = np.zeros(len(t), dtype=bool)
        if stand:
            c[:] = True
        else:
            k = 0
            while True:
                td = (k + phases[leg]) * period + rng.normal(0, jitter * period)
                if td > duration:
                    break
                lo = td + rng.normal(0, jitter * period) + duty * period
                c[(t >= td) & (t < lo)] = True
                k += 1
        cols[f"foot.{leg}.contact"] = c.astype(float)
        cols[f"foot.{leg}.surface"] = np.where(c, "ground", "")
    return pd.DataFrame(cols, index=pd.Index(t, name="t"))


@pytest.mark.parametrize("gait", list(GAITS))
@pytest.mark.parametrize("jitter", [0.0, 0.015])
def test_known_gaits_classify(gait, jitter):
    phases, duty = GAITS[gait]
    state = synthetic_state(phases, duty, jitter=jitter, seed=hash(gait) % 1000)
    ev = contact_events(state, ContactParams())
    st = strides(ev, LEGS)
    g = segment_gait(st, LEGS, 0.0, 6.0, ev)
    assert g["gait"] == gait, g["gait_counts"]
    beats = {
        "lateral-sequence walk": 4,
        "diagonal-sequence walk": 4,
        "three-beat": 3,
        "pronk": 1,
    }.get(gait, 2)
    assert g["beats"] == beats


def test_duty_factors_and_limb_phases_are_exact_without_jitter():
    phases, duty = GAITS["lateral-sequence walk"]
    state = synthetic_state(phases, duty, period=0.8, duration=8.0)
    ev = contact_events(state)
    st = strides(ev, LEGS)
    g = segment_gait(st, LEGS, 1.0, 7.0, ev)
    for leg in LEGS:
        assert g["duty_factor"][leg] == pytest.approx(0.75, abs=1 / (RATE * 0.8))
        assert g["limb_phase"][leg] == pytest.approx(phases[leg], abs=1.5 / (RATE * 0.8))
    assert g["footfall_order"] == "LH LF RH RF"
    inner = st[(st["start_s"] > 1) & (st["end_s"] < 7)]
    assert np.allclose(inner["period_s"], 0.8, atol=1 / RATE)


def test_standing_is_stand_and_takes_no_steps():
    state = synthetic_state(GAITS["trot"][0], 0.5, stand=True)
    ev = contact_events(state)
    assert steps_per_leg(ev, LEGS) == dict.fromkeys(LEGS, 0)
    assert segment_gait(strides(ev, LEGS), LEGS, 0, 6, ev)["gait"] == "stand"


def test_debouncing_merges_bounces_and_drops_brushes():
    t = np.arange(1000) / RATE
    c = np.zeros(1000)
    c[100:300] = 1
    c[305:400] = 1  # a 10 ms bounce: same stance
    c[600:605] = 1  # a 10 ms brush: no stance
    state = pd.DataFrame({"foot.LF.contact": c, "foot.LF.surface": ""}, index=pd.Index(t, name="t"))
    ev = contact_events(state, ContactParams(merge_gap_s=0.03, min_stance_s=0.03))
    assert len(ev) == 1
    assert ev.iloc[0]["touchdown_s"] == pytest.approx(0.2) and ev.iloc[0][
        "liftoff_s"
    ] == pytest.approx(0.8)


def test_beats_and_classes_on_phases_directly():
    assert count_beats([0.0, 0.02, 0.5, 0.52], 0.1) == 2
    assert count_beats([0.0, 0.25, 0.5, 0.75], 0.1) == 4
    assert count_beats([0.97, 0.02, 0.5, 0.5], 0.1) == 2  # wraps around
    assert classify({"LF": np.nan, "RF": 0.5, "LH": 0.0, "RH": 0.5}) == "irregular"


HEX = ["L1", "L2", "L3", "R1", "R2", "R3"]
HEXAPOD_GAITS = {
    # touchdown phase of each leg relative to L3, duty factor
    "tripod": ({"L1": 0.0, "R2": 0.0, "L3": 0.0, "R1": 0.5, "L2": 0.5, "R3": 0.5}, 0.55, 2),
    "tetrapod": (
        {"L3": 0.0, "R2": 0.0, "L2": 1 / 3, "R1": 1 / 3, "L1": 2 / 3, "R3": 2 / 3},
        0.7,
        3,
    ),
    "wave": (
        {"L3": 0.0, "L2": 1 / 6, "L1": 2 / 6, "R3": 3 / 6, "R2": 4 / 6, "R1": 5 / 6},
        5 / 6,
        6,
    ),
    "ripple": (
        {"L3": 0.0, "L2": 1 / 3, "L1": 2 / 3, "R3": 0.5, "R2": 5 / 6, "R1": 1 / 6},
        0.65,
        6,
    ),
}


@pytest.mark.parametrize("gait", list(HEXAPOD_GAITS))
@pytest.mark.parametrize("jitter", [0.0, 0.01])
def test_hexapod_gaits_classify(gait, jitter):
    phases, duty, beats = HEXAPOD_GAITS[gait]
    state = synthetic_state(phases, duty, period=0.9, duration=9.0, jitter=jitter, seed=7)
    ev = contact_events(state, ContactParams())
    g = segment_gait(strides(ev, HEX), HEX, 0.0, 9.0, ev)
    assert g["gait"] == gait, g["gait_counts"]
    assert g["beats"] == beats


def test_hexapod_strides_are_the_left_hind_legs_and_odd_gaits_irregular():
    from fistool.analysis.gait import classify_hexapod

    phases, duty, _ = HEXAPOD_GAITS["tripod"]
    ev = contact_events(synthetic_state(phases, duty, period=0.9, duration=9.0))
    st = strides(ev, HEX)
    assert (st["phase.L3"] == 0).all() and len(st) >= 8
    # Each side landing back to front a quarter stride apart (four beats) is no named gait.
    odd = {"L3": 0.0, "L2": 0.25, "L1": 0.5, "R3": 0.5, "R2": 0.75, "R1": 0.0}
    assert classify_hexapod(odd) == "irregular"
    assert classify_hexapod({**phases, "L1": np.nan}) == "irregular"
