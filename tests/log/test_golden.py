"""Golden payloads: a short run's logged messages against references kept in the repo.

A speed-up must not change what a run does: the same scenario and seed log the same bytes. Two
checks per run:

- **Values, on every machine.** The decoded ``/state`` values at every ``VALUE_STRIDE``-th tick
  match ``golden_values.npz`` within ``VALUE_RTOL`` of each field's range over the run. Another
  CPU's BLAS kernels or libm, or a patch release of a dependency, move the last bits of a
  double; over these 0.6 s that stays within float32 rounding (measured: a 1e-15 to 1e-12
  nudge of the initial state moves no value by more than 4e-8 of its range, a 1e-9 nudge by
  7e-5), while a change of behaviour moves the touchdown targets, forces and torques by far more.
- **Bytes, where the references were recorded.** Every ``/state`` and ``/tf`` message, hashed
  with its log time in order, equals the hash recorded for this environment (the versions of
  the packages the numbers depend on, and the CPU). Elsewhere this check is skipped and says
  so: exact bytes are only comparable on the same machine and dependencies.

The references change only in a commit that says why (a behaviour change meant as one, or a new
environment's hash); regenerate with ``python tests/log/test_golden.py`` (``--add-environment``
keeps the other environments' hashes, for a new machine whose values already match).

Three runs of 0.6 simulated s (300 ticks): the baseline trot on go1 (balance QP, Raibert
steps, MuJoCo contacts) and the utility controller with 3D volumes on go1 (FIS tables,
compiled onset kernels), with sensor noise so the seeded RNG is in the path; and a sideways
push with lateral balance gains, whose position error is clipped (the leash's branches).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import platform
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

GOLDEN = Path(__file__).with_name("golden_payloads.json")
GOLDEN_VALUES = Path(__file__).with_name("golden_values.npz")
#: Every this many ticks, the decoded values are kept (15 of the 300).
VALUE_STRIDE = 20
#: Tolerance on a value, as a share of that field's range over the run (see the docstring).
VALUE_RTOL = 1e-4
#: Packages whose versions change the last bits of a run (the simulator, the kinematics, the
#: QP solver, the compiled kernels and the array library under them).
NUMERIC_PACKAGES = ("mujoco", "pin", "numpy", "daqp", "numba", "llvmlite", "scipy")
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


def environment() -> str:
    """This machine and the numeric packages, as one string (the key of a recorded hash)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    pkgs = []
    for p in NUMERIC_PACKAGES:
        try:
            pkgs.append(f"{p} {importlib.metadata.version(p)}")
        except importlib.metadata.PackageNotFoundError:
            pkgs.append(f"{p} none")
    return f"{platform.machine()} {cpu}; python {platform.python_version()}; " + ", ".join(pkgs)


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


def state_values(log: Path) -> np.ndarray:
    """``(300 / VALUE_STRIDE, size)`` decoded ``/state`` values, float32 as logged."""
    from fistool.log.reader import read_log

    return read_log(log, topics=("/state",)).values("/state")[::VALUE_STRIDE].astype(np.float32)


def run_log(name: str, tmp: Path) -> Path:
    from fistool.log.record import run_and_log

    scenario, sets = RUNS[name]
    log = tmp / f"{name}.mcap"
    run_and_log(scenario, sets, robot="go1", seed=7, out=log)
    return log


def values_differ(got: np.ndarray, want: np.ndarray) -> list[tuple[int, int, float, float]]:
    """``(row, column, got, want)`` of values off by more than the tolerance."""
    both = np.concatenate([got, want])
    with warnings.catch_warnings():  # a field that is NaN all run (no recovery step) has no range
        warnings.simplefilter("ignore", RuntimeWarning)
        span = np.nanmax(both, 0) - np.nanmin(both, 0)
    tol = VALUE_RTOL * np.where(np.isfinite(span), np.maximum(span, 1e-3), 1e-3)
    same_nan = np.isnan(got) == np.isnan(want)
    with np.errstate(invalid="ignore"):
        close = np.isnan(got) | (np.abs(got - want) <= tol)
    bad = np.argwhere(~(same_nan & close))
    return [(int(i), int(j), float(got[i, j]), float(want[i, j])) for i, j in bad]


def largest_move(got: np.ndarray, want: np.ndarray) -> float:
    """The largest change of a value, as a share of its field's range (NaNs aside)."""
    both = np.concatenate([got, want])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        span = np.maximum(np.nanmax(both, 0) - np.nanmin(both, 0), 1e-3)
        return float(np.nanmax(np.nan_to_num(np.abs(got - want) / span)))


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("golden")
    return {name: run_log(name, tmp) for name in RUNS}


@pytest.mark.parametrize("name", sorted(RUNS))
def test_a_short_run_logs_the_recorded_values(name: str, logs: dict[str, Path]) -> None:
    from fistool.log.reader import read_log

    want = np.load(GOLDEN_VALUES)[name]
    got = state_values(logs[name])
    assert got.shape == want.shape
    bad = values_differ(got, want)
    if bad:
        layout = read_log(logs[name], topics=("/state",)).layouts["/state"]
        cols = layout.columns
        shown = ", ".join(
            f"{cols[j]} at tick {i * VALUE_STRIDE}: {g:.6g} (recorded {w:.6g})"
            for i, j, g, w in bad[:5]
        )
        pytest.fail(
            f"{name}: {len(bad)} logged values moved beyond {VALUE_RTOL:g} of their range: "
            f"{shown}. If the change of behaviour is meant, regenerate with "
            "`python tests/log/test_golden.py` and say why in the commit."
        )


@pytest.mark.parametrize("name", sorted(RUNS))
def test_a_short_run_logs_the_recorded_payloads(name: str, logs: dict[str, Path]) -> None:
    entry = json.loads(GOLDEN.read_text())[name]
    got = payload_digest(logs[name])
    assert got["messages"] == entry["messages"]
    env = environment()
    hashes = entry["sha256"]
    if env not in hashes:
        pytest.skip(
            f"payload hashes were recorded on {sorted(hashes)}, not on this environment "
            f"({env}); the values matched within tolerance. Record this one with "
            "`python tests/log/test_golden.py --add-environment` in a commit that says so."
        )
    assert got["sha256"] == hashes[env], (
        f"{name}: the logged payloads changed. If the change of behaviour is meant, regenerate "
        "with `python tests/log/test_golden.py` and say why in the commit."
    )


def regenerate(add_environment: bool) -> None:
    import tempfile

    env = environment()
    old = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
    out: dict[str, object] = {}
    values: dict[str, np.ndarray] = {}
    with tempfile.TemporaryDirectory() as d:
        for name in RUNS:
            log = run_log(name, Path(d))
            digest = payload_digest(log)
            values[name] = state_values(log)
            hashes = dict(old.get(name, {}).get("sha256", {})) if add_environment else {}
            hashes[env] = digest["sha256"]
            out[name] = {"messages": digest["messages"], "sha256": hashes}
    if add_environment:
        for name, v in values.items():
            bad = values_differ(v, np.load(GOLDEN_VALUES)[name])
            if bad:
                sys.exit(f"{name}: values differ from the recorded ones ({len(bad)}): not added")
    else:
        if GOLDEN_VALUES.exists():  # what moved, for the commit message
            old_values = np.load(GOLDEN_VALUES)
            for name, v in values.items():
                if name in old_values and old_values[name].shape == v.shape:
                    print(
                        f"{name}: values moved by {largest_move(v, old_values[name]):.1e} of "
                        "their range at most",
                        file=sys.stderr,
                    )
        np.savez_compressed(GOLDEN_VALUES, **values)
    GOLDEN.write_text(json.dumps(out, indent=2, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN} for {env}", file=sys.stderr)


if __name__ == "__main__":
    regenerate("--add-environment" in sys.argv[1:])
