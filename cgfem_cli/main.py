"""The ``cgfem`` command line: run, postgrow, validate, material, schema, design, paper, report; the
commands plot, study, power and fit are defined in their own modules and registered here.

Thin and lazy: commands import cgfem's numerical modules only when they run, so ``--help`` and
``validate`` compile nothing. cgfem's own errors become ``error: ...`` lines on stderr with their
exit code (2 bad input, 3 numerical failure or no steady state, 4 contact lost: ``stopped: ...``);
Ctrl-C exits 130; other exceptions keep their traceback.
"""

from __future__ import annotations

from pathlib import Path

import click

from cgfem_cli.common import (CONTEXT, check_resources, config_argument, fast_option, folder_option, handle_errors,
                              out_option, print_version, set_option)
from cgfem_cli.fit_cmd import fit
from cgfem_cli.plan_cmd import plan
from cgfem_cli.plot_cmd import plot
from cgfem_cli.sensitivity_cmd import sensitivity
from cgfem_cli.study_cmd import power, study


@click.group(context_settings=CONTEXT)
@click.option("--version", is_flag=True, expose_value=False, is_eager=True, callback=print_version,
              help="Show the version and exit.")
def cli() -> None:
    """Cartilage growth FE model: explants grown in a steady-state permeation bioreactor."""


@cli.command()
@config_argument
@out_option
@set_option
@click.option("--overwrite", is_flag=True, help="Delete an existing output folder first.")
@click.option("--resume", is_flag=True, help="Continue an earlier run from its last checkpoint.")
@click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")
@handle_errors
def run(config, out, overrides, overwrite, resume, quiet, where):
    """Run the whole protocol of CONFIG.

    Precompression, the growth days (permeation steady state, trigger, growth), then the postgrowth
    tests on postgrowth.days. Results go to --out or results/<name>/.

    \b
    Exit codes:
      0    done
      2    bad input (config, arguments, files); nothing written
      3    numerical failure or no steady state; the finished days are kept
      4    contact lost (protocol.contact_check): on some day the supply-platen solid stress is
           tensile; that day's rows and the days before are kept, then the run stops
      130  interrupted (Ctrl-C); the finished days are kept
    """
    from cgfem.config import load_config
    from cgfem.io.rundir import check_resume, check_run_flags, prepare_run_dir, write_resolved_config

    check_run_flags(overwrite, resume)
    cfg = load_config(config, overrides)
    check_resources(cfg)
    from cgfem.protocol.runner import run_experiment  # numerics load only now, before anything is written

    run_dir = prepare_run_dir(out, cfg.name, overwrite=overwrite, resume=resume)
    if resume:
        check_resume(run_dir, cfg)
    write_resolved_config(run_dir, cfg)
    where["run_dir"] = run_dir
    if not quiet:
        click.echo(f"cgfem run {cfg.name}: {'resuming in' if resume else 'writing to'} {run_dir}")
    run_experiment(cfg, run_dir, resume=resume, quiet=quiet)
    if not quiet:
        click.echo(f"done: results in {run_dir}")


@cli.command()
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--day", "days", type=int, multiple=True, metavar="N",
              help="Growth day whose checkpoint is tested (repeatable) [default: postgrowth.days].")
@set_option
@handle_errors
def postgrow(run_dir, days, overrides, where):
    """Postgrowth tests on the checkpoints of RUN_DIR.

    Transfer to the CC chamber, confined compression, release and slicing, starting from
    RUN_DIR/checkpoints/day_NNN.npz of an earlier run, with RUN_DIR/config.resolved.yaml.
    """
    from cgfem.config import load_config
    from cgfem.errors import InputError
    from cgfem.io.lock import hold_lock
    from cgfem.io.rundir import RESOLVED_CONFIG

    path = run_dir / RESOLVED_CONFIG
    if not path.is_file():
        raise InputError(f"{path}: not found; RUN_DIR must be the folder of an earlier 'cgfem run'")
    cfg = load_config(path, overrides)
    late = [d for d in days if not 0 <= d <= cfg.protocol.growth.days]
    if late:
        raise InputError(f"--day {late[0]}: expected a day in 0..protocol.growth.days = {cfg.protocol.growth.days}")
    check_resources(cfg)
    from cgfem.protocol.runner import run_postgrowth

    hold_lock(run_dir)

    where["run_dir"] = run_dir
    run_postgrowth(cfg, run_dir, days=sorted(set(days)) or None)


@cli.command()
@config_argument
@set_option
@handle_errors
def validate(config, overrides, where):
    """Print the resolved CONFIG or its errors.

    Prints the config with every default filled in and, as YAML comments after it, the run's size and
    memory estimate (exit 0), or one 'error:' line per problem (exit 2; also when the mesh does not
    fit the machine's available memory).
    """
    from cgfem.config import dump_config, load_config

    cfg = load_config(config, overrides)
    est = check_resources(cfg)
    click.echo(dump_config(cfg), nl=False)
    for line in _rate_lines(cfg):
        click.echo(f"# {line}")
    for line in est.lines():
        click.echo(f"# {line}")


def _rate_lines(cfg) -> list[str]:
    """The growth rates each increment uses (per-increment lists, time law), when they change in time."""
    g = cfg.protocol.growth
    r = g.rates_percent_per_day
    lists = any(isinstance(getattr(getattr(r, s), c), tuple) for s in ("unstimulated", "stimulated")
                for c in ("pg", "col"))
    if not (lists or g.rate_law == "time_decay") or g.days == 0:
        return []
    from cgfem.growth.params import growth_params_from_config

    table = growth_params_from_config(cfg).rate_array(g.days)
    law = f" x exp(-t dt / {g.decay_days:g} day)" if g.rate_law == "time_decay" else ""
    out = [f"growth rates of increment t (day t -> t + 1), %/day{law}: unstimulated PG, COL; stimulated PG, COL"]
    out += [f"  t = {t:2d}: " + ", ".join(f"{v:.6g}" for v in table[t].ravel()) for t in range(g.days)]
    return out


@cli.command()
@config_argument
@set_option
@out_option
@handle_errors
def material(config, overrides, out, where):
    """Day-0 material point: F0c and confined compression.

    Solves the collagen prestretch F0c and the drained confined compression of one homogeneous
    element at postgrowth.cc_strains; writes material.csv to --out or results/<name>/.
    """
    from cgfem.config import load_config
    from cgfem.io.rundir import default_run_dir

    cfg = load_config(config, overrides)
    from cgfem.material import write_material

    out_dir = out if out is not None else default_run_dir(cfg.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    F0c, table = write_material(cfg, out_dir)
    click.echo("F0c (collagen prestretch, day 0) =")
    for row in F0c:
        click.echo("  [" + "  ".join(f"{float(v):8.5f}" for v in row) + "]")
    click.echo(table.to_string(index=False) if hasattr(table, "to_string") else str(table))
    click.echo(f"wrote {out_dir / 'material.csv'}")


@cli.command()
@handle_errors
@click.option("--markdown", is_flag=True, help="Print the key table (markdown) of docs/reference-config.md instead.")
def schema(markdown, where):
    """Print the JSON schema of the config.

    Every key with its type, default, bounds and a description naming the unit and paper source.
    With --markdown: one table row per dotted key (the "Schema reference" of docs/reference-config.md;
    `make docs` writes it there).
    """
    import json

    from cgfem.config import Config

    if markdown:
        from cgfem.config.schema_table import schema_table

        click.echo(schema_table(), nl=False)
        return
    click.echo(json.dumps(Config.model_json_schema(), indent=2))


@cli.group()
def design() -> None:
    """Experimental-design searches by bisection over full protocol runs."""


def _design_search(kind, config, out, overrides, tol, upper, where, fast=False, coverage=None,
                   workers=None, scheduler=None, samples=None):
    from cgfem_cli.design_cmd import design_coverage, is_study_file, check_single_disk_flags

    if is_study_file(config):
        design_coverage(kind, config, out, overrides, tol, upper, where, fast, coverage, workers, scheduler,
                        samples)
        return
    check_single_disk_flags(config, coverage, workers, scheduler, samples)
    from cgfem.config import load_config
    from cgfem.io.rundir import prepare_run_dir, write_resolved_config

    cfg = load_config(config, list(overrides) + (["mesh.kind=axisymmetric"] if fast else []))
    check_resources(cfg)
    from cgfem import design as dz

    run_dir = prepare_run_dir(out, f"{cfg.name}_design_{kind.replace('-', '_')}", overwrite=True)
    write_resolved_config(run_dir, cfg)
    where["run_dir"] = run_dir
    name = "precompression_strain" if kind == "min-precompression" else "velocity_um_per_s"
    report = lambda t: click.echo(f"  trial {t.iteration:2d}: {name} = {t.value:.4f} -> "
                                  f"{'ok ' if t.feasible else 'no '} "
                                  f"(days {t.days_completed}, max supply stress_zz "
                                  f"{t.max_supply_stress_zz_MPa:+.4f} MPa, {t.wall_s:.0f} s)"
                                  + (f" {t.reason}" if t.reason and not t.feasible else ""))
    click.echo(f"cgfem design {kind} {cfg.name}: trials in {run_dir}")
    if kind == "min-precompression":
        best, trials = dz.min_precompression(cfg, run_dir, strain_hi=upper, tol=tol, report=report)
    else:
        best, trials = dz.max_velocity(cfg, run_dir, v_hi_um_per_s=upper, tol=tol, report=report)
    table = dz.trials_table(trials, name)
    csv = run_dir / f"design_{kind.replace('-', '_')}.csv"
    from cgfem.io.atomic import atomic_path

    with atomic_path(csv) as tmp:
        table.to_csv(tmp, index=False)
    click.echo(table.drop(columns=["reason"]).to_string(index=False))
    if best is None:
        click.echo(f"no feasible {name} in the searched range (see {csv})")
    else:
        click.echo(f"result: {name} = {best:.4f} (tolerance {tol:g}); table in {csv}")


def _design_command(kind: str, doc: str, tol: float, tol_help: str, upper_option: str, upper: float,
                    upper_help: str):
    """`cgfem design KIND CONFIG`: the bisection of :func:`_design_search` with its two numbers
    (and, for a study file, the coverage options of `cgfem_cli.design_cmd`)."""
    from cgfem_cli.design_cmd import coverage_options

    def command(config, out, overrides, fast, tol, upper, coverage, workers, scheduler, samples, where):
        _design_search(kind, config, out, overrides, tol, upper, where, fast, coverage, workers, scheduler,
                       samples)

    command.__name__ = kind.replace("-", "_")
    command.__doc__ = doc
    decorators = [handle_errors, *coverage_options,
                  click.option(upper_option, "upper", type=float, default=upper, show_default=True,
                               help=upper_help),
                  click.option("--tol", type=float, default=tol, show_default=True, help=tol_help),
                  fast_option, set_option, out_option, config_argument, design.command(kind)]
    for decorate in decorators:
        command = decorate(command)
    return command


min_precompression = _design_command(
    "min-precompression", """Smallest precompression keeping the supply face in compression on every day.

    Each trial runs CONFIG's whole growth protocol (no postgrowth) with
    protocol.precompression.height_mm = specimen.height_mm (1 - strain).

    CONFIG may be a study file (it has vary/design) with --coverage C: the strain at which at
    least the fraction C of the study's disks keeps contact every day (one search per disk,
    design_cases.csv).
    """, 0.0025, "Bisection tolerance on the precompression strain (fraction).",
    "--max-strain", 0.3, "Upper end of the search (fraction of specimen.height_mm).")
max_velocity = _design_command(
    "max-velocity", """Largest permeation velocity with a steady state on every growth day.

    CONFIG may be a study file (it has vary/design) with --coverage C: the velocity at which at
    least the fraction C of the study's disks has a steady state and keeps contact every day
    (one search per disk, design_cases.csv).
    """,
    0.005, "Bisection tolerance on the velocity (um/s).",
    "--max-velocity", 2.0, "Upper end of the search (um/s).")


@cli.command()
@folder_option("Root folder of the paper runs.", default=Path("results/paper"), show_default=True)
@click.option("--configs", "configs_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("configs"), show_default=True, help="Folder with the paper_*.yaml configs.")
@click.option("--quick", is_flag=True, help="The axisymmetric fast path at the paper's resolution "
              "(about a minute instead of ten).")
@click.option("--only", multiple=True, help="Run only these runs (day0, day0_transient, permeation, "
              "shear, day0_holmes_mow, permeation_holmes_mow, shear_holmes_mow); repeatable.")
@click.option("--no-figures", is_flag=True, help="Skip the figures.")
@handle_errors
def paper(out, configs_dir, quick, only, no_figures, where):
    """Reproduce the paper: its five specimens, the day-20 run, figures and REPORT.md."""
    from cgfem.paper import run_paper

    where["run_dir"] = out
    runs = run_paper(out, configs_dir, quick=quick, figures=not no_figures, only=list(only) or None,
                     log=click.echo)
    click.echo(f"report: {out / 'REPORT.md'}")
    for r in runs:
        click.echo(f"  {r.key:24s} {r.status:20s} {r.wall_s:7.0f} s")


@cli.command()
@click.argument("root", type=click.Path(file_okay=False, path_type=Path))
@handle_errors
def report(root, where):
    """(Re)write ROOT/REPORT.md from the tables of the paper runs in ROOT."""
    from cgfem.report import write_report

    click.echo(f"wrote {write_report(root)}")


for _command in (plot, study, power, sensitivity, fit, plan):        # commands defined in their own modules
    cli.add_command(_command)


if __name__ == "__main__":  # pragma: no cover
    cli()
