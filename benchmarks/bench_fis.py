"""FIS core benchmarks, each as a ratio against a baseline run in the same process.

Run: ``python benchmarks/bench_fis.py`` (about a minute). Prints one line per figure.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

import fistool as ft
from fistool.fis import cumulative_pfis
from fistool.robot import leg_sweep


def best(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall time of ``number`` calls over ``repeat`` runs, seconds per call."""
    out = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        out = min(out, (time.perf_counter() - t) / number)
    return out


def main() -> None:
    robot = ft.load_robot("go1")
    leg = robot.leg("LF")
    sweep = leg_sweep(robot, leg, 50)
    lo, hi, mu, cap = leg.torque_lower, leg.torque_upper, robot.mu, 4 * robot.mass_kg * 9.81

    for dims in (2, 3):
        batched = best(lambda d=dims: ft.feasible_force_sets(sweep.jacobian, lo, hi, mu, cap, d))
        loop = best(
            lambda d=dims: [ft.feasible_force_set(J, lo, hi, mu, cap, d) for J in sweep.jacobian]
        )
        print(
            f"FFS {dims}D, 50 nodes: batched {batched / 50 * 1e6:.1f} us/polytope, cdd loop "
            f"{loop / 50 * 1e6:.1f} us/polytope -> {loop / batched:.1f}x"
        )

    t_pre = best(lambda: ft.precompute(robot), repeat=3)
    print(f"precompute go1, 50 nodes, 2D, both sweeps (after imports): {t_pre:.3f} s")

    T = ft.precompute(robot)
    q = ft.FISQuery(T)
    rng = np.random.default_rng(0)
    x = rng.uniform(T.x[:, 0], T.x[:, -1])
    td = np.maximum(x, T.x[:, -10])
    dt = np.full(4, T.spacing_m[0] / 0.5)
    stance = np.ones(4, bool)
    imp = np.array([5.0, 40.0])
    t_q = best(lambda: q.evaluate(stance, x, td, 0, dt, impulse=imp), number=2000)
    pf = [T.pfis(name, 0) for name in T.legs]

    def explicit() -> None:
        Ps = []
        for l in range(4):
            f = (x[l] - T.x[l, 0]) / T.spacing_m[l]
            i = min(int(f), T.n_nodes - 2)
            t = f - i
            Ps.append(ft.combined_fis([pf[l][i], pf[l][i + 1]], [1 - t, t]))
        ft.marginal_utility_explicit(Ps, dt)
        ft.chebyshev_radius(ft.combined_fis(Ps, dt), imp)

    t_e = best(explicit, number=50)
    print(
        f"per-tick query, 4 stance legs (U, U*, membership): {t_q * 1e6:.1f} us; explicit sums "
        f"(from precomputed pFIS polygons) {t_e * 1e6:.0f} us -> {t_e / t_q:.0f}x"
    )

    J = sweep.jacobian
    t3 = best(
        lambda: [cumulative_pfis(ft.feasible_force_sets(J, lo, hi, mu, cap, 3), d) for d in (0, 1)],
        repeat=2,
    )
    J_lat = J[:, [1, 0, 2], :]  # rows (y, x, z): the 2D code takes rows 0 and 2 -> (Fy, Fz)

    def two_by_2d() -> None:
        for Jp in (J, J_lat):
            F = ft.feasible_force_sets(Jp, lo, hi, mu, cap, 2)
            for d in (0, 1):
                cumulative_pfis(F, d)

    t22 = best(two_by_2d, repeat=3)
    print(
        f"one leg, 50 nodes, both sweeps: coupled 3D pFIS {t3 * 1e3:.0f} ms, 2x2D (sagittal + "
        f"lateral) {t22 * 1e3:.1f} ms -> 3D costs {t3 / t22:.0f}x"
    )


if __name__ == "__main__":
    main()
