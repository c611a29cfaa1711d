"""``cgfem plan PLAN.yaml``: which growth durations to run and how many disks at each (cgfem.plan).

Registered by cgfem_cli.main. The plan file, its base config and the output folder are checked
before any model runs (bad input: one line, exit 2, nothing written); Dask and the FE modules load
when the model runs.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from cgfem_cli.common import folder_option, handle_errors, scheduler_option, workers_option


def _short(key: str) -> str:
    parts = key.split(".")
    return ".".join(parts[-2:]) if len(parts) > 1 else key


@click.command("plan")
@click.argument("plan_file", type=click.Path(dir_okay=False, path_type=Path))
@folder_option("Plan folder [default: results/<name>]. Never overwritten.")
@workers_option
@scheduler_option
@handle_errors
def plan(plan_file, out, workers, scheduler, where):
    """Optimal harvest days and disks per day for estimating config keys.

    Finite-difference Jacobians of PLAN_FILE's measures on every candidate day (one model run at the
    base point, two per estimated key), the Fisher information of each allocation of the specimens,
    and the allocation that optimises the criterion (D, A or se:<key>), compared with the last-day,
    equal and paper designs. Writes plan.csv, plan.json and plan.png (docs/guide-plan.md).
    """
    from cgfem.errors import InputError
    from cgfem.plan.outputs import check_out_dir
    from cgfem.plan.spec import load_plan

    if scheduler is not None and workers is not None:
        raise InputError("--workers and --scheduler exclude each other (the cluster has its own workers)")
    p = load_plan(plan_file)
    out_dir = out if out is not None else Path("results") / p.spec.name
    check_out_dir(out_dir)
    from cgfem.plan.compute import compute_plan
    from cgfem.plan.outputs import write_outputs

    res = compute_plan(p, workers=workers, scheduler=scheduler, log=lambda m: click.echo(m, err=True))
    paths = write_outputs(out_dir, res)
    o = res.optimum
    click.echo(f"criterion {p.spec.criterion}: {o.method} over {o.allocations} allocations of "
               f"{p.specimens} disks to {len(p.days)} candidate days; the optimal design reaches "
               f"{o.efficiency_vs_continuous:.4f} of the continuous optimum")
    head = " ".join(f"{_short(k)[:22]:>22s}" for k in p.keys)
    click.echo(f"{'design':9s} {'criterion':>11s} {'effic.':>7s} {head}   disks per day")
    for name, d in res.designs.items():
        ses = []
        for s, t in zip(d.se, p.theta):
            if math.isnan(s):
                ses.append(f"{'n/ident':>22s}")
            elif math.isinf(s):
                ses.append(f"{'inf':>22s}")
            else:
                ses.append(f"{f'{s:.3g} ({s / abs(t) * 100:.1f} %)' if t else f'{s:.3g}':>22s}")
        alloc = " ".join(f"{day}:{int(n)}" for day, n in zip(p.days, d.n) if n)
        click.echo(f"{name:9s} {d.criterion:11.5g} {d.efficiency:7.3f} {' '.join(ses)}   {alloc}")
    if res.not_identifiable:
        click.echo(f"not identifiable (no SE): {', '.join(res.not_identifiable)}")
    for note in res.notes:
        click.echo(f"note: {note}")
    click.echo("wrote " + ", ".join(str(x) for x in paths))
