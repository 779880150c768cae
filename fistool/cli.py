"""The ``fistool`` command line: parse, call one library function, print."""

from __future__ import annotations

import errno
import sys
import time
from pathlib import Path
from typing import Any

import click

from fistool.control.kinds import CONTROLLERS
from fistool.errors import FistoolError

_DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES}


# Paths are checked by the library, which names the file and the fix in one line; click's own
# checks (readable=True by default) would answer an unreadable --out with a usage box.
PATH = click.Path(readable=False)


class _Group(click.Group):
    """Turns every :class:`FistoolError` and file-system error into one line on stderr and exit
    code 2, and Ctrl-C outside a run's own handling into one line and exit code 130."""

    def main(self, *args: Any, **kwargs: Any) -> Any:
        """Click's own errors (a missing argument, an unknown option) as one line too."""
        kwargs["standalone_mode"] = False
        try:
            rv = super().main(*args, **kwargs)
        except click.exceptions.Abort:
            click.echo("error: interrupted", err=True)
            sys.exit(130)
        except click.ClickException as err:
            ctx = getattr(err, "ctx", None)
            hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            click.echo(f"error: {err.format_message()}{hint}", err=True)
            sys.exit(err.exit_code)
        if isinstance(rv, int) and rv:
            sys.exit(rv)
        return rv

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except FistoolError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(2)
        except KeyboardInterrupt:
            # Output files are written whole or not at all (fistool.files), runs finish their log.
            click.echo(
                "error: interrupted; files being written were not left half-written", err=True
            )
            sys.exit(130)
        except OSError as err:
            # The machine or a path: a full, read-only or forbidden disk, a path through a file
            # (from a suite's worker it may arrive without the path).
            where = f"{err.filename}: " if err.filename else ""
            fix = (
                "free space or write elsewhere (--out)"
                if err.errno in _DISK_ERRNOS
                else "check the path (--out)"
            )
            click.echo(f"error: {where}{err.strerror or err}: {fix}", err=True)
            sys.exit(2)


class _Bar:
    """A progress bar on stderr (a suite's runs, relabelled per run), opened by the first
    :meth:`open` and closed with the block."""

    def __init__(self) -> None:
        self.bar: Any = None

    def open(self, length: int, label: str, **kw: Any) -> None:
        if self.bar is None:
            self.bar = click.progressbar(length=length, label=label, file=sys.stderr, **kw)
            self.bar.__enter__()

    def __enter__(self) -> _Bar:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)


class _Stages:
    """Progress of a computation in stages, on stderr: a bar per stage in a terminal, one line
    per stage (and per quarter of a long one) when stderr is a pipe or a file, nothing if
    ``quiet``. Called as ``progress(stage, done, total)``."""

    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.stage: str | None = None
        self.bar: Any = None
        self.done = 0
        self.t0 = time.perf_counter()

    def __call__(self, stage: str, done: int, total: int) -> None:
        if self.quiet or (stage == self.stage and done == self.done):
            return
        if stage != self.stage:
            self._close()
            self.stage, self.done, self.t0 = stage, 0, time.perf_counter()
            if self.tty:
                self.bar = click.progressbar(length=total, label=stage, file=sys.stderr)
                self.bar.__enter__()
        if self.bar is not None:
            self.bar.update(done - self.done)
        elif done == total or (total >= 8 and done * 4 // total > self.done * 4 // total):
            secs = time.perf_counter() - self.t0
            click.echo(f"{stage}: {done}/{total} ({secs:.1f} s)", err=True)
        self.done = done

    def _close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None

    def __enter__(self) -> _Stages:
        return self

    def __exit__(self, *exc: object) -> None:
        self._close()


@click.group(cls=_Group)
@click.version_option(package_name="fistool")
def main() -> None:
    """Feasible Impulse Set tools for legged robots."""


@main.command()
def robots() -> None:
    """List the bundled robots with their legs, mass and nominal hip height."""
    from fistool.robot.listing import robot_table

    click.echo(robot_table())


@main.command()
@click.argument("robot")
@click.option("--nodes", default=50, show_default=True, help="Nodes per leg sweep.")
@click.option("--hip-height", type=float, default=None, help="Hip height for the sweep [m].")
@click.option("--mu", type=float, default=None, help="Friction coefficient (default: robot's).")
@click.option("--no-friction", is_flag=True, help="Actuation-only sets (no friction cone).")
@click.option("--dims", type=click.Choice(["2", "3"]), default="2", show_default=True)
@click.option("--fz-max", type=float, default=None, help="Normal force cap per leg [N].")
@click.option(
    "--sweep-limit",
    type=float,
    default=None,
    help="Cap the sweep at |x| <= FRAC x hip height (default: full reach).",
)
@click.option("--feet", default=None, help="Foot frame names, comma separated.")
@click.option("--override", "override_path", type=PATH, default=None, help="Robot TOML.")
@click.option("--out", type=PATH, default=None, help="Table file [reports/ROBOT/fis.npz].")
@click.option("--quiet", is_flag=True, help="No progress.")
@click.option("--plot", is_flag=True, help="Draw Fig. 2-style figures next to the table file.")
def precompute(
    robot: str,
    nodes: int,
    hip_height: float | None,
    mu: float | None,
    no_friction: bool,
    dims: str,
    fz_max: float | None,
    sweep_limit: float | None,
    feet: str | None,
    override_path: str | None,
    out: str | None,
    quiet: bool,
    plot: bool,
) -> None:
    """Precompute FFS/pFIS tables for ROBOT (a bundled name or a URDF path)."""
    from fistool.fis.pipeline import run_precompute

    with _Stages(quiet) as progress:
        result = run_precompute(
            robot,
            nodes=nodes,
            hip_height_m=hip_height,
            mu=mu,
            friction=not no_friction,
            dims=int(dims),
            fz_max_N=fz_max,
            sweep_limit_frac=sweep_limit,
            feet=feet,
            override_path=override_path,
            out=out,
            progress=progress,
        )
    click.echo(result.summary)
    click.echo(f"tables: {result.path}  ({result.seconds:.2f} s)")
    if plot:
        from fistool.analysis.fis_figures import plot_tables

        for p in plot_tables(result.tables, Path(result.path).parent):
            if p.suffix == ".png":
                click.echo(f"figure: {p}")


@main.command()
@click.argument("tables_file", type=PATH)
@click.option("--plot", is_flag=True, help="Draw the figures next to the table file.")
def inspect(tables_file: str, plot: bool) -> None:
    """Print the summary of a table file written by `fistool precompute` (no recomputation)."""
    from fistool.fis.io import load_tables
    from fistool.fis.summary import format_provenance, format_summary

    tables = load_tables(tables_file)
    click.echo(format_summary(tables))
    click.echo(format_provenance(tables))
    if plot:
        from fistool.analysis.fis_figures import plot_tables

        for p in plot_tables(tables, Path(tables_file).parent):
            if p.suffix == ".png":
                click.echo(f"figure: {p}")


@main.group()
def run() -> None:
    """Run experiments in simulation."""


@run.command("scenario")
@click.argument("name_or_file", required=False)
@click.option("--list", "list_", is_flag=True, help="List the shipped scenarios and exit.")
@click.option("--robot", default=None, help="Robot (bundled name or URDF), overriding the file.")
@click.option("--override", "override_path", type=PATH, default=None, help="Robot override TOML.")
@click.option(
    "--controller",
    default=None,
    help=f"{' | '.join(CONTROLLERS)}, overriding the file.",
)
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a key (dotted).")
@click.option("--seed", type=int, default=None, help="Seed (sensor noise).")
@click.option("--out", type=PATH, default=None, help="Log file [logs/NAME-...mcap].")
@click.option("--viewer", is_flag=True, help="Watch in MuJoCo's viewer (needs a display).")
@click.option("--video", type=PATH, default=None, help="Render an animated GIF.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def run_scenario_cmd(
    name_or_file: str | None,
    list_: bool,
    robot: str | None,
    override_path: str | None,
    controller: str | None,
    sets: tuple[str, ...],
    seed: int | None,
    out: str | None,
    viewer: bool,
    video: str | None,
    quiet: bool,
) -> None:
    """Run scenario NAME_OR_FILE (a shipped name such as `trot`, or a TOML file) and log it."""
    try:
        from fistool.log.record import format_run, format_scenario_list, run_and_log
    except (ImportError, AttributeError, OSError) as err:  # MuJoCo fails at import on bad GL
        import os

        from fistool.errors import SimulationError

        gl = os.environ.get("MUJOCO_GL")
        hint = f" (MUJOCO_GL={gl} is set; unset it or install that GL backend)" if gl else ""
        raise SimulationError(f"cannot import MuJoCo: {err}{hint}") from err

    if list_:
        click.echo(format_scenario_list())
        return
    if not name_or_file:
        raise click.UsageError("give a scenario name or file; --list shows the shipped ones")
    with _Stages(quiet) as stages:
        result = run_and_log(
            name_or_file,
            sets,
            robot=robot,
            controller=controller,
            seed=seed,
            robot_override=override_path,
            out=out,
            progress=lambda t, duration: stages("simulating", int(t * 1e3), int(duration * 1e3)),
            viewer=viewer,
            video=video,
        )
    click.echo(format_run(result))


@main.group()
def analyze() -> None:
    """Analyse run logs: gait, phase portraits, cost of transport, recovery."""


def _warn_unfinished(warnings_list: list[str]) -> None:
    for w in warnings_list:
        click.echo(f"warning: {w}", err=True)


@analyze.command("log")
@click.argument("log", type=PATH)
@click.option("--out", type=PATH, default=None, help="Report folder [reports/LOG_STEM].")
@click.option("--start", type=float, default=None, help="Analyse from this simulated time [s].")
@click.option("--end", type=float, default=None, help="Analyse up to this simulated time [s].")
@click.option("--no-figures", is_flag=True, help="Tables and summary.json only.")
@click.option("--quiet", is_flag=True, help="No progress.")
def analyze_log_cmd(
    log: str,
    out: str | None,
    start: float | None,
    end: float | None,
    no_figures: bool,
    quiet: bool,
) -> None:
    """Write a report folder for LOG (index.html, report.md, figures, tables, summary.json)."""
    from fistool.analysis.render import text_summary
    from fistool.analysis.report import analyze_log

    with _Stages(quiet) as progress:
        an = analyze_log(log, out, start, end, figures=not no_figures, progress=progress)
    _warn_unfinished(an.warnings)
    click.echo(text_summary(an.summary))
    click.echo(f"report     {Path(an.files[-1]).parent / 'index.html'}")


@analyze.command("logs")
@click.argument("logs", nargs=-1, required=True, type=PATH)
@click.option("--out", type=PATH, default="reports/comparison", show_default=True)
def analyze_logs_cmd(logs: tuple[str, ...], out: str) -> None:
    """Compare several LOGS side by side (utility vs baseline, thresholds, ...)."""
    from fistool.analysis.compare import compare_logs, format_comparison

    df, files = compare_logs(list(logs), out)
    click.echo(format_comparison(df))
    click.echo(f"report: {Path(out) / 'index.html'}")


@main.command()
@click.argument("suite", required=False)
@click.option("--list", "list_", is_flag=True, help="List the shipped suites and exit.")
@click.option("--out", type=PATH, default=None, help="Report folder [reports/SUITE].")
@click.option(
    "--override", "override_path", type=PATH, default=None, help="Robot override TOML (every run)."
)
@click.option(
    "--jobs",
    type=click.IntRange(1, 1024),
    default=None,
    help="Worker processes of the local Dask cluster [number of cores]; 1 runs here, one by one.",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run on a running Dask cluster (tcp://HOST:8786) instead of a local one.",
)
@click.option("--force", is_flag=True, help="Rerun runs whose earlier result would be reused.")
def report(
    suite: str | None,
    list_: bool,
    out: str | None,
    override_path: str | None,
    jobs: int | None,
    scheduler: str | None,
    force: bool,
) -> None:
    """Run SUITE (a suite name or TOML file), analyse every run, check its expectations.

    Runs already in the report folder for the same scenario, robot, override, seed and fistool
    version are reused, so an interrupted sweep resumes where it stopped. Exits with code 1
    when any expectation fails (2 for bad input, 130 when interrupted).
    """
    if list_:
        from fistool.log.record import format_scenario_list

        click.echo(format_scenario_list(suites=True))
        return
    if not suite:
        raise click.UsageError("give a suite name or file; --list shows the shipped suites")
    from fistool.analysis.suite import format_suite, run_suite

    tty = sys.stderr.isatty()
    bar = _Bar()

    def started(n_run: int, n_reused: int, dashboard: str | None) -> None:
        if n_reused:
            click.echo(
                f"{n_reused} runs reused from an earlier sweep (--force reruns them)", err=True
            )
        if dashboard:
            click.echo(f"Dask dashboard: {dashboard}", err=True)
        if tty and n_run:
            bar.open(n_run, "runs", show_pos=True)

    def progress(k: int, n: int, name: str, ok: bool) -> None:
        if bar.bar is not None:
            bar.bar.label = f"{name}: {'done' if ok else 'error'}"
            bar.bar.update(1)
        else:
            click.echo(f"[{k}/{n}] {name}: {'done' if ok else 'error'}", err=True)

    with bar:
        res = run_suite(
            suite,
            out,
            jobs,
            progress,
            robot_override=override_path,
            scheduler=scheduler,
            force=force,
            started=started,
        )
    click.echo(format_suite(res))
    if res.interrupted:
        sys.exit(130)
    if not res.passed:
        sys.exit(1)


@analyze.command("sweep")
@click.argument("folder", type=PATH)
@click.option("--out", type=PATH, default=None, help="Figure folder [FOLDER].")
def analyze_sweep_cmd(folder: str, out: str | None) -> None:
    """Redraw a sweep's push maps and gait map from FOLDER/results.parquet."""
    from fistool.analysis.sweep import analyze_sweep

    files, text = analyze_sweep(folder, out)
    click.echo(text)
    for f in files:
        click.echo(f"wrote {f}")


if __name__ == "__main__":
    main()
