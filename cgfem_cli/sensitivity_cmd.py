"""``cgfem sensitivity STUDY_DIR``: Sobol' indices of the outcomes of a Saltelli study.

Registered by cgfem_cli.main. Reads STUDY_DIR/study.csv and study.resolved.yaml; every problem is
one line, exit 2, before anything is written.
"""

from __future__ import annotations

from pathlib import Path

import click

from cgfem_cli.common import handle_errors


@click.command("sensitivity")
@click.argument("study_dir", type=click.Path(path_type=Path))
@click.option("--outcome", "patterns", multiple=True, metavar="PATTERN",
              help="Only outcomes whose name without its day<d>. prefix matches this glob, e.g. "
                   "slices.total.gag_per_wwi or 'release.*' (repeatable) [default: every outcome].")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Folder for sensitivity.csv and sensitivity.png [default: STUDY_DIR].")
@click.option("--no-figures", is_flag=True, help="Write sensitivity.csv only.")
@handle_errors
def sensitivity(study_dir, patterns, out, no_figures, where):
    """Which sampled keys drive the spread of each outcome of a Saltelli study.

    For every outcome of STUDY_DIR/study.csv (a study with design: saltelli) and every sampled key:
    the first-order Sobol' index S1 (the share of the outcome's variance the key explains alone),
    the total index ST (alone and through interactions) and their bootstrap 95 % confidence
    half-widths (SALib). Cases that did not finish drop their base samples (see the note column);
    an outcome that does not vary gets empty indices and a note. Writes sensitivity.csv and
    sensitivity.png (the key outcomes on their last day).
    """
    from cgfem.study.sensitivity import key_label, key_outcome_rows, run_sensitivity

    table, path, figs = run_sensitivity(study_dir, patterns, out, figures=not no_figures)
    for label, day, g in key_outcome_rows(table):
        ok = g.dropna(subset=["ST"]).sort_values("ST", ascending=False)
        if not len(ok):
            click.echo(f"  {label}, day {day}: {g['note'].iloc[0]}")
            continue
        top = ", ".join(f"{key_label(r['key'])} {r['ST']:.2f}" for _, r in ok.head(3).iterrows())
        click.echo(f"  {label}, day {day}: largest ST {top}")
    click.echo(f"wrote {path}" + "".join(f", {p}" for p in figs))
