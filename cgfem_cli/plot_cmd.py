"""``cgfem plot RUN_DIR``: redraw the paper's Figs. 7-12 from a run folder's tables.

Registered by cgfem_cli.main with ``cli.add_command(plot)``; self-contained (its own error mapping), so it
also works attached to any click group. Imports matplotlib only when it runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from cgfem_cli.common import folder_option


@click.command("plot")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@folder_option("Folder for the PNG files [default: RUN_DIR/figures].")
@click.option("--day", type=click.IntRange(min=0), default=None, metavar="N",
              help="Postgrowth day of Figs. 11-12 and the day compared with day 0 in Figs. 8-10 "
                   "[default: every postgrowth day; the last one for Figs. 11-12].")
@click.option("--scale", type=click.FloatRange(min=0), default=5.0, show_default=True,
              help="Deformation scale factor of the released specimen in Figs. 11-12 (the paper: 5).")
@click.option("--scale-part", type=click.Choice(["displacement", "nonuniform"]), default="nonuniform",
              show_default=True,
              help="What --scale multiplies: the whole displacement, or only its part beyond a uniform "
                   "stretch (true overall size, curvature exaggerated).")
@click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")
def plot(run_dir, out, day, scale, scale_part, quiet):
    """Draw figures/*.png, the counterparts of the paper's Figs 7-12, from RUN_DIR's tables.

    Fig. 7 from tables/profiles.csv and daily.csv, Figs. 8 and 10 from slices.csv, Fig. 9 from
    release.csv, Figs. 11-12 from vtu/released_day_NNN.vtu. Figures whose tables are missing are
    skipped with a note. Exit 2 if RUN_DIR holds nothing to draw or a table is corrupt.
    """
    from cgfem.errors import CgfemError, InputError

    try:
        from cgfem.figures import plot_run

        result = plot_run(run_dir, out_dir=out, day=day, scale=scale, scale_part=scale_part)
        if not result:
            raise InputError(f"{run_dir}: nothing to draw ({'; '.join(result.skipped)})")
    except CgfemError as exc:
        for line in str(exc).splitlines() or [type(exc).__name__]:
            click.echo(f"error: {line}", err=True)
        sys.exit(exc.exit_code)
    if not quiet:
        for path in result:
            click.echo(f"wrote {path}")
        for note in result.skipped:
            click.echo(f"skipped {note}")
