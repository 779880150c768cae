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

``[[grids]]`` tables expand a product of axes into runs (:mod:`fistool.analysis.grid`); the
runs execute here or as Dask tasks (:mod:`fistool.analysis.execute`), each result is recorded
for reuse by a rerun, and ``results.parquet`` with the maps is written beside the report
(:mod:`fistool.analysis.sweep`).

An expectation is ``PATH OP VALUE``: ``PATH`` a dotted path into the run's ``summary.json``
(list items by index: ``segments.1.gait``, ``recoveries.0.time_s``), ``OP`` one of
``= == != < <= > >=``, ``VALUE`` a TOML value (``false``, ``2.0``, ``'trot'``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import operator
import os
import re
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from fistool.analysis.execute import empty_result
from fistool.analysis.grid import Grid, expand_grid
from fistool.analysis.summary import path_problem
from fistool.config import Seed, from_dict, read_toml, to_dict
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
    """A suite file: its runs and grids (expanded into runs), and a robot override for every
    run that names none itself (``robot_override`` paths are relative to the suite file)."""

    suite: str
    description: str = ""
    robot_override: str | None = None
    runs: tuple[SuiteRun, ...] = ()
    grids: tuple[Grid, ...] = ()


@dataclass(frozen=True)
class SuitePlan:
    """A suite ready to run: every run (grids expanded), what each must show, each grid run's
    axis values, and each run's identity (:func:`run_key`) for reusing earlier results."""

    suite: Suite
    runs: tuple[SuiteRun, ...]
    expectations: dict[str, list[Expectation]]
    axes: dict[str, dict[str, Any]]
    grid_of: dict[str, str]
    keys: dict[str, str]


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
        # Four significant digits: a person reads 0.3834, not 0.3833617021276593.
        return ok, f"{cur:.4g}" if isinstance(cur, float) else repr(cur)


def parse_expectation(text: str, file: str, key: str) -> Expectation:
    m = _EXPECT.match(text)
    if not m:
        raise ScenarioError(
            file,
            key,
            f'expectation {text!r}: expected PATH OP VALUE, e.g. "fell = false" or "steps.LF <= 1"',
        )
    problem = path_problem(m.group(1))
    if (
        problem is not None
    ):  # a typo would otherwise fail only after every run (docs/summary-schema.md)
        raise ScenarioError(file, key, f"expectation {text!r}: {problem}")
    return Expectation(text, m.group(1), m.group(2), parse_value(m.group(3)))


def find_suite(name_or_file: str) -> Path:
    found = find_experiment_file(name_or_file)
    if found is None:
        raise ScenarioError(
            name_or_file, "", "unknown suite; give a suite name in experiments/ or a .toml path"
        )
    return found


def load_suite(name_or_file: str, robot_override: str | Path | None = None) -> SuitePlan:
    """Read and validate a suite, grids expanded and expectations parsed, before anything runs.

    ``robot_override`` (``--override``, relative to the current folder) applies to every run;
    otherwise a run's own ``robot_override``, else the suite's (relative to the suite file).
    The runs returned hold each run's override as an absolute path.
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
    if not suite.runs and not suite.grids:
        raise ScenarioError(file, "runs", "no [[runs]] or [[grids]]; add at least one")
    runs: list[tuple[SuiteRun, str]] = [(r, f"runs.{i}") for i, r in enumerate(suite.runs)]
    axes: dict[str, dict[str, Any]] = {}
    grid_of: dict[str, str] = {}
    for gi, g in enumerate(suite.grids):
        for pt in expand_grid(g, file, f"grids.{gi}"):
            run = SuiteRun(**{f.name: getattr(pt, f.name) for f in dataclasses.fields(SuiteRun)})
            runs.append((run, f"grids.{gi}"))
            axes[pt.name] = pt.axes
            grid_of[pt.name] = g.label or g.name
    dup = {n for n, k in Counter(r.name for r, _ in runs).items() if k > 1}
    if dup:
        raise ScenarioError(
            file,
            "runs.name",
            f"names must be unique; repeated: {', '.join(sorted(dup)[:5])}"
            + (f" and {len(dup) - 5} more" if len(dup) > 5 else ""),
        )
    for r, where in runs:
        if not _FILE_NAME.fullmatch(r.name):
            raise ScenarioError(
                file,
                f"{where}.name",
                f"{r.name!r}: a run's name names its files; use letters, digits and . _ - + =",
            )
    exps = {
        r.name: [parse_expectation(e, file, f"{where}.expect") for e in r.expect]
        for r, where in runs
    }
    cli = str(Path(robot_override).resolve()) if robot_override is not None else None
    resolved = [
        (
            replace(
                r, robot_override=cli or _beside(path, r.robot_override or suite.robot_override)
            ),
            where,
        )
        for r, where in runs
    ]
    # Scenario files, overrides and robots are checked here too, so a typo fails before any run.
    from fistool.sim.runner import prepare_robot
    from fistool.sim.scenario import load_scenario

    robots: set[tuple[str, str, object]] = set()
    keys: dict[str, str] = {}
    for r, where in resolved:
        try:
            sc, _, _ = load_scenario(**r.scenario_args())
            if (sc.robot, sc.robot_override, sc.injury) not in robots:
                robots.add((sc.robot, sc.robot_override, sc.injury))
                prepare_robot(sc)
        except FistoolError as err:
            raise ScenarioError(file, f"{where} ({r.name})", str(err)) from err
        keys[r.name] = run_key(sc)
    return SuitePlan(
        suite=suite,
        runs=tuple(r for r, _ in resolved),
        expectations=exps,
        axes=axes,
        grid_of=grid_of,
        keys=keys,
    )


_FILE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+=\-]{0,199}")


def run_key(sc: Any) -> str:
    """A run's identity: its resolved scenario (seed and robot included), the robot override's
    text and fistool's version. A result recorded under the same key is reused."""
    from importlib.metadata import version

    override = b""
    if sc.robot_override:
        with contextlib.suppress(OSError):
            override = Path(sc.robot_override).read_bytes()
    blob = json.dumps(
        {"scenario": to_dict(sc), "fistool": version("fistool")}, sort_keys=True, default=str
    ).encode()
    return hashlib.sha256(blob + b"\0" + override).hexdigest()[:20]


def _beside(path: Path, ref: str | None) -> str | None:
    """``ref`` (a path in the suite file) relative to the suite file's folder."""
    if not ref:
        return None
    p = Path(ref)
    return str(p if p.is_absolute() else (path.parent / p).resolve())


@dataclass
class SuiteResult:
    suite: Suite
    rows: list[dict[str, Any]] = field(default_factory=list)  # one per expectation (or error)
    runs: list[dict[str, Any]] = field(default_factory=list)
    out_dir: Path = Path()
    wall_s: float = 0.0
    interrupted: bool = False
    reused: int = 0  # runs whose earlier result was reused
    axes: dict[str, dict[str, Any]] = field(default_factory=dict)
    grid_of: dict[str, str] = field(default_factory=dict)
    dashboard: str | None = None

    @property
    def passed(self) -> bool:
        return not self.interrupted and all(r["pass"] for r in self.rows)


def run_suite(
    name_or_file: str,
    out_dir: str | Path | None = None,
    jobs: int | None = None,
    progress: Callable[[int, int, str, bool], None] | None = None,
    robot_override: str | Path | None = None,
    scheduler: str | None = None,
    force: bool = False,
    started: Callable[[int, int, str | None], None] | None = None,
) -> SuiteResult:
    """Run every entry of a suite, check expectations, write the report and ``results.parquet``.

    ``jobs`` > 1 runs on a Dask ``LocalCluster`` of that many processes, ``scheduler`` on a
    running Dask cluster; otherwise in this process. A run whose result is recorded in
    ``OUT/runs/NAME/result.json`` under the same :func:`run_key` is not run again (``force``
    reruns it), so an interrupted or failed sweep resumes where it stopped. ``started(n_to_run,
    n_reused, dashboard)`` is told what will run before the first run starts.

    Ctrl-C stops the suite: runs in progress end between ticks and keep their logs, runs not
    started are not started, and the report is written with what finished, marked interrupted.
    """
    from fistool.analysis.execute import run_on_dask, run_serial

    plan = load_suite(name_or_file, robot_override)
    suite = plan.suite
    out = Path(out_dir) if out_dir is not None else Path("reports") / suite.suite
    make_folder(out / "runs")
    out_s = str(out.resolve())
    t0 = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    if not force:
        for r in plan.runs:
            old = _recorded(out / "runs" / r.name / "result.json", plan.keys[r.name])
            if old is not None:
                results[r.name] = old
    todo = [r for r in plan.runs if r.name not in results]
    n_runs = len(plan.runs)
    k = len(results)

    def done(res: dict[str, Any]) -> None:
        nonlocal k
        k += 1
        results[res["name"]] = res
        if res["summary"] is not None and not res["interrupted"]:
            _record(out / "runs" / res["name"] / "result.json", plan.keys[res["name"]], res)
        if progress:
            progress(k, n_runs, res["name"], res["error"] is None)

    dashboard: str | None = None
    jobs = max(1, jobs or os.cpu_count() or 1)
    if not todo:
        interrupted = False
        if started:
            started(0, len(results), None)
    elif scheduler is None and (jobs == 1 or len(todo) == 1):
        if started:
            started(len(todo), len(results), None)
        interrupted = run_serial(todo, out_s, done)
    else:

        def on_start(link: str | None) -> None:
            nonlocal dashboard
            dashboard = link
            if started:
                started(len(todo), len(results), link)

        interrupted = run_on_dask(todo, out_s, min(jobs, len(todo)), scheduler, done, on_start)
    result = SuiteResult(
        suite,
        out_dir=out,
        wall_s=time.perf_counter() - t0,
        interrupted=interrupted,
        reused=n_runs - len(todo),
        axes=plan.axes,
        grid_of=plan.grid_of,
        dashboard=dashboard,
    )
    for r in plan.runs:
        res = results.get(r.name) or {
            **empty_result(r.name),
            "error": "not run: the suite was interrupted",
            "interrupted": True,
        }
        res = {**res, "scenario_args": r.scenario_args()}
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
        for e in plan.expectations[r.name]:
            ok, found = e.check(res["summary"])
            result.rows.append({"run": r.name, "expect": e.text, "found": found, "pass": ok})
    write_suite_report(result)
    return result


def _recorded(path: Path, key: str) -> dict[str, Any] | None:
    """The result recorded at ``path`` under ``key``, marked reused; None when there is none,
    it is for another key, or it cannot be read (then the run is simply run again)."""
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("key") != key:
        return None
    res = rec.get("result")
    if not isinstance(res, dict) or not isinstance(res.get("summary"), dict):
        return None
    return {**empty_result(str(res.get("name", ""))), **res, "cached": True}


def _record(path: Path, key: str, res: dict[str, Any]) -> None:
    make_folder(path.parent)
    write_text(path, json.dumps({"key": key, "result": res}, default=str))


def write_suite_report(res: SuiteResult) -> None:
    from fistool.analysis.render import CSS, Cell, Link, html_table, md_table

    out = res.out_dir
    n_fail = sum(not r["pass"] for r in res.rows)
    head = ["run", "expectation", "found", "result"]
    table: list[list[Cell]] = [head] + [
        [r["run"], r["expect"], r["found"], _verdict(r)] for r in res.rows
    ]
    runs: list[list[Cell]] = [
        ["run", "scenario", "robot", "controller", "fell", "steps", "wall [s]", "report"]
    ]
    for rr in res.runs:
        s = rr["summary"] or {}
        page = f"runs/{rr['name']}/index.html"
        runs.append(
            [
                rr["name"],
                str(s.get("scenario", "-")),
                str(s.get("robot", "-")),
                str(s.get("controller", "-")),
                str(s.get("fell", "-")),
                str(sum((s.get("steps") or {}).values())) if s else "-",
                f"{rr['wall_s']:.1f}" + (" (reused)" if rr.get("cached") else ""),
                Link("report", page) if (out / page).exists() else "-",
            ]
        )
    from fistool.analysis.sweep import (
        controller_table_md,
        results_frame,
        sweep_figures,
        sweep_tables_md,
        write_results,
    )

    passed: dict[str, bool] = {}
    for r in res.rows:
        passed[r["run"]] = passed.get(r["run"], True) and bool(r["pass"])
    frame = results_frame(res.runs, res.axes, res.grid_of, passed)
    write_results(frame, out)
    maps = sweep_figures(frame, out) if res.grid_of else []
    maps_md = (sweep_tables_md(frame) + controller_table_md(frame)) if res.grid_of else ""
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
        f"# {title}\n\n{res.suite.description}\n\n{_maps_md(maps, maps_md)}{md_table(table)}\n\n## Runs\n\n{md_table(runs)}\n\n{_ran(res)}\n",
    )
    classes = {i: ("pass" if r["pass"] else "fail") for i, r in enumerate(res.rows)}
    write_text(
        out / "index.html",
        f"<!doctype html><html><head><meta charset='utf-8'><title>{title}</title><style>{CSS}</style></head><body>"
        f"<h1>{title}</h1><p>{res.suite.description}</p>{_maps_html(maps, maps_md)}{html_table(table, classes)}<h2>Runs</h2>{html_table(runs)}"
        f"<p>{_ran(res)} Each run's own report: runs/NAME/index.html; every run's metrics: results.parquet.</p></body></html>",
    )


def _ran(res: SuiteResult) -> str:
    reused = (
        f" ({res.reused} of {len(res.runs)} runs reused from an earlier sweep)"
        if res.reused
        else ""
    )
    return f"Ran in {res.wall_s:.1f} s{reused}."


def _maps_md(maps: list[Path], tables: str) -> str:
    if not maps and not tables:
        return ""
    figs = "\n".join(f"![{p.stem}]({p.name})" for p in maps)
    return f"## Maps and tables\n\n{figs}\n\n{tables}\n\n## Expectations\n\n"


def _maps_html(maps: list[Path], tables: str) -> str:
    if not maps and not tables:
        return ""
    import html

    imgs = "".join(
        f"<figure><img src='{p.name}' alt='{p.stem}'><figcaption>{p.stem}</figcaption></figure>"
        for p in maps
    )
    pre = f"<pre>{html.escape(tables)}</pre>" if tables else ""
    return f"<h2>Maps and tables</h2>{imgs}{pre}<h2>Expectations</h2>"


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
    if res.reused:
        lines.append(
            f"{res.reused} of {len(res.runs)} runs reused from an earlier sweep in {res.out_dir} (--force reruns them)"
        )
    if res.interrupted:
        done = sum(r["summary"] is not None for r in res.runs)
        lines.append(
            f"interrupted: {done} of {len(res.runs)} runs finished; the report is partial; the same command resumes it"
        )
    return "\n".join(lines)
