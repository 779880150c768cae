"""Golden payloads: a short run's logged messages, byte for byte, against hashes kept in the repo.

A speed-up must not change what a run does: the same scenario and seed log the same bytes. The
hashes in ``golden_payloads.json`` change only in a commit that says why (a behaviour change
meant as one); regenerate them with ``python tests/log/test_golden.py``.

Three runs of 0.6 simulated s (300 ticks): the baseline trot on go1 (balance QP, Raibert
steps, MuJoCo contacts) and the utility controller with 3D volumes on go1 (FIS tables,
compiled onset kernels), with sensor noise so the seeded RNG is in the path; and a sideways
push with lateral balance gains, whose position error is clipped (the leash's branches).
Every ``/state`` and ``/tf`` message is hashed with its log time, in order.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

GOLDEN = Path(__file__).with_name("golden_payloads.json")
RUNS = {
    "trot-go1-baseline": ("trot", ["duration_s=0.6", "sensor_noise.joint_pos_rad=0.0001"]),
    "ramp-go1-utility-3d": (
        "speed-ramp-mu60",
        ["duration_s=0.6", "sensor_noise.joint_pos_rad=0.0001"],
    ),
    # A sideways push that drives the position error past its clip, with lateral gains of
    # their own: the balance branches the two runs above never take.
    "push-go1-baseline-lateral": (
        "trot",
        [
            "duration_s=0.6",
            "pushes=[{t_s=0.1, duration_s=0.1, impulse_Ns_per_kg=1.0, direction_deg=90}]",
            "controller.balance.kp_lateral=20.0",
            "controller.balance.kd_lateral=12.0",
        ],
    ),
}


def payload_digest(log: Path) -> dict[str, object]:
    """sha256 over every message's topic, log time and bytes, in file order; and counts."""
    h = hashlib.sha256()
    counts: dict[str, int] = {}
    with open(log, "rb") as f:
        for _, channel, msg in make_reader(f).iter_messages(log_time_order=False):
            h.update(channel.topic.encode() + b"\0" + msg.log_time.to_bytes(8, "little"))
            h.update(len(msg.data).to_bytes(4, "little") + msg.data)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return {"sha256": h.hexdigest(), "messages": counts}


def digests(tmp: Path) -> dict[str, dict[str, object]]:
    from fistool.log.record import run_and_log

    out = {}
    for name, (scenario, sets) in RUNS.items():
        log = tmp / f"{name}.mcap"
        run_and_log(scenario, sets, robot="go1", seed=7, out=log)
        out[name] = payload_digest(log)
    return out


@pytest.mark.parametrize("name", sorted(RUNS))
def test_a_short_run_logs_the_recorded_payloads(name: str, tmp_path: Path) -> None:
    from fistool.log.record import run_and_log

    want = json.loads(GOLDEN.read_text())[name]
    scenario, sets = RUNS[name]
    log = tmp_path / f"{name}.mcap"
    run_and_log(scenario, sets, robot="go1", seed=7, out=log)
    got = payload_digest(log)
    assert got["messages"] == want["messages"]
    assert got["sha256"] == want["sha256"], (
        f"{name}: the logged payloads changed. If the change of behaviour is meant, regenerate "
        "with `python tests/log/test_golden.py` and say why in the commit."
    )


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        GOLDEN.write_text(json.dumps(digests(Path(d)), indent=2, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}", file=sys.stderr)
