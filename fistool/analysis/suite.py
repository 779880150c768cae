"""``fistool report SUITE``: run a suite's scenarios in parallel, analyse each, check the
expectations it declares, and write one report whose table marks each pass or fail.

A suite is a TOML file with ``suite = "NAME"`` and ``[[runs]]`` tables::

    suite = "smoke"
    description = "fast checks for CI"

    [[runs]]
    name = "trot-go1"
    scenario = "trot"
    set = ["duration_s=4"]
    expect = ["fell = false", "segments.1.gait = 'trot'", "steps.LF >= 4"]

An expectation is ``PATH OP VALUE``: ``PATH`` a dotted path into the run's ``summary.json``
(list items by index: ``segments.1.gait``, ``recoveries.0.time_s``), ``OP`` one of
``= == != < <= > >=``, ``VALUE`` a TOML value (``false``, ``2.0``, ``'trot'``).
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import operator
import os
import re
import signal
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from fistool.config import Seed, from_dict, read_toml
from fistool.errors import FistoolError, ScenarioError
from fistool.files import atomic_path, make_folder, write_text
from fistool.sim.scenario import find_experiment_file, parse_value

_EXPECT = re.compile(r"^\s*([A-Za-z0-9_.\-]+)\s*(==|=|!=|<=|>=|<|>)\s*(.+?)\s*$")
_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "=": operator.eq,
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}


@dataclass(frozen=True)
class SuiteRun:
    """One run of a suite: a scenario, its overrides and what its summary must show."""

    name: str
    scenario: str
    robot: str | None = None
    robot_override: str | None = None
    controller: str | None = None
    seed: Seed | None = None
    set: tuple[str, ...] = ()
    expect: tuple[str, ...] = ()

    def scenario_args(self) -> dict[str, Any]:
        """What :func:`~fistool.sim.scenario.load_scenario` (and ``run_and_log``) take for it."""
        return {
            "name_or_file": self.scenario,
            "sets": list(self.set),
            "robot": self.robot,
            "controller": self.controller,
            "seed": self.seed,
            "robot_override": self.robot_override,
        }


@dataclass(frozen=True)
class Suite:
    """A suite file: its runs, and a robot override for every run that names none itself
    (``robot_override`` paths are relative to the suite file)."""

    suite: str
    description: str = ""
    robot_override: str | None = None
    runs: tuple[SuiteRun, ...] = ()


@dataclass(frozen=True)
class Expectation:
    text: str
    path: str
    op: str
    value: Any

    def check(self, summary: dict[str, Any]) -> tuple[bool, str]:
        """Whether ``summary`` meets it, and the value found (or why it could not be read)."""
        cur: Any = summary
        for part in self.path.split("."):
            if isinstance(cur, list):
                if not part.lstrip("-").isdigit() or not -len(cur) <= int(part) < len(cur):
                    return False, f"no item {part} (the list has {len(cur)})"
                cur = cur[int(part)]
            elif isinstance(cur, dict):
                if part not in cur:
                    return False, f"no field {part!r} (fields: {', '.join(map(str, cur))})"
                cur = cur[part]
            else:
                return False, f"{part!r}: not a table or list"
        try:
            ok = bool(_OPS[self.op](cur, self.value))
        except TypeError:
            return False, f"{cur!r} cannot be compared with {self.value!r}"
        return ok, repr(cur)


def parse_expectation(text: str, file: str, key: str) -> Expectation:
    m = _EXPECT.match(text)
    if not m:
        raise ScenarioError(
            file,
            key,
            f'expectation {text!r}: expected PATH OP VALUE, e.g. "fell = false" or "steps.LF <= 1"',
        )
    return Expectation(text, m.group(1), m.group(2), parse_value(m.group(3)))


def find_suite(name_or_file: str) -> Path:
    found = find_experiment_file(name_or_file)
    if found is None:
        raise ScenarioError(
            name_or_file, "", "unknown suite; give a suite name in experiments/ or a .toml path"
        )
    return found


def load_suite(
    name_or_file: str, robot_override: str | Path | None = None
) -> tuple[Suite, dict[str, list[Expectation]]]:
    """Read and validate a suite, expectations included (before anything runs).

    ``robot_override`` (``--override``, relative to the current folder) applies to every run;
    otherwise a run's own ``robot_override``, else the suite's (relative to the suite file).
    The suite returned holds each run's override as an absolute path.
    """
    path = find_suite(name_or_file)
    file = str(path)
    data = read_toml(path, "suite file")
    if "suite" not in data:
        raise ScenarioError(
            file,
            "suite",
            'missing: a suite file starts with suite = "NAME" (a scenario runs with `fistool run scenario`)',
        )
    try:
        suite = from_dict(Suite, data, file)
    except ScenarioError as err:
        if err.file:
            raise
        raise ScenarioError(file, err.key, err.expected) from err
    if not suite.runs:
        raise ScenarioError(file, "runs", "no [[runs]]; add at least one")
    names = [r.name for r in suite.runs]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ScenarioError(
            file, "runs.name", f"names must be unique; repeated: {', '.join(sorted(dup))}"
        )
    exps = {
        r.name: [parse_expectation(e, file, f"runs.{i}.expect") for e in r.expect]
        for i, r in enumerate(suite.runs)
    }
    cli = str(Path(robot_override).resolve()) if robot_override is not None else None
    suite = replace(
        suite,
        runs=tuple(
            replace(
                r, robot_override=cli or _beside(path, r.robot_override or suite.robot_override)
            )
            for r in suite.runs
        ),
    )
    # Scenario files, overrides and robots are checked here too, so a typo fails before any run.
    from fistool.sim.runner import prepare_robot
    from fistool.sim.scenario import load_scenario

    robots: set[tuple[str, str, object]] = set()
    for i, r in enumerate(suite.runs):
        try:
            sc, _, _ = load_scenario(**r.scenario_args())
            if (sc.robot, sc.robot_override, sc.injury) not in robots:
                robots.add((sc.robot, sc.robot_override, sc.injury))
                prepare_robot(sc)
        except FistoolError as err:
            raise ScenarioError(file, f"runs.{i} ({r.name})", str(err)) from err
    return suite, exps


def _beside(path: Path, ref: str | None) -> str | None:
    """``ref`` (a path in the suite file) relative to the suite file's folder."""
    if not ref:
        return None
    p = Path(ref)
    return str(p if p.is_absolute() else (path.parent / p).resolve())


_STOP: Any = None  # in a worker: the suite's stop event (set when the suite is interrupted)


def _worker_init(stop: Any) -> None:
    """Suite workers ignore SIGINT but inside a run (whose own handler ends it between ticks),
    so Ctrl-C never kills a worker mid-write or prints its traceback; the parent stops them
    through ``stop``, which a run checks as it goes (a worker still loading its robot when the
    signal came would otherwise run on)."""
    global _STOP
    _STOP = stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_one(run: SuiteRun, out_dir: str) -> dict[str, Any]:
    """Worker: run, log and analyse one suite entry; errors become a failed result."""
    from fistool.analysis.report import analyze_log
    from fistool.log.record import run_and_log

    t0 = time.perf_counter()
    log = Path(out_dir) / "runs" / f"{run.name}.mcap"
    res: dict[str, Any] = {
        "name": run.name,
        "summary": None,
        "error": None,
        "interrupted": False,
        "wall_s": 0.0,
        "log": str(log),
    }
    if _STOP is not None and _STOP.is_set():
        res["interrupted"] = True
        res["error"] = "not run: the suite was interrupted"
        return res
    try:
        stop = _STOP.is_set if _STOP is not None else None
        lr = run_and_log(**run.scenario_args(), out=log, stop_requested=stop)
        if lr.summary.interrupted:
            res["interrupted"] = True
            res["error"] = f"interrupted at {lr.summary.duration_s:.2f} s (its log is kept)"
        else:
            res["summary"] = analyze_log(lr.log_path, Path(out_dir) / "runs" / run.name).summary
    except FistoolError as err:
        res["error"] = str(err)
    except KeyboardInterrupt:
        res["interrupted"] = True
        res["error"] = "interrupted"
    res["wall_s"] = time.perf_counter() - t0
    return res


@dataclass
class SuiteResult:
    suite: Suite
    rows: list[dict[str, Any]] = field(default_factory=list)  # one per expectation (or error)
    runs: list[dict[str, Any]] = field(default_factory=list)
    out_dir: Path = Path()
    wall_s: float = 0.0
    interrupted: bool = False

    @property
    def passed(self) -> bool:
        return not self.interrupted and all(r["pass"] for r in self.rows)


def run_suite(
    name_or_file: str,
    out_dir: str | Path | None = None,
    jobs: int | None = None,
    progress: Callable[[int, int, str, bool], None] | None = None,
    robot_override: str | Path | None = None,
) -> SuiteResult:
    """Run every entry of a suite (in ``jobs`` processes), check expectations, write the report.

    Ctrl-C stops the suite: runs in progress end between ticks and keep their logs, runs not
    started are not started, and the report is written with what finished, marked interrupted.
    """
    suite, exps = load_suite(name_or_file, robot_override)
    out = Path(out_dir) if out_dir is not None else Path("reports") / suite.suite
    make_folder(out / "runs")
    jobs = max(1, jobs or os.cpu_count() or 1)
    t0 = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    interrupted = False
    if jobs == 1 or len(suite.runs) == 1:
        try:
            for i, r in enumerate(suite.runs):
                res = _run_one(r, str(out))
                results[r.name] = res
                if progress:
                    progress(i + 1, len(suite.runs), r.name, res["error"] is None)
                if res["interrupted"]:
                    interrupted = True
                    break
        except KeyboardInterrupt:  # between two runs
            interrupted = True
    else:
        interrupted = _run_pool(suite, str(out), min(jobs, len(suite.runs)), results, progress)
    result = SuiteResult(
        suite, out_dir=out, wall_s=time.perf_counter() - t0, interrupted=interrupted
    )
    for r in suite.runs:
        res = results.get(r.name) or {
            "name": r.name,
            "summary": None,
            "error": "not run: the suite was interrupted",
            "interrupted": True,
            "wall_s": 0.0,
            "log": "",
        }
        result.runs.append(res)
        if res["error"] is not None:
            result.rows.append(
                {
                    "run": r.name,
                    "expect": "(run)",
                    "found": res["error"],
                    "pass": False,
                    "interrupted": res["interrupted"],
                }
            )
            continue
        for e in exps[r.name]:
            ok, found = e.check(res["summary"])
            result.rows.append({"run": r.name, "expect": e.text, "found": found, "pass": ok})
    write_suite_report(result)
    return result


def _run_pool(
    suite: Suite,
    out: str,
    workers: int,
    results: dict[str, dict[str, Any]],
    progress: Callable[[int, int, str, bool], None] | None,
) -> bool:
    """Run the suite's entries in worker processes; whether Ctrl-C stopped it."""
    ctx = multiprocessing.get_context()
    stop = ctx.Event()
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(stop,)
    )
    futs = {pool.submit(_run_one, r, out): r.name for r in suite.runs}
    k = 0

    def collect(f: Any) -> None:
        nonlocal k
        k += 1
        res = f.result()
        results[futs[f]] = res
        if progress:
            progress(k, len(suite.runs), futs[f], res["error"] is None)

    try:
        for f in as_completed(futs):
            collect(f)
            if results[futs[f]]["interrupted"]:
                raise KeyboardInterrupt  # a worker's run was stopped: stop the suite with it
        pool.shutdown()
        return False
    except KeyboardInterrupt:
        stop.set()  # runs not started yet return at once
        for f in futs:
            f.cancel()
        for proc in list(getattr(pool, "_processes", {}).values()):
            with contextlib.suppress(OSError):  # end the runs in progress between ticks
                os.kill(proc.pid, signal.SIGINT)
        try:
            for f in as_completed([f for f in futs if not f.cancelled()], timeout=120):
                if futs[f] not in results:
                    collect(f)
        except (KeyboardInterrupt, TimeoutError):
            pass  # a second Ctrl-C, or a run that would not stop: report what there is
        pool.shutdown(wait=False, cancel_futures=True)
        return True


def write_suite_report(res: SuiteResult) -> None:
    from fistool.analysis.report import CSS, _html_table, _md_table

    out = res.out_dir
    n_fail = sum(not r["pass"] for r in res.rows)
    head = ["run", "expectation", "found", "result"]
    table = [head] + [[r["run"], r["expect"], r["found"], _verdict(r)] for r in res.rows]
    runs = [["run", "scenario", "robot", "controller", "fell", "steps", "wall [s]", "report"]]
    for rr in res.runs:
        s = rr["summary"] or {}
        runs.append(
            [
                rr["name"],
                str(s.get("scenario", "-")),
                str(s.get("robot", "-")),
                str(s.get("controller", "-")),
                str(s.get("fell", "-")),
                str(sum((s.get("steps") or {}).values())) if s else "-",
                f"{rr['wall_s']:.1f}",
                f"runs/{rr['name']}/index.html",
            ]
        )
    verdict = "PASS" if n_fail == 0 else f"FAIL ({n_fail} of {len(res.rows)} expectations failed)"
    if res.interrupted:
        done = sum(r["summary"] is not None for r in res.runs)
        verdict = f"INTERRUPTED ({done} of {len(res.runs)} runs finished)"
    title = f"Suite {res.suite.suite}: {verdict}"
    write_text(
        out / "results.json",
        json.dumps(
            {
                "suite": res.suite.suite,
                "passed": res.passed,
                "interrupted": res.interrupted,
                "rows": res.rows,
                "runs": [{k: v for k, v in r.items()} for r in res.runs],
            },
            indent=2,
            default=str,
        ),
    )
    import csv

    with atomic_path(out / "results.csv") as tmp, open(tmp, "w", newline="") as f:
        csv.writer(f).writerows(table)
    write_text(
        out / "report.md",
        f"# {title}\n\n{res.suite.description}\n\n{_md_table(table)}\n\n## Runs\n\n{_md_table(runs)}\n\nRan in {res.wall_s:.1f} s.\n",
    )
    classes = {i: ("pass" if r["pass"] else "fail") for i, r in enumerate(res.rows)}
    write_text(
        out / "index.html",
        f"<!doctype html><html><head><meta charset='utf-8'><title>{title}</title><style>{CSS}</style></head><body>"
        f"<h1>{title}</h1><p>{res.suite.description}</p>{_html_table(table, classes)}<h2>Runs</h2>{_html_table(runs)}"
        f"<p>Ran in {res.wall_s:.1f} s. Each run's own report: runs/NAME/index.html.</p></body></html>",
    )


def _verdict(row: dict[str, Any]) -> str:
    if row.get("interrupted"):
        return "stopped"
    return "pass" if row["pass"] else "FAIL"


def format_suite(res: SuiteResult) -> str:
    lines = []
    for r in res.rows:
        lines.append(f"{_verdict(r)}  {r['run']}: {r['expect']}  (found {r['found']})")
    n_fail = sum(not r["pass"] for r in res.rows)
    lines.append(
        f"{len(res.rows) - n_fail}/{len(res.rows)} expectations passed in {res.wall_s:.1f} s; report: {res.out_dir / 'index.html'}"
    )
    if res.interrupted:
        done = sum(r["summary"] is not None for r in res.runs)
        lines.append(f"interrupted: {done} of {len(res.runs)} runs finished; the report is partial")
    return "\n".join(lines)
