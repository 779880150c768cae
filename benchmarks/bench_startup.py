"""Start-up of a utility run (robot, FIS tables, controller; not Python imports), cold and warm.

    python benchmarks/bench_startup.py [ROBOT ...]

Cold: an empty FIS table cache (the tables are built and stored); warm: the same run again
(the tables are loaded). Both in this process, after every import and numba compilation has
been paid once, so the figures are the start-up a user sees on the second run of a session.
Also checks that a warm run logs exactly what the cold one did.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

import numpy as np

os.environ["FISTOOL_CACHE_DIR"] = tempfile.mkdtemp(prefix="fistool-cache-")

from fistool.sim.runner import ScenarioRun  # noqa: E402
from fistool.sim.scenario import load_scenario  # noqa: E402


class Collect:
    def __init__(self) -> None:
        self.ticks: list[tuple[float, bytes]] = []

    def start(self, meta: dict, mjcf: str, layout: object) -> None: ...

    def tick(self, t: float, record: np.ndarray) -> None:
        # Copied now, as the MCAP sink encodes it: the runner reuses the record's array.
        self.ticks.append((t, record.tobytes()))

    def flush(self) -> None: ...

    def finish(self, summary: dict) -> None: ...


def startup(robot: str, dims: int) -> float:
    sc, _, _ = load_scenario(
        "trot",
        ["controller.kind=utility", f"controller.utility.utility_dims={dims}", "duration_s=1"],
        robot=robot,
    )
    t0 = time.perf_counter()
    ScenarioRun(sc)
    return time.perf_counter() - t0


def logged(robot: str) -> list:
    sc, _, _ = load_scenario("trot", ["controller.kind=utility", "duration_s=2"], robot=robot)
    sink = Collect()
    ScenarioRun(sc).run(sink)
    return sink.ticks


def main() -> None:
    robots = sys.argv[1:] or ["go1", "anymal_c"]
    startup("a1", 2)  # pay imports and numba's compilation (or cache load) once
    print(f"{'robot':10s} {'FIS':8s} {'cold [s]':>9s} {'warm [s]':>9s} {'ratio':>7s}")
    for robot in robots:
        for dims in (2, 3):
            cold = startup(robot, dims)
            warm = startup(robot, dims)
            name = "areas" if dims == 2 else "volumes"
            print(f"{robot:10s} {name:8s} {cold:9.2f} {warm:9.2f} {cold / warm:6.1f}x")
    fresh = tempfile.mkdtemp(prefix="fistool-cache-")
    os.environ["FISTOOL_CACHE_DIR"] = fresh
    a = logged(robots[0])  # built
    b = logged(robots[0])  # loaded
    print(f"warm run logs the cold run's {len(a)} ticks exactly: {a == b}")


if __name__ == "__main__":
    main()
