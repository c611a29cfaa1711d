"""``cgfem fit DATA.csv CONFIG --param KEY...``: least-squares calibration (cgfem.fit).

Registered by cgfem_cli.main with ``cli.add_command(fit)``; shared helpers from cgfem_cli.common. Every input (config, --set, --param,
DATA.csv) is checked before the output folder is touched; bad input exits 2 with one line.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from cgfem_cli.common import config_argument, handle_errors, out_option, set_option


@click.command("fit")
@click.argument("data", type=click.Path(dir_okay=False, path_type=Path))
@config_argument
@click.option("--param", "params", multiple=True, metavar="KEY",
              help="A numeric config key to fit, e.g. protocol.growth.rates_percent_per_day.stimulated.pg "
                   "(repeatable).")
@set_option
@out_option
@click.option("--measure", "select", multiple=True, metavar="MEASURE",
              help="Fit only the rows of this measure (a column name, e.g. gag_per_wwi; repeatable) "
                   "[default: every row of the data file].")
@click.option("--max-evaluations", type=click.IntRange(min=1), default=200, show_default=True,
              help="Largest number of least-squares iterations (each costs a run per free key + 1).")
@click.option("--threads", type=click.IntRange(min=1), default=1, show_default=True,
              help="solver.threads of each model run (many short runs: one thread is fastest on small "
                   "meshes; results do not depend on it).")
@click.option("--no-figure", is_flag=True, help="Skip fit.png.")
@click.option("--quiet", "-q", is_flag=True, help="Print only the result table.")
@handle_errors
def fit(data, config, params, overrides, out, select, max_evaluations, threads, no_figure, quiet, where):
    """Fit config keys to DATA.csv (day, measure, slice, value, sd) or to a pilot experiment.

    A pilot file (PILOT.csv: specimen, day, measure, slice, value; one row per measurement of one
    disk) is recognised by its specimen column: each (day, measure, slice) is fitted by its specimen
    mean with sd = between-specimen SD / sqrt(n), and fit.json records n, mean and SD of every group
    and the pooled CV of every (measure, slice). Weighted least squares of (model - value)/sd over the --param keys within their schema bounds;
    each model evaluation is the protocol of a normal run, in memory (no file written). Writes fit.csv
    (estimates, standard errors), residuals.csv, fit.json (correlation matrix, singular values,
    chi-square, notes), fit.png and config.fitted.yaml to --out [default: results/<name>_fit].
    Use --set mesh.kind=axisymmetric for the fast path.
    """
    from cgfem.config import load_config
    from cgfem.config.keys import short_name
    from cgfem.fit import check_params, load_data

    from cgfem.errors import InputError
    from cgfem.fit.pilot import is_pilot_file, load_pilot

    cfg = load_config(config, overrides)
    keys = check_params(list(params), cfg)
    pilot = load_pilot(data, cfg) if is_pilot_file(data) else None
    measurements = pilot.targets() if pilot is not None else load_data(data, cfg)
    for name in select:
        if not any(m.measure == name for m in measurements):
            have = ", ".join(dict.fromkeys(m.measure for m in measurements))
            raise InputError(f"--measure {name}: expected a measure of {data} ({have}), got none of its rows")
    if select:
        measurements = [m for m in measurements if m.measure in select]
    from cgfem import fit as fm
    from cgfem.io.rundir import prepare_run_dir, write_resolved_config

    log = None if quiet else click.echo
    if not quiet:
        what = (f"pilot of {len(pilot.specimens)} disks, {len(measurements)} specimen means"
                if pilot is not None else f"{len(measurements)} data rows")
        click.echo(f"cgfem fit {cfg.name}: {what}, {len(keys)} key(s), mesh.kind = {cfg.mesh.kind}")
    run_dir = prepare_run_dir(out, f"{cfg.name}_fit", overwrite=True)   # input is valid from here
    write_resolved_config(run_dir, cfg)
    where["run_dir"] = run_dir
    result = fm.fit(cfg, measurements, keys, log=log, max_evaluations=max_evaluations,
                    threads=threads)
    fm.write_outputs(run_dir, cfg, result, figure=not no_figure, threads=threads, pilot=pilot,
                     fitted_measures=set(select) or None)
    click.echo(f"{'key':58s} {'initial':>11s} {'estimate':>11s} {'std error':>10s}")
    for r in result.parameter_rows():
        est = f"{r['estimate']:11.5g}" if r["identifiable"] else "    n/ident"
        se = f"{r['standard_error']:10.3g}" if math.isfinite(r["standard_error"]) else "       inf"
        click.echo(f"{r['key']:58s} {r['initial']:11.5g} {est} {se}")
    if len(keys) > 1:
        click.echo("correlation:")
        for k, row in zip(keys, result.correlation):
            click.echo(f"  {short_name(k):24s} "
                       + " ".join(f"{v:6.3f}" if math.isfinite(v) else "   nan" for v in row))
    click.echo(f"chi2 = {result.chi2:.4g}, dof = {result.dof}, reduced chi2 = {result.reduced_chi2:.4g}; "
               f"{result.evaluations} model runs, {result.wall_s:.1f} s")
    if pilot is not None:
        click.echo("pilot spreads (pooled CV over the days, degrees of freedom):")
        for p in pilot.pooled().values():
            cv = f"{100 * p.cv:6.2f} %" if math.isfinite(p.cv) else "   none "
            zero = (f" (mean indistinguishable from 0 on day {', '.join(map(str, p.zero_mean_days))}"
                    + ("" if math.isfinite(p.cv) else ": cgfem power --pilot uses its pooled SD") + ")"
                    if p.zero_mean_days else "")
            click.echo(f"  {p.outcome:34s} CV_p = {cv}, df = {p.df}{zero}")
    for note in result.notes:
        click.echo(f"note: {note}")
    click.echo(f"wrote {run_dir}/fit.csv, residuals.csv, fit.json, config.fitted.yaml"
               + ("" if no_figure else ", fit.png"))
