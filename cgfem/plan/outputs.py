"""The plan's files: plan.csv, plan.json, plan.png; the output-folder policy.

* ``plan.csv``: one row per (design, candidate day): ``design, day, n_specimens``, then
  ``se.<key>`` for every estimated key (the predicted SE of that design in the key's unit,
  repeated on each of its rows; empty for a key that is not identifiable, ``inf`` for a design
  that cannot estimate every identifiable key) and ``criterion`` (D: log det of the scaled
  information on the identifiable subspace, larger is better; A: the sum of the relative
  variances, smaller is better; se:<key>: that key's SE in its unit, smaller is better).
* ``plan.json``: the plan and run config, the difference steps, for every day and measure the
  model value, its SD and its Jacobian row, the per-day information matrices (one disk), the
  information, SEs, criterion and efficiency of each design, the optimisation (method, number of
  allocations, continuous optimum and its certified bound, efficiencies), identifiability, the
  model runs and notes.
* ``plan.png``: the relative SE of every key per design, and the optimal allocation over the days.

Folder policy as for ``cgfem study``: an existing non-empty folder is never overwritten (one
line, exit 2), checked before any model run and again when the files are written.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cgfem.errors import InputError

__all__ = ["PLAN_CSV", "PLAN_JSON", "PLAN_PNG", "check_out_dir", "plan_table", "write_outputs"]

PLAN_CSV, PLAN_JSON, PLAN_PNG = "plan.csv", "plan.json", "plan.png"
_CRITERION_TEXT = {
    "D": "log det of the information of the scaled keys (theta_i / s_i) on the identifiable subspace; larger "
         "is better; D-efficiency (det_a / det_b)^(1/rank)",
    "A": "sum over the identifiable keys of Var(theta_i) / theta_i^2; smaller is better; efficiency = "
         "criterion_b / criterion_a",
    "se": "standard error of {key} in its unit; smaller is better; efficiency = (SE_b / SE_a)^2",
}


def check_out_dir(out_dir: Path) -> None:
    """InputError (exit 2) if `out_dir` is a file or a non-empty folder; writes nothing."""
    from cgfem.io.lock import LOCK_NAME

    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir} exists and is not a folder; choose another --out")
    if out_dir.is_dir() and any(p.name != LOCK_NAME for p in out_dir.iterdir()):
        raise InputError(f"{out_dir} exists and is not empty; choose another --out (a plan folder is never "
                         f"overwritten)")


def _clean(v):
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def plan_table(res):
    """plan.csv as a DataFrame."""
    import pandas as pd

    keys = res.plan.keys
    rows = []
    for name, d in res.designs.items():
        for day, n in zip(res.plan.days, d.n):
            row = {"design": name, "day": int(day), "n_specimens": int(n)}
            for k, se in zip(keys, d.se):
                row[f"se.{k}"] = se
            row["criterion"] = d.criterion
            rows.append(row)
    return pd.DataFrame(rows, columns=["design", "day", "n_specimens", *[f"se.{k}" for k in keys], "criterion"])


def _allocation(days, n) -> dict:
    return {str(d): (int(x) if float(x).is_integer() else float(x)) for d, x in zip(days, n)}


def plan_document(res) -> dict:
    from cgfem.config import dump_config

    import yaml

    plan, jac, opt = res.plan, res.jac, res.optimum
    keys = plan.keys
    days = plan.days
    crit = _CRITERION_TEXT[plan.criterion].format(key=plan.criterion_key)
    per_day = []
    for i, d in enumerate(days):
        ms = []
        for j, m in enumerate(plan.measures):
            ms.append({"measure": m.measure, "slice": m.slice, "table": m.table, "value": jac.values[i, j],
                       "sd": res.sd[i, j], "jacobian": dict(zip(keys, jac.J[i, j]))})
        per_day.append({"day": d, "measures": ms, "information": res.I_days[i]})
    designs = {}
    for name, dres in res.designs.items():
        designs[name] = {
            "allocation": _allocation(days, dres.n), "criterion": dres.criterion,
            "efficiency_vs_optimal": dres.efficiency,
            "standard_errors": dict(zip(keys, dres.se)),
            "relative_standard_errors": {k: (s / abs(t) if t else None) for k, s, t in zip(keys, dres.se, plan.theta)},
            "information": dres.information,
        }
    ident = res.ident
    doc = {
        "name": plan.spec.name, "description": plan.spec.description,
        "plan": plan.spec.model_dump(mode="json", by_alias=True),
        "keys": keys, "values": plan.theta, "scale": res.scale,
        "criterion": {"name": plan.spec.criterion, "definition": crit,
                      "on": f"the identifiable subspace of the keys (rank {ident.rank} of {len(keys)})"},
        "specimens": plan.specimens, "fixed": {str(d): n for d, n in plan.fixed.items() if n},
        "candidate_days": days,
        "differences": {"scheme": plan.spec.difference, "relative_step": _rel_step(),
                        "steps": [{"key": s.key, "value": s.theta, "h": s.h, "offsets": list(s.offsets),
                                   "formula": s.formula} for s in jac.steps]},
        "measures": [{"measure": m.measure, "slice": m.slice, "table": m.table, "sd": m.sd_text,
                      "relative": m.relative} for m in plan.measures],
        "days": per_day,
        "designs": designs,
        "optimisation": {
            "method": opt.method, "allocations": opt.allocations, "enumeration_limit": res.enumeration_limit,
            "criterion_evaluations": opt.evaluated,
            "continuous_optimum": {"weights_of_free_disks": _allocation(days, opt.continuous_weights),
                                   "allocation": _allocation(days, opt.continuous_n),
                                   "criterion": res.designer.value(opt.continuous_loss),
                                   "certified_bound": res.designer.value(opt.continuous_bound)},
            "efficiency_vs_continuous_optimum": opt.efficiency_vs_continuous,
            "efficiency_vs_certified_bound": opt.efficiency_vs_bound,
            "exchange_starts": {k: {"allocation": _allocation(days, a), "criterion": res.designer.value(v)}
                                for k, (a, v) in opt.starts.items()},
        },
        "identifiability": {
            "rank": ident.rank, "tolerance": ident.tol,
            "eigenvalues_relative": ident.eigenvalues,
            "identifiable": dict(zip(keys, ident.identifiable)),
            "null_projection": dict(zip(keys, ident.null_projection)),
            "not_identifiable": res.not_identifiable,
        },
        "runs": jac.runs, "workers": jac.workers,
        "wall_s": {"model_runs": round(jac.wall_s, 3), "design": round(res.wall_s, 3)},
        "notes": res.notes,
        "run_config": yaml.safe_load(dump_config(plan.cfg)),
    }
    return _clean(doc)


def _rel_step():
    from cgfem.plan.jacobian import REL_STEP

    return REL_STEP


def write_outputs(out_dir: Path, res, figure: bool = True) -> list[Path]:
    """plan.csv, plan.json and plan.png in `out_dir` (created; the folder policy is checked again)."""
    from cgfem.io.atomic import atomic_path, write_json
    from cgfem.io.lock import FolderLock

    out_dir = Path(out_dir)
    check_out_dir(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / PLAN_CSV, out_dir / PLAN_JSON]
    with FolderLock(out_dir, "plan folder"):
        with atomic_path(paths[0]) as tmp:
            plan_table(res).to_csv(tmp, index=False, float_format="%.10g")
        write_json(paths[1], plan_document(res))
        if figure:
            paths.append(plot_plan(out_dir / PLAN_PNG, res))
    return paths


def _short(key: str) -> str:
    parts = key.split(".")
    return ".".join(parts[-2:]) if len(parts) > 1 else key


def plot_plan(path: Path, res) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cgfem.io.atomic import atomic_path

    plan = res.plan
    keys = plan.keys
    names = list(res.designs)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.5, 4.8), gridspec_kw={"width_ratios": [1.25, 1]})
    width = 0.8 / max(1, len(names))
    x = np.arange(len(keys))
    finite = []
    for j, name in enumerate(names):
        d = res.designs[name]
        rel = np.array([s / abs(t) * 100 if t else np.nan for s, t in zip(d.se, plan.theta)])
        ok = np.isfinite(rel) & (rel > 0)
        finite += rel[ok].tolist()
        ax.bar(x[ok] + (j - (len(names) - 1) / 2) * width, rel[ok], width, label=name, color=f"C{j}")
        for i in np.flatnonzero(np.isinf(rel)):
            ax.annotate("∞", (x[i] + (j - (len(names) - 1) / 2) * width, 1), ha="center", va="bottom",
                        xycoords=("data", "axes fraction"), fontsize=9, color=f"C{j}")
    for i in np.flatnonzero(~res.ident.identifiable):
        ax.annotate("not\nidentifiable", (x[i], 0.5), xycoords=("data", "axes fraction"), ha="center",
                    fontsize=8, color="gray")
    ax.set_yscale("log")
    if finite:
        ax.set_ylim(min(finite) / 2, max(finite) * 3)
    ax.set_xticks(x)
    ax.set_xticklabels([_short(k) for k in keys], rotation=20, ha="right", fontsize=8)
    ax.set_xlabel("estimated key")
    ax.set_ylabel("predicted relative standard error SE / |value| (%)")
    ax.set_title(f"SE per design ({plan.specimens} disks, criterion {plan.spec.criterion})", fontsize=10)
    ax.grid(alpha=0.3, axis="y", which="both")
    # one patch per design (a design without a finite SE draws no bar, so its bars cannot label it)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=f"C{j}", label=name) for j, name in enumerate(names)], fontsize=8,
              title="∞: the design cannot estimate the key" if any(np.isinf(res.designs[n].se).any()
                                                                  for n in names) else None,
              title_fontsize=7)
    opt = res.designs["optimal"]
    days = np.array(plan.days)
    step = np.min(np.diff(days)) if days.size > 1 else 1
    bx.bar(days, opt.n, width=0.7 * step, color="C0", label="optimal")
    for d, n in zip(days, opt.n):
        if n:
            bx.annotate(str(int(n)), (d, n), ha="center", va="bottom", fontsize=8)
    fixed = np.array([plan.fixed[d] for d in plan.days])
    if fixed.any():
        bx.bar(days, fixed, width=0.7 * step, color="none", edgecolor="k", hatch="//", label="fixed minimum")
    for j, name in enumerate(names[1:], start=1):
        bx.plot(days, res.designs[name].n, "o--", ms=4, lw=0.8, color=f"C{j}", label=name)
    bx.set_xticks(days)
    bx.set_xlabel("harvest day (growth days)")
    bx.set_ylabel("disks (-)")
    o = res.optimum
    bx.set_title(f"optimal allocation ({o.method}; {o.efficiency_vs_continuous:.3f} of the continuous "
                 f"optimum)", fontsize=10)
    bx.grid(alpha=0.3, axis="y")
    bx.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return path
