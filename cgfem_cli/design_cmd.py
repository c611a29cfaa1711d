"""``cgfem design KIND STUDY.yaml --coverage C``: the study-file branch of the design commands.

Used by :mod:`cgfem_cli.main` (which defines ``cgfem design``); the searches are
:mod:`cgfem.design_coverage`. Bad input (coverage outside (0, 1], --coverage with a run config,
a study file without --coverage, ...) is one line, exit 2, before anything is written.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from cgfem_cli.common import check_resources

__all__ = ["check_single_disk_flags", "coverage_options", "design_coverage", "is_study_file"]

coverage_options = [
    click.option("--samples", type=click.IntRange(min=1), default=None, metavar="N",
                 help="With a study file: replace its samples (a smaller population)."),
    click.option("--scheduler", default=None, metavar="ADDRESS",
                 help="With a study file: run the per-disk searches on an existing Dask cluster."),
    click.option("--workers", type=click.IntRange(min=1), default=None, metavar="N",
                 help="With a study file: local Dask worker processes [default: the machine's cores]."),
    click.option("--coverage", type=float, default=None, metavar="C",
                 help="With a study file (vary/design) instead of a run config: the value at which at "
                      "least the fraction C in (0, 1] of its disks is feasible."),
]


def is_study_file(path: Path) -> bool:
    """A study file is a YAML mapping with `vary` or `design` (a run config has neither); an
    unreadable file is left to the run-config loader, which reports it."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    return isinstance(data, dict) and ("vary" in data or "design" in data)


def check_single_disk_flags(config, coverage, workers, scheduler, samples) -> None:
    from cgfem.errors import InputError

    for flag, value in (("--coverage", coverage), ("--workers", workers), ("--scheduler", scheduler),
                        ("--samples", samples)):
        if value is not None:
            raise InputError(f"{flag}: only with a study file (one with vary/design); {config} is a run config")


def design_coverage(kind, config, out, overrides, tol, upper, where, fast, coverage, workers, scheduler,
                    samples) -> None:
    from cgfem.design_coverage import KINDS, check_coverage
    from cgfem.errors import InputError

    if coverage is None:
        raise InputError(f"{config}: a study file; give --coverage C, the fraction of its disks in (0, 1] "
                         f"(or a run config for one disk)")
    coverage = check_coverage(coverage)
    if workers is not None and scheduler is not None:
        raise InputError("--workers and --scheduler exclude each other (the cluster has its own workers)")
    if not tol > 0:
        raise InputError(f"--tol: expected a number > 0, got {tol:g}")
    if not upper > 0:
        raise InputError(f"upper end of the search: expected a number > 0, got {upper:g}")
    from cgfem.study.spec import load_study

    st = load_study(config, list(overrides) + (["mesh.kind=axisymmetric"] if fast else []), samples)
    check_resources(st.cases[0].cfg)
    from cgfem.config import dump_config, load_config_dict
    from cgfem.design_coverage import run_coverage
    from cgfem.io.atomic import atomic_path, atomic_write_text
    from cgfem.io.rundir import RESOLVED_CONFIG, prepare_run_dir

    run_dir = prepare_run_dir(out, f"{st.spec.name}_design_{kind.replace('-', '_')}", overwrite=True)
    where["run_dir"] = run_dir
    atomic_write_text(run_dir / "study.resolved.yaml", st.resolved_yaml())
    atomic_write_text(run_dir / RESOLVED_CONFIG, dump_config(load_config_dict(st.base_data)))
    col, what = KINDS[kind]
    click.echo(f"cgfem design {kind} {st.spec.name}: {len(st.cases)} disks, coverage {coverage:g} "
               f"({what}, per disk) -> {run_dir}", err=True)
    res = run_coverage(st, kind, coverage, upper, tol, workers=workers, scheduler=scheduler,
                       log=lambda m: click.echo(m, err=True))
    csv = run_dir / "design_cases.csv"
    with atomic_path(csv) as tmp:
        res.table.to_csv(tmp, index=False, float_format="%.10g")
    atomic_write_text(run_dir / "design_coverage.json", json.dumps(res.summary(), indent=2) + "\n")
    th = res.table[col]
    click.echo(f"{int(th.notna().sum())} of {res.n_cases} disks have a threshold in the searched range; "
               f"{res.k_required} must be feasible for coverage {coverage:g}")
    if res.value is None:
        click.echo(f"no {col} in the searched range covers {coverage:g} of the disks (see {csv})")
    else:
        note = " (the upper end of the search: the value is at least this)" if res.at_search_end else ""
        click.echo(f"result: {col} = {res.value:.4f} for coverage {coverage:g} (tolerance {tol:g}){note}; "
                   f"per-disk table in {csv}")
