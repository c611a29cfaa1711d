"""``cgfem study STUDY.yaml`` (parameter studies / Monte Carlo on Dask) and ``cgfem power STUDY_DIR``.

Registered by cgfem_cli.main. Validation (the study file, its base config, every generated case
config) loads no numerical module and writes nothing; Dask and the FE modules load when cases run.
"""

from __future__ import annotations

from pathlib import Path

import click

from cgfem_cli.common import fail, folder_option, handle_errors, scheduler_option, workers_option


@click.command("study")
@click.argument("study_file", type=click.Path(dir_okay=False, path_type=Path))
@folder_option("Study folder [default: results/<name>]. Never overwritten; see --resume.")
@workers_option
@scheduler_option
@click.option("--resume", is_flag=True, help="Continue a study folder: finished cases are skipped.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Add a fixed override to the study's set (repeatable), e.g. --set mesh.n_radial=6.")
@click.option("--samples", type=click.IntRange(min=1), default=None, metavar="N",
              help="Replace the study's samples (e.g. a quick pilot of a large Monte Carlo).")
@click.option("--dry-run", is_flag=True, help="Validate and list the cases; write nothing.")
@click.option("--keep-cases", is_flag=True, help="Keep every case as a full run folder (checkpoints, "
              "run.json: cgfem postgrow works on it) instead of its tables only.")
@handle_errors
def study(study_file, out, workers, scheduler, resume, overrides, samples, dry_run, keep_cases, where):
    """Run a parameter study or Monte Carlo of STUDY_FILE.

    Every case is evaluated in memory; OUT/cases/case_NNNN/ keeps its case.json (status, reason),
    config.resolved.yaml and tables/ (with --keep-cases: a full run folder as cgfem run writes it);
    OUT/study.csv has one row per finished case: the varied values, status (done, no_steady_state,
    contact_lost, failed), reason, contact_lost_day and every outcome (day<d>.daily.*,
    day<d>.slices.<S|M|D|total>.*, day<d>.release.*).
    """
    from cgfem.errors import InputError
    from cgfem.study.spec import load_study

    if scheduler is not None and workers is not None:
        raise InputError("--workers and --scheduler exclude each other (the cluster has its own workers)")
    st = load_study(study_file, overrides, samples)
    out_dir = out if out is not None else Path("results") / st.spec.name
    from cgfem.study.execute import prepare_study_dir

    todo = prepare_study_dir(st, out_dir, resume)
    click.echo(f"cgfem study {st.spec.name}: {len(st.cases)} cases ({st.spec.design}), "
               f"{len(todo)} to run -> {out_dir}", err=True)
    if st.from_fit is not None:
        fd = st.from_fit
        kept = "".join(f"; {k} kept at the fitted config's {v:.6g} (not identifiable)" for k, v in fd.fixed.items())
        click.echo(f"from_fit {fd.folder}: {len(fd.keys)} keys drawn jointly from the fit's normal; rejected "
                   f"fraction {fd.rejected_fraction:.4f} ({fd.rejected} of {fd.drawn} draws outside the schema "
                   f"bounds){kept}", err=True)
    if dry_run:
        for case in st.cases:
            click.echo(f"{case.name} " + " ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}"
                                                  for k, v in case.values.items()))
        return
    from cgfem.study.execute import run_study

    where["run_dir"] = out_dir
    try:
        res = run_study(st, out_dir, workers=workers, scheduler=scheduler, resume=resume, keep_cases=keep_cases,
                        log=lambda m: click.echo(m, err=True))
    except KeyboardInterrupt:
        fail([f"interrupted; finished cases are kept in {out_dir} (continue with --resume)"], 130)
    click.echo(f"done: {res.done} done, {res.no_steady_state} no_steady_state, {res.contact_lost} contact_lost, "
               f"{res.failed} failed "
               f"({res.skipped} skipped) in {res.wall_s:.1f} s on {res.workers} workers; table "
               f"{out_dir / 'study.csv'}")


@click.command("power")
@click.argument("study_dir", type=click.Path(file_okay=False, path_type=Path))
@click.argument("other_dir", type=click.Path(file_okay=False, path_type=Path), required=False)
@click.option("--alpha", type=float, default=None, help="Two-sided significance level [study power.alpha or 0.05].")
@click.option("--power", "target", type=float, default=None, help="Target power [study power.power or 0.8].")
@click.option("--n-max", type=int, default=None, help="Largest feasible n per group [study power.n_max or 30].")
@click.option("--measurement-sd", "meas", multiple=True, metavar="OUTCOME=SD",
              help="Measurement error SD of an outcome (glob pattern allowed) in its unit, or P% of the "
                   "group-a mean, e.g. release.edge_lift_um=5 or 'slices.*.gag_per_wwi=8%' (repeatable).")
@folder_option("Folder for power.csv and the figures [default: STUDY_DIR].")
@click.option("--no-figures", is_flag=True, help="Write power.csv only.")
@click.option("--pilot", type=click.Path(dir_okay=False, path_type=Path), default=None, metavar="PILOT.csv",
              help="A pilot experiment (specimen, day, measure, slice, value): the group SD of every outcome it "
                   "measured is its pooled CV x the model mean (sd_source pilot), with n_upper from the CV's "
                   "80 % upper confidence limit and, for a parameter-uncertainty study, the assurance.")
@handle_errors
def power(study_dir, other_dir, alpha, target, n_max, meas, out, no_figures, pilot, where):
    """Specimens per group to detect each predicted difference.

    From the Monte Carlo spread of every outcome in STUDY_DIR/study.csv (and OTHER_DIR's, to compare
    two protocols): day d vs day 0, drain slice vs supply slice, study A vs B, for a two-sided
    two-sample t-test (noncentral t), over the done cases only. Prints and writes to power.json the
    number and fraction of each verdict (done, no_steady_state, contact_lost, failed) per study.
    Writes power.csv, power.json, power_n_vs_day.png, power_n_vs_effect.png.
    """
    import yaml

    from cgfem.errors import InputError
    from cgfem.study.power_run import run_power

    user = {}
    for item in meas:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--measurement-sd {item}: expected OUTCOME=SD, got {item!r}")
        user[key.strip()] = yaml.safe_load(raw)
    table, path, figs, opt = run_power(study_dir, other_dir, out, alpha, target, n_max, user,
                                       figures=not no_figures, pilot=pilot)
    for v in table.attrs.get("verdicts", []):
        click.echo(verdict_line(v))
    key = table[table["outcome"].isin(["slices.total.gag_per_wwi", "slices.total.col_per_wwi",
                                       "slices.total.H_A_30_MPa", "release.edge_lift_um",
                                       "slices.D.gag_per_wwi"])]
    if len(key):
        last = key.sort_values("day").groupby(["outcome", "comparison"]).tail(1)
        click.echo(f"specimens per group (alpha {opt.alpha:g}, power {opt.power:g}, n_max {opt.n_max}):")
        for _, r in last.iterrows():
            n = "> n_max" if r["n_per_group"] is None or str(r["n_per_group"]) == "<NA>" else str(r["n_per_group"])
            extra = ""
            if opt.pilot is not None and r["sd_source"] == "pilot":
                show = lambda v: "> n_max" if str(v) == "<NA>" else str(v)  # noqa: E731
                extra = f", n_upper = {show(r['n_upper'])}" + (
                    f", n_assurance = {show(r['n_assurance'])}" if opt.uncertainty else "") + " (pilot SD)"
            click.echo(f"  {r['comparison']:16s} {r['outcome']:28s} day {int(r['day']):3d}: "
                       f"effect {r['effect_percent']:+7.2f} %  n = {n}{extra}")
    click.echo(f"wrote {path}, {path.with_name('power.json')}" + "".join(f", {p}" for p in figs))


def verdict_line(v: dict) -> str:
    """'study A (DIR): N cases: n done (x %), ... ; power uses the n done' from `verdict_summary`."""
    from cgfem.study.power_run import VERDICTS

    words = list(VERDICTS) + [k[2:] for k in v if k.startswith("n_") and k != "n_cases_total"
                              and k[2:] not in VERDICTS]
    parts = ", ".join(f"{v[f'n_{w}']} {w} ({100 * v[f'fraction_{w}']:.1f} %)" for w in words)
    return (f"study {v['study']} ({v['dir']}): {v['n_cases_total']} cases: {parts}; "
            f"power uses the {v['n_done']} done")
