"""The ``cgfem`` command line: run, postgrow, validate, material, schema.

Thin and lazy: commands import cgfem's numerical modules only when they run, so ``--help`` and
``validate`` compile nothing. cgfem's own errors become ``error: ...`` lines on stderr with their
exit code (2 bad input, 3 numerical failure); Ctrl-C exits 130; other exceptions keep their traceback.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import click

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


def _print_version(ctx: click.Context, _param, value: bool) -> None:
    if value and not ctx.resilient_parsing:
        from cgfem import __version__

        click.echo(f"cgfem {__version__}")
        ctx.exit()


def _handle_errors(func):
    """Map CgfemError to 'error: ...' lines + its exit code, KeyboardInterrupt to 130.

    The command gets a ``where`` dict and puts ``where["run_dir"]`` there once its folder holds
    results, so that exit 3 and 130 can say where the finished days are.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from cgfem.errors import CgfemError, ConfigError

        where: dict[str, Path] = {}
        try:
            return func(*args, where=where, **kwargs)
        except ConfigError as exc:
            _fail(exc.messages, exc.exit_code)
        except CgfemError as exc:
            lines = str(exc).splitlines() or [type(exc).__name__]
            if exc.exit_code == 3 and "run_dir" in where:
                lines[-1] += f" (finished results are kept in {where['run_dir']})"
            _fail(lines, exc.exit_code)
        except KeyboardInterrupt:
            kept = f"; finished days are kept in {where['run_dir']}" if "run_dir" in where else ""
            _fail([f"interrupted{kept}"], 130)
        except MemoryError as exc:   # outside a run's day loop (which reports it itself): exit 3
            from cgfem.errors import OutOfMemoryError

            line = str(OutOfMemoryError.from_memory_error(exc))
            if "run_dir" in where:
                line += f" (finished results are kept in {where['run_dir']})"
            _fail([line], 3)

    return wrapper


def _fail(lines: list[str], code: int) -> None:
    for line in lines:
        click.echo(f"error: {_printable(line)}", err=True)
    sys.exit(code)


def _printable(line: str) -> str:
    """One line whatever the user typed: control characters (form feed, CR, NUL ...) as escapes."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(line))


def _check_resources(cfg):
    """The size and memory estimate of `cfg`; exit 2 (one line naming mesh) if it cannot fit."""
    from cgfem.resources import check_resources

    return check_resources(cfg)


set_option = click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE",
    help="Override a config key, e.g. --set protocol.permeation.velocity_um_per_s=0.35 (repeatable; "
         "VALUE is YAML: 0.35, [0.1, 0.2], tresca).")
config_argument = click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
fast_option = click.option(
    "--fast", is_flag=True,
    help="Run every trial on the axisymmetric fast path (the same as --set mesh.kind=axisymmetric): "
         "exact for the confined growth protocol these searches run.")
out_option = click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
                          help="Output folder [default: results/<name>].")


@click.group(context_settings=CONTEXT)
@click.option("--version", is_flag=True, expose_value=False, is_eager=True, callback=_print_version,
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
@_handle_errors
def run(config, out, overrides, overwrite, resume, quiet, where):
    """Run the whole protocol of CONFIG.

    Precompression, the growth days (permeation steady state, trigger, growth), then the postgrowth
    tests on postgrowth.days. Results go to --out or results/<name>/.
    """
    from cgfem.config import load_config
    from cgfem.io.rundir import check_resume, check_run_flags, prepare_run_dir, write_resolved_config

    check_run_flags(overwrite, resume)
    cfg = load_config(config, overrides)
    _check_resources(cfg)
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
@_handle_errors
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
    _check_resources(cfg)
    from cgfem.protocol.runner import run_postgrowth

    hold_lock(run_dir)

    where["run_dir"] = run_dir
    run_postgrowth(cfg, run_dir, days=sorted(set(days)) or None)


@cli.command()
@config_argument
@set_option
@_handle_errors
def validate(config, overrides, where):
    """Print the resolved CONFIG or its errors.

    Prints the config with every default filled in and, as YAML comments after it, the run's size and
    memory estimate (exit 0), or one 'error:' line per problem (exit 2; also when the mesh does not
    fit the machine's available memory).
    """
    from cgfem.config import dump_config, load_config

    cfg = load_config(config, overrides)
    est = _check_resources(cfg)
    click.echo(dump_config(cfg), nl=False)
    for line in est.lines():
        click.echo(f"# {line}")


@cli.command()
@config_argument
@set_option
@out_option
@_handle_errors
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
@_handle_errors
@click.option("--markdown", is_flag=True, help="Print the README's key table (markdown) instead.")
def schema(markdown, where):
    """Print the JSON schema of the config.

    Every key with its type, default, bounds and a description naming the unit and paper source.
    With --markdown: one table row per dotted key (the README's "Schema reference";
    `make schema-table` writes it into README.md).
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


def _design_search(kind, config, out, overrides, tol, upper, where, fast=False):
    from cgfem.config import load_config
    from cgfem.io.rundir import prepare_run_dir, write_resolved_config

    cfg = load_config(config, list(overrides) + (["mesh.kind=axisymmetric"] if fast else []))
    _check_resources(cfg)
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


@design.command("min-precompression")
@config_argument
@out_option
@set_option
@fast_option
@click.option("--tol", type=float, default=0.0025, show_default=True,
              help="Bisection tolerance on the precompression strain (fraction).")
@click.option("--max-strain", type=float, default=0.3, show_default=True,
              help="Upper end of the search (fraction of specimen.height_mm).")
@_handle_errors
def min_precompression(config, out, overrides, fast, tol, max_strain, where):
    """Smallest precompression keeping the supply face in compression on every day.

    Each trial runs CONFIG's whole growth protocol (no postgrowth) with
    protocol.precompression.height_mm = specimen.height_mm (1 - strain).
    """
    _design_search("min-precompression", config, out, overrides, tol, max_strain, where, fast)


@design.command("max-velocity")
@config_argument
@out_option
@set_option
@fast_option
@click.option("--tol", type=float, default=0.005, show_default=True,
              help="Bisection tolerance on the velocity (um/s).")
@click.option("--max-velocity", "v_max", type=float, default=2.0, show_default=True,
              help="Upper end of the search (um/s).")
@_handle_errors
def max_velocity(config, out, overrides, fast, tol, v_max, where):
    """Largest permeation velocity with a steady state on every growth day."""
    _design_search("max-velocity", config, out, overrides, tol, v_max, where, fast)


@cli.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("results/paper"),
              show_default=True, help="Root folder of the paper runs.")
@click.option("--configs", "configs_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("configs"), show_default=True, help="Folder with the paper_*.yaml configs.")
@click.option("--quick", is_flag=True, help="The axisymmetric fast path at the paper's resolution "
              "(about a minute instead of ten).")
@click.option("--only", multiple=True, help="Run only these runs (day0, day0_transient, permeation, "
              "shear, day0_holmes_mow, permeation_holmes_mow, shear_holmes_mow); repeatable.")
@click.option("--no-figures", is_flag=True, help="Skip the figures.")
@_handle_errors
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
@_handle_errors
def report(root, where):
    """(Re)write ROOT/REPORT.md from the tables of the paper runs in ROOT."""
    from cgfem.report import write_report

    click.echo(f"wrote {write_report(root)}")


if __name__ == "__main__":  # pragma: no cover
    # `python -m cgfem_cli.main`: run the importable module's cli, whose command modules
    # (plot, study, power, sensitivity, fit) import helpers from cgfem_cli.main and register on it
    from cgfem_cli.main import cli as _cli

    _cli()
else:
    from cgfem_cli.fit_cmd import fit  # noqa: E402  (commands defined in their own modules)
    from cgfem_cli.plot_cmd import plot  # noqa: E402
    from cgfem_cli.sensitivity_cmd import sensitivity  # noqa: E402
    from cgfem_cli.study_cmd import power, study  # noqa: E402

    for _command in (plot, study, power, sensitivity, fit):
        cli.add_command(_command)
