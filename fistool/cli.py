"""The ``fistool`` command line: parse, call one library function, print."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from fistool.errors import FistoolError


class _Group(click.Group):
    """Turns every :class:`FistoolError` into one line on stderr and exit code 2."""

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except FistoolError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(2)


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
@click.option("--feet", default=None, help="Foot frame names, comma separated.")
@click.option("--override", "override_path", type=click.Path(), default=None, help="Robot TOML.")
@click.option("--out", type=click.Path(), default=None, help="Table file [reports/ROBOT/fis.npz].")
@click.option("--plot", is_flag=True, help="Draw Fig. 2-style figures next to the table file.")
def precompute(
    robot: str,
    nodes: int,
    hip_height: float | None,
    mu: float | None,
    no_friction: bool,
    dims: str,
    fz_max: float | None,
    feet: str | None,
    override_path: str | None,
    out: str | None,
    plot: bool,
) -> None:
    """Precompute FFS/pFIS tables for ROBOT (a bundled name or a URDF path)."""
    from fistool.fis.pipeline import run_precompute

    result = run_precompute(
        robot,
        nodes=nodes,
        hip_height_m=hip_height,
        mu=mu,
        friction=not no_friction,
        dims=int(dims),
        fz_max_N=fz_max,
        feet=feet,
        override_path=override_path,
        out=out,
    )
    click.echo(result.summary)
    click.echo(f"tables: {result.path}  ({result.seconds:.2f} s)")
    if plot:
        from fistool.analysis.fis_figures import plot_tables

        for p in plot_tables(result.tables, Path(result.path).parent):
            if p.suffix == ".png":
                click.echo(f"figure: {p}")


@main.command()
@click.argument("tables_file", type=click.Path())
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
