"""QP solvers on the balance controller's own problems: time per tick, agreement, determinism.

Records the force-distribution QPs of a 3 s go1 trot (all ticks), then solves the same
sequence with DAQP (the controller's solver: through its Python wrapper, and as the controller
calls it, its C entry point on arrays fixed once, ``fistool.control.daqp_c``), ProxQP (dense,
updated in place) and quadprog, in one process; then checks each for bit-identical results across processes. Needs
``pip install proxsuite quadprog`` for the alternatives. Run: ``python benchmarks/bench_qp.py``.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import time

import numpy as np


def record_problems(seconds: float = 3.0) -> list[tuple[np.ndarray, ...]]:
    from fistool.control import balance
    from fistool.sim.runner import ScenarioRun
    from fistool.sim.scenario import load_scenario

    probs: list[tuple[np.ndarray, ...]] = []
    orig = balance.ForceQP.solve

    def spy(self, *a, **k):  # noqa: ANN001, ANN002, ANN003
        f = orig(self, *a, **k)
        H, g, C, lo, hi = self.last_problem
        # DAQP takes the first len(lo) - rows bounds as simple bounds; the others need rows.
        C = np.vstack([np.eye(H.shape[0]), C])
        probs.append((H, g, C, lo, hi))
        return f

    balance.ForceQP.solve = spy  # type: ignore[method-assign]
    orig_init = balance.ForceQP.__init__

    def init(self, *a, **k):  # noqa: ANN001, ANN002, ANN003
        orig_init(self, *a, **k)
        self.keep_problems = True

    balance.ForceQP.__init__ = init  # type: ignore[method-assign]
    sc, _, _ = load_scenario("trot", [f"duration_s={seconds}"])
    ScenarioRun(sc).run()
    balance.ForceQP.solve = orig  # type: ignore[method-assign]
    balance.ForceQP.__init__ = orig_init  # type: ignore[method-assign]
    return probs


def solve_all(name: str, probs: list[tuple[np.ndarray, ...]]) -> tuple[np.ndarray, float]:
    n = probs[0][0].shape[0]
    n_in = probs[0][2].shape[0]
    xs = []
    if name == "proxsuite":
        import proxsuite

        qp = proxsuite.proxqp.dense.QP(n, 0, n_in)
        qp.settings.eps_abs = 1e-6
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        t0 = time.perf_counter()
        for i, (H, g, C, lo, hi) in enumerate(probs):
            if i == 0:
                qp.init(H, g, None, None, C, lo, hi)
            else:
                qp.update(H=H, g=g, C=C, l=lo, u=hi)
            qp.solve()
            xs.append(np.array(qp.results.x))
    elif name == "daqp":
        import daqp

        sense = np.zeros(n + n_in, dtype=np.int32)  # simple bounds, then rows
        t0 = time.perf_counter()
        for H, g, C, lo, hi in probs:
            x, *_ = daqp.solve(H, g, C, hi, lo, sense)
            xs.append(np.array(x))
    elif name == "daqp-c":  # the controller's path: daqp_quadprog on arrays fixed once
        from fistool.control.daqp_c import DirectQP, daqp_library

        H0, g0, C0, lo0, hi0 = (np.array(a) for a in probs[0])
        sense = np.zeros(n + n_in, dtype=np.int32)
        lib = daqp_library()
        if lib is None:
            raise ImportError("this DAQP's ABI is not one fistool.control.daqp_c knows")
        qp = DirectQP(lib, H0, g0, C0, hi0, lo0, sense)
        t0 = time.perf_counter()
        for H, g, C, lo, hi in probs:  # (the copies in are timed too: 0.3 us)
            H0[:], g0[:], C0[:], lo0[:], hi0[:] = H, g, C, lo, hi
            qp.solve()
            xs.append(qp.x.copy())
    elif name == "quadprog":
        import quadprog

        t0 = time.perf_counter()
        for H, g, C, lo, hi in probs:
            eq = lo == hi
            low = (lo > -1e2) & ~eq
            # quadprog: C^T x >= b, the first meq rows equalities.
            A = np.vstack([C[eq], -C[~eq], C[low]])
            b = np.concatenate([lo[eq], -hi[~eq], lo[low]])
            try:
                xs.append(quadprog.solve_qp(H, -g, A.T, b, int(eq.sum()))[0])
            except ValueError:  # "constraints are inconsistent" on degenerate rows
                xs.append(np.full(n, np.nan))
    else:
        raise ValueError(name)
    return np.array(xs), (time.perf_counter() - t0) / len(probs)


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--digest":
        probs = record_problems(1.0)
        for name in ("daqp", "daqp-c", "proxsuite", "quadprog"):
            try:
                xs, _ = solve_all(name, probs)
            except ImportError:
                continue
            print(name, hashlib.sha256(xs.tobytes()).hexdigest()[:16])
        return
    probs = record_problems()
    print(f"{len(probs)} QPs recorded (12 forces, {probs[0][2].shape[0]} inequality rows)")
    ref = None
    for name in ("daqp", "daqp-c", "proxsuite", "quadprog"):
        try:
            xs, dt = solve_all(name, probs)
        except ImportError:
            print(f"{name:10s} not installed")
            continue
        H, g, C, lo, hi = (np.array([p[k] for p in probs]) for k in range(5))
        y = np.einsum("kij,kj->ki", C, xs)
        viol = np.maximum(np.maximum(lo - y, y - hi).max(axis=1), 0)
        cost = 0.5 * np.einsum("ki,kij,kj->k", xs, H, xs) + np.einsum("ki,ki->k", g, xs)
        if ref is None:
            ref = cost
        failed = int(np.isnan(xs).any(axis=1).sum())
        print(
            f"{name:10s} failed {failed:4d}  "
            f" {dt * 1e6:7.1f} us/solve   worst violation {viol.max():.1e}   "
            f"ticks with violation > 1e-4: {(viol > 1e-4).sum():4d}   "
            f"mean cost vs daqp {np.mean(cost - ref):+.2e}"
        )
    # Determinism across processes (memory layout differs between runs).
    runs = [
        subprocess.run(
            [sys.executable, __file__, "--digest"], capture_output=True, text=True
        ).stdout
        for _ in range(4)
    ]
    for name in ("daqp", "daqp-c", "proxsuite", "quadprog"):
        digests = {
            line.split()[1] for r in runs for line in r.splitlines() if line.split()[0] == name
        }
        if not digests:  # not installed
            continue
        print(
            f"{name:10s} {'deterministic' if len(digests) == 1 else 'NOT deterministic'} over 4 processes ({len(digests)} distinct results)"
        )


if __name__ == "__main__":
    main()
