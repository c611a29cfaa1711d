"""What the ``cgfem`` commands share: the error mapping, common options and the resource check.

Imported by :mod:`cgfem_cli.main` and by the command modules (:mod:`cgfem_cli.fit_cmd`,
:mod:`cgfem_cli.study_cmd`); it imports none of them, so the command modules never import the
module that registers them.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import click

__all__ = ["CONTEXT", "check_resources", "config_argument", "fail", "fast_option", "handle_errors",
           "folder_option", "out_option", "print_version", "scheduler_option", "set_option",
           "workers_option"]

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


def print_version(ctx: click.Context, _param, value: bool) -> None:
    if value and not ctx.resilient_parsing:
        from cgfem.version import __version__

        click.echo(f"cgfem {__version__}")
        ctx.exit()


def handle_errors(func):
    """Map CgfemError to 'error: ...' lines + its exit code ('stopped: ...' for the contact verdict,
    exit 4), KeyboardInterrupt to 130.

    The command gets a ``where`` dict and puts ``where["run_dir"]`` there once its folder holds
    results, so that exit 3, 4 and 130 can say where the finished days are.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from cgfem.errors import CgfemError, ConfigError

        where: dict[str, Path] = {}
        try:
            return func(*args, where=where, **kwargs)
        except ConfigError as exc:
            fail(exc.messages, exc.exit_code)
        except CgfemError as exc:
            lines = str(exc).splitlines() or [type(exc).__name__]
            if exc.exit_code in (3, 4) and "run_dir" in where:
                lines[-1] += f" (finished results are kept in {where['run_dir']})"
            fail(lines, exc.exit_code, getattr(exc, "label", "error"))
        except KeyboardInterrupt:
            kept = f"; finished days are kept in {where['run_dir']}" if "run_dir" in where else ""
            fail([f"interrupted{kept}"], 130)
        except MemoryError as exc:   # outside a run's day loop (which reports it itself): exit 3
            from cgfem.errors import OutOfMemoryError

            line = str(OutOfMemoryError.from_memory_error(exc))
            if "run_dir" in where:
                line += f" (finished results are kept in {where['run_dir']})"
            fail([line], 3)

    return wrapper


def fail(lines: list[str], code: int, label: str = "error") -> None:
    """Print `lines` as '<label>: ...' on stderr and exit with `code` (label "stopped" for the
    contact verdict, exit 4: not an error of the program or the input)."""
    for line in lines:
        click.echo(f"{label}: {printable(line)}", err=True)
    sys.exit(code)


def printable(line: str) -> str:
    """One line whatever the user typed: control characters (form feed, CR, NUL ...) as escapes."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(line))


def check_resources(cfg):
    """The size and memory estimate of `cfg`; exit 2 (one line naming mesh) if it cannot fit."""
    from cgfem.resources import check_resources as estimate

    return estimate(cfg)


set_option = click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE",
    help="Override a config key, e.g. --set protocol.permeation.velocity_um_per_s=0.35 (repeatable; "
         "VALUE is YAML: 0.35, [0.1, 0.2], tresca).")
config_argument = click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
fast_option = click.option(
    "--fast", is_flag=True,
    help="Run every trial on the axisymmetric fast path (the same as --set mesh.kind=axisymmetric): "
         "exact for the confined growth protocol these searches run.")
workers_option = click.option(
    "--workers", type=click.IntRange(min=1), default=None, metavar="N",
    help="Local Dask worker processes, one thread each [default: the machine's cores].")
scheduler_option = click.option(
    "--scheduler", default=None, metavar="ADDRESS",
    help="Submit to an existing Dask cluster (e.g. tcp://host:8786) instead of a local one.")


def folder_option(help_text: str, default=None, **kw):
    """--out FOLDER with its command's help text (every command's output folder option)."""
    return click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=default,
                        help=help_text, **kw)


out_option = folder_option("Output folder [default: results/<name>].")
