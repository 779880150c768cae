"""Closed-loop speed: a go1 trot with logging against raw ``mj_step`` of the same model.

Both in one process: first raw ``mj_step`` of the very model the scenario compiles (same
substeps, zero torques: the robot slumps, contacts and all), then the full loop (contacts,
state, controller, disturbances, log record, MCAP writer). Prints simulated seconds per wall
second of each, their ratio, and where the loop's time goes (from a second run with timers
patched in, which cost a few per cent of a tick; the ratio is from the untimed run).
Both controllers: the clocked baseline trot, then the utility controller (areas and volumes),
each against the same raw ``mj_step``. Start-up (model, tables, kernels) is not in the loop's
time. Raw and closed loop alternate in three rounds; the ratio is their median. Run:
``python benchmarks/bench_sim.py [SECONDS] [baseline|utility]`` (default 60, both).
"""

from __future__ import annotations

import collections
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco


def raw_throughput(seconds: float) -> float:
    from fistool.sim.runner import ScenarioRun
    from fistool.sim.scenario import load_scenario

    sc, _, _ = load_scenario("trot", [f"duration_s={seconds}"])
    run = ScenarioRun(sc)
    m, d = run.m, run.d
    n = int(seconds * sc.rates.control_hz)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d, run.nsub)
    return seconds / (time.perf_counter() - t0)


def untimed_loop(seconds: float, controller: str) -> float:
    """The closed loop's simulated seconds per wall second with nothing patched in (the
    breakdown's timers cost about a microsecond a call, a few per cent of a tick)."""
    from fistool.log.record import run_and_log

    with tempfile.TemporaryDirectory() as tmp:
        kind = "baseline-trot" if controller == "baseline" else "utility"
        r = run_and_log(
            "trot", [f"duration_s={seconds}"], controller=kind, out=Path(tmp) / "b.mcap"
        )
    return r.summary.realtime_factor


def closed_loop(seconds: float, controller: str) -> tuple[float, dict[str, float], float]:
    import fistool.sim.runner as runner
    from fistool.control.balance import ForceQP
    from fistool.control.controller import Controller
    from fistool.control.gait import ClockedScheduler
    from fistool.control.kinematics import Kinematics
    from fistool.control.utility import UtilityScheduler
    from fistool.log.record import run_and_log
    from fistool.log.writer import McapSink
    from fistool.sim.record import TickRecorder

    acc: collections.Counter[str] = collections.Counter()
    patched: list[tuple[object, str, object]] = []

    def timed(obj: object, name: str, label: str) -> None:
        f = getattr(obj, name)
        patched.append((obj, name, f))

        def w(*a, **k):  # noqa: ANN002, ANN003, ANN202
            t = time.perf_counter()
            r = f(*a, **k)
            acc[label] += time.perf_counter() - t
            return r

        setattr(obj, name, w)

    timed(Controller, "step", "controller (total)")
    timed(Kinematics, "update", "  kinematics (Pinocchio)")
    timed(ForceQP, "solve", "  balance QP (DAQP + setup)")
    for sched in (ClockedScheduler, UtilityScheduler):
        timed(sched, "liftoffs", "  gait: lift-off decisions")
        timed(sched, "touchdown_targets", "  gait: touchdown targets")
    timed(runner.ScenarioRun, "contacts", "contacts and forces")
    timed(runner.ScenarioRun, "state", "state for the controller")
    timed(TickRecorder, "record", "log record")
    timed(McapSink, "tick", "MCAP write")
    timed(McapSink, "flush", "MCAP flush (compression)")
    step = mujoco.mj_step

    def mj_step(*a):  # noqa: ANN002, ANN202
        t = time.perf_counter()
        step(*a)
        acc["mj_step"] += time.perf_counter() - t

    runner.mujoco.mj_step = mj_step  # type: ignore[attr-defined]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            kind = "baseline-trot" if controller == "baseline" else "utility"
            r = run_and_log(
                "trot", [f"duration_s={seconds}"], controller=kind, out=Path(tmp) / "b.mcap"
            )
            size = (Path(tmp) / "b.mcap").stat().st_size
    finally:
        # Unpatched again: the next controller's untimed rounds ran with these timers in.
        runner.mujoco.mj_step = step  # type: ignore[attr-defined]
        for obj, name, f in reversed(patched):
            setattr(obj, name, f)
    wall = r.summary.wall_s
    shares = {k: v / wall for k, v in acc.items()}
    top = sum(v for k, v in acc.items() if not k.startswith(" "))
    shares["runner loop (rest)"] = (wall - top) / wall
    return r.summary.realtime_factor, shares, size / 1e6


#: Raw and closed-loop runs alternate in this many rounds, each of SECONDS / ROUNDS: a shared
#: machine's speed drifts by tens of per cent within a minute, and a ratio of two runs far
#: apart in time measures the drift as much as the code. Six rounds: with three, one slow
#: round moved the median ratio by a quarter (rounds 17.8, 18.4 and 30.2 % in one sitting).
ROUNDS = 6


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    which = sys.argv[2:] or ["baseline", "utility"]
    part = seconds / ROUNDS
    for controller in which:
        untimed_loop(1.0, controller)  # warm-up: numba loads its cached kernels on first call
        raws, loops = [], []
        for _ in range(ROUNDS):
            raws.append(raw_throughput(part))
            loops.append(untimed_loop(part, controller))
        ratios = sorted(lo / ra for lo, ra in zip(loops, raws, strict=True))
        raw, loop = statistics.median(raws), statistics.median(loops)
        timed, shares, mb = closed_loop(seconds, controller)
        print(
            f"raw mj_step:  {raw:6.1f} simulated s per wall s (1 kHz physics, median of {ROUNDS})"
        )
        print(
            f"{controller + ':':13s} {loop:6.1f} simulated s per wall s ({seconds:.0f} s go1 trot "
            f"in {ROUNDS} parts, 500 Hz control, MCAP log {mb:.1f} MB = "
            f"{mb * 60 / seconds:.1f} MB/min)"
        )
        print(
            f"ratio:        {statistics.median(ratios) * 100:6.1f} % of raw mj_step throughput "
            f"(median of the rounds: {', '.join(f'{r * 100:.1f}' for r in ratios)} %; "
            f"fastest loop over fastest raw: {max(loops) / max(raws) * 100:.1f} %)"
        )
        print(f"where the loop's time goes (a second run, timed: {timed:.1f} sim-s/s):")
        top = sorted(shares.items(), key=lambda kv: -kv[1] if not kv[0].startswith(" ") else 0)
        for k, v in top:
            print(f"  {k:32s} {v * 100:5.1f} %")


if __name__ == "__main__":
    main()
