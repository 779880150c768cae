"""The utility controller's per-tick decision layer against the FIS core's explicit-sum path,
in one process; then the closed-loop speed of ``speed-ramp-mu70``.

Decision layer = U and U* of the stance legs, the four swing-onset rules, and, for each
swinging leg, the touchdown with its recovery-feasibility search. The explicit path computes the
same U* by explicit Minkowski sums of the stance legs' pFIS polygons (the definition, eq. 6).
The same again with U and U* from 3D volumes (``utility_dims = 3``: mixed-volume tensor against
explicit 3D sums).
Run: ``python benchmarks/bench_utility.py [SECONDS]`` (closed loop; default 20).
"""

from __future__ import annotations

import sys
import time
from types import SimpleNamespace

import numpy as np


def _ctx(robot, foot_x, modes, t, since, v=0.3):  # noqa: ANN001, ANN202
    from fistool.control.gait import GaitContext, LegArrays, LegStatus
    from fistool.control.state import Command, RobotState

    hips = np.array([leg.hip_base for leg in robot.legs])
    feet = hips.copy()
    feet[:, 0] += foot_x
    feet[:, 2] = 0.0
    kin = SimpleNamespace(
        R_list=np.eye(3).tolist(),
        R=np.eye(3),
        foot_pos=feet,
        foot_vel=np.zeros_like(feet),  # feet at rest over the ground (stance)
        hip_pos=hips,
        com=np.zeros(3),
        robot=robot,
    )
    s = RobotState(
        t,
        np.zeros(3),
        np.array([1.0, 0, 0, 0]),
        np.array([v, 0, 0.0]),
        np.zeros(3),
        np.zeros(12),
        np.zeros(12),
        np.ones(4, bool),
    )
    legs = [
        LegStatus(mode=m, since_s=since, liftoff_pos=feet[k].copy()) for k, m in enumerate(modes)
    ]
    # The leg arrays as the controller keeps them (built once, not per call).
    return GaitContext(
        s, kin, Command(), legs, np.zeros(3), np.zeros(3), 0.25, 0.3, robot.hip_height_m,
        LegArrays.of(legs),
    )  # fmt: skip


def main() -> None:
    from fistool.control.state import STANCE, SWING
    from fistool.control.utility import UtilityParams, UtilityScheduler
    from fistool.fis import FISParams, marginal_utility_explicit, precompute
    from fistool.fis.sets import FORWARD
    from fistool.robot import load_robot

    robot = load_robot("anymal_c")
    tables = precompute(robot, FISParams(n_nodes=30, hip_height_m=robot.hip_height_m))
    sched = UtilityScheduler(robot, tables, UtilityParams(utility_dims=2), 0.25)
    rng = np.random.default_rng(0)
    n = 2000
    ctxs = []
    for i in range(n):
        modes = [STANCE] * 4
        if i % 2:  # half the ticks with a diagonal pair swinging (recovery search runs for both)
            modes = [SWING, STANCE, STANCE, SWING]
        # A touchdown every 150 ticks (0.3 s), as in walking: a stance's constants are reused.
        t = 1.0 + i * 0.002
        ctxs.append(_ctx(robot, rng.uniform(-0.1, 0.1, 4), modes, t, 1.0 + (i // 150) * 0.3))
    for c in ctxs[:4]:  # compiled kernels: load (or compile) them before timing
        sched.liftoffs(c)
        for k, st in enumerate(c.legs):
            if st.mode == SWING:
                sched.touchdown_target(c, k)

    def decide(sched: UtilityScheduler) -> float:
        # As the controller asks: lift-offs, then every swing's touchdown target in one call.
        targets = np.zeros((4, 3))
        for c in ctxs[:4]:  # compiled kernels: load (or compile) them before timing
            sched.liftoffs(c)
            sched.touchdown_targets(c, targets)
        t0 = time.perf_counter()
        for c in ctxs:
            sched.liftoffs(c)
            sched.touchdown_targets(c, targets)
        return (time.perf_counter() - t0) / n

    def explicit(T, m: int) -> float:  # noqa: ANN001
        # U* by explicit Minkowski sums of the stance legs' pFIS at their nodes.
        pf = [T.pfis(leg, FORWARD) for leg in robot.leg_names]
        t0 = time.perf_counter()
        for c in ctxs[:m]:
            stance = [k for k, st in enumerate(c.legs) if st.mode == STANCE]
            polys = []
            for k in stance:
                x = c.kin.foot_pos[k, 0] - c.kin.hip_pos[k, 0]
                i = int(np.clip(np.searchsorted(T.x[k], x), 0, T.n_nodes - 1))
                polys.append(pf[k][i])
            marginal_utility_explicit(polys, 0.02)
        return (time.perf_counter() - t0) / m

    fast, slow = decide(sched), explicit(tables, 200)
    print(
        f"decision layer (U, U*, layers, attitude, touchdown, recovery): {fast * 1e6:7.1f} us/tick"
    )
    print(
        f"explicit Minkowski sums, U* only:                              {slow * 1e6:7.1f} us/tick  -> {slow / fast:.0f}x"
    )
    t3 = precompute(robot, FISParams(n_nodes=16, hip_height_m=robot.hip_height_m, dims=3))
    sched3 = UtilityScheduler(robot, tables, UtilityParams(utility_dims=3), 0.25, t3)
    fast3, slow3 = decide(sched3), explicit(t3, 20)
    print(
        f"the same with 3D volumes (16-node mixed-volume tensor):        {fast3 * 1e6:7.1f} us/tick"
    )
    print(
        f"explicit 3D Minkowski sums, U* only:                           {slow3 * 1e6:7.1f} us/tick  -> {slow3 / fast3:.0f}x"
    )

    from fistool.sim.runner import ScenarioRun
    from fistool.sim.scenario import load_scenario

    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    sc, _, _ = load_scenario("speed-ramp-mu70", [f"duration_s={seconds}"])
    r = ScenarioRun(sc).run()
    print(
        f"speed-ramp-mu70 ({robot.name}, {seconds:.0f} s, no log): {r.realtime_factor:.1f} simulated s per wall s, fell={r.fell}"
    )


if __name__ == "__main__":
    main()
