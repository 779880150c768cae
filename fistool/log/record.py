"""Run a scenario and log it: the one function behind ``fistool run scenario``."""

from __future__ import annotations

import importlib.metadata
import json
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fistool.config import to_dict
from fistool.errors import LogFormatError
from fistool.log.writer import McapSink, check_log_path
from fistool.sim.scenario import Scenario, load_scenario

if TYPE_CHECKING:
    from fistool.sim.runner import RunSummary

# What a run's numbers depend on, recorded with it: the simulator, the model, the balance QP's
# solver, the compiled kernels, the log's encoding.
PACKAGES = (
    "fistool",
    "mujoco",
    "pin",
    "example-robot-data",
    "daqp",
    "numba",
    "numpy",
    "mcap",
    "foxglove-sdk",
    "protobuf",
)


def git_revision() -> str:
    """The source tree's git revision (with ``-dirty``), or ``unknown`` outside a checkout."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict[str, str]:
    out = {}
    for p in PACKAGES:
        try:
            out[p] = importlib.metadata.version(p)
        except importlib.metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def default_log_path(sc: Scenario) -> Path:
    robot = Path(sc.robot).stem
    return Path("logs") / f"{sc.name}-{robot}-{sc.controller.kind}-seed{sc.seed}.mcap"


@dataclass
class LoggedRun:
    """A finished (or interrupted, or fallen) run and where its log is."""

    summary: RunSummary
    log_path: Path
    scenario: Scenario


def run_and_log(
    name_or_file: str,
    sets: tuple[str, ...] | list[str] = (),
    *,
    robot: str | None = None,
    controller: str | None = None,
    seed: int | None = None,
    robot_override: str | Path | None = None,
    out: str | Path | None = None,
    progress: Callable[[float, float], None] | None = None,
    viewer: bool = False,
    video: str | None = None,
    stop_requested: Callable[[], bool] | None = None,
) -> LoggedRun:
    """Load, validate and run a scenario, logging every control tick to MCAP.

    Everything that can be wrong with the input (scenario, robot, log path) fails before the
    first step. ``progress(t, duration)`` is called about every 0.1 simulated s.
    """
    sc, text, resolved = load_scenario(
        name_or_file,
        sets,
        robot=robot,
        controller=controller,
        seed=seed,
        robot_override=robot_override,
    )
    path = check_log_path(out if out is not None else default_log_path(sc))
    # The simulator, the controller and their compiled kernels only once the input is known
    # good: a bad scenario or path is reported in a tenth of a second, not two.
    from fistool.sim.runner import ScenarioRun

    run = ScenarioRun(sc)
    meta: dict[str, Any] = {
        "scenario": sc.name,
        "scenario_text": text,
        "overrides": json.dumps(list(sets)),
        "params": to_dict(sc),
        "robot": run.robot.name,
        "robot_source": run.robot.source,
        "robot_fingerprint": run.robot.fingerprint,
        "robot_override_text": Path(sc.robot_override).read_text() if sc.robot_override else "",
        "legs": list(run.robot.leg_names),
        "joints": run.rs.joint_names,
        "mass_kg": run.robot.mass_kg,
        "hip_height_m": run.robot.hip_height_m,
        "seed": sc.seed,
        "git_revision": git_revision(),
        "versions": versions(),
        "surfaces": [s.__dict__ for s in run.surfaces],
    }
    sink = McapSink(path)
    cb = None if progress is None else (lambda t: progress(t, sc.duration_s))
    try:
        summary = run.run(
            sink, cb, viewer=viewer, video=video, meta=meta, stop_requested=stop_requested
        )
    except OSError as err:
        # A full or read-only disk mid-run: say where, keep what was flushed.
        raise LogFormatError(
            str(path),
            f"cannot write the log ({err.strerror or err}): free space there or pass --out on "
            "another disk; the file holds the run up to its last flush",
        ) from err
    finally:
        sink.abort()  # no-op after finish(); closes the file if the run died
    return LoggedRun(summary, path, sc)


def format_run(run: LoggedRun) -> str:
    """The one-screen summary printed after a run."""
    s = run.summary
    lines = [
        f"scenario   {s.scenario}  (robot {s.robot}, controller {s.controller}, seed {run.scenario.seed})",
        f"simulated  {s.duration_s:.2f} s of {run.scenario.duration_s:.2f} s"
        + ("  [interrupted]" if s.interrupted else "")
        + f"  in {s.wall_s:.1f} s wall ({s.realtime_factor:.1f}x real time)",
        f"distance   {s.distance_m:.2f} m over the surface under the robot",
        f"speed      {s.mean_speed_mps:.3f} m/s mean over the surface",
        "fell       " + (f"yes, at {s.fall_time_s:.2f} s ({s.fall_reason})" if s.fell else "no"),
        "steps      " + "  ".join(f"{k} {v}" for k, v in s.steps.items()),
    ]
    lines += [f"note       {n}" for n in s.notes]
    lines.append(f"log        {run.log_path}")
    return "\n".join(lines)


def format_scenario_list(suites: bool = False) -> str:
    """``--list``: shipped scenarios (or suites), one line each."""
    from fistool.sim.scenario import list_scenarios

    rows = list_scenarios(suites)
    if not rows:
        what = "suites" if suites else "scenarios"
        return f"no {what} found (looked in ./experiments and the source tree's experiments/)"
    w = max(len(n) for n, _ in rows)
    return "\n".join(f"{n:<{w}}  {d}" for n, d in rows)
