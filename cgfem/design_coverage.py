"""A protocol value for a population of disks: `cgfem design KIND STUDY.yaml --coverage C`.

For every case (disk) of a study, the single-disk search of `cgfem.design` finds its threshold by
bisection over full protocol evaluations (one Dask task per case, on the workers of
`cgfem.study.execute`):

* ``min-precompression``: the smallest precompression strain s_i with the supply face in
  compression (solid stress_zz < 0 at the platen) on every permeation day;
* ``max-velocity``: the largest permeation velocity v_i with a steady state AND the supply face in
  compression on every day.

The answer is the value at which at least the fraction C of the disks is feasible: with the n
per-case thresholds sorted and k = ceil(C n), the k-th smallest s_i (the empirical C-quantile of
the minimum strains, `inverted_cdf`) for min-precompression, the k-th largest v_i (the empirical
(1 - C)-quantile of the maximum velocities) for max-velocity. A case without a threshold in the
searched range counts as infeasible at every value of it (min-precompression: contact lost up to
the upper end; max-velocity: infeasible already at 0 um/s).

Monotonicity assumption (the same as the single-disk search's): each disk's feasibility switches
once over the searched range, from infeasible to feasible with increasing precompression, from
feasible to infeasible with increasing velocity. Then the fraction of feasible disks is monotone
in the value and the k-th threshold is where it reaches C: at every value at or beyond the answer
at least k disks are feasible, and more than the bisection tolerance before it fewer than k are.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from cgfem.errors import InputError

__all__ = ["KINDS", "CoverageResult", "case_threshold", "coverage_value", "run_coverage"]

#: kind -> (threshold column of design_cases.csv, what the threshold is)
KINDS = {
    "min-precompression": ("min_precompression_strain",
                           "smallest precompression strain with contact on every day"),
    "max-velocity": ("max_velocity_um_per_s",
                     "largest velocity with a steady state and contact on every day"),
}


@dataclass
class CoverageResult:
    kind: str
    coverage: float
    value: float | None        # None: no value in the searched range reaches the coverage
    n_cases: int
    k_required: int            # disks that must be feasible: ceil(coverage n)
    table: object              # design_cases.csv (pandas DataFrame, case order)
    at_search_end: bool = False  # the answer is the search's upper end (max-velocity: at least it)
    wall_s: float = 0.0

    def summary(self) -> dict:
        col = KINDS[self.kind][0]
        th = self.table[col]
        return {"kind": self.kind, "coverage": self.coverage, col: self.value,
                "n_cases": self.n_cases, "k_required": self.k_required,
                "n_cases_with_threshold": int(th.notna().sum()),
                "at_search_end": self.at_search_end, "wall_s": round(self.wall_s, 3),
                "quantile": ("k-th smallest per-case minimum strain" if self.kind == "min-precompression"
                             else "k-th largest per-case maximum velocity") + ", k = ceil(coverage n_cases)"}


def check_coverage(coverage) -> float:
    if coverage is None or isinstance(coverage, bool) or not isinstance(coverage, (int, float)) \
            or not math.isfinite(coverage) or not 0.0 < coverage <= 1.0:
        raise InputError(f"--coverage: expected a fraction in (0, 1], got {coverage}")
    return float(coverage)


def case_threshold(kind: str, config_yaml: str, upper: float, tol: float, refine: bool = False) -> dict:
    """One case's threshold (a worker task): {threshold (None when none in [0, upper]), trials,
    reason, wall_s}. Never raises for a numerical or input problem of the case. `refine`: the
    study's refine_on_capacity (a trial stopped by a mesh verdict reruns at the finer mesh)."""
    import yaml

    from cgfem import design
    from cgfem.config import load_config_dict

    t0 = time.perf_counter()
    try:
        cfg = load_config_dict(yaml.safe_load(config_yaml))
        if kind == "min-precompression":
            best, trials = design.min_precompression(cfg, None, strain_hi=upper, tol=tol, refine=refine)
        else:
            best, trials = design.max_velocity(cfg, None, v_hi_um_per_s=upper, tol=tol, contact=True,
                                               refine=refine)
    except Exception as exc:  # a bug in one case must not stop the search: its reason says it
        return {"threshold": None, "trials": 0, "reason": f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                "wall_s": round(time.perf_counter() - t0, 3)}
    reason = ""
    if best is None:
        last = trials[-1] if trials else None
        where = f"up to {upper:g}" if kind == "min-precompression" else "even at 0 um/s"
        reason = f"no feasible value {where}" + (f": {' '.join(last.reason.split())}" if last and last.reason else "")
    elif kind == "max-velocity" and best >= upper:
        reason = f"feasible up to the upper end of the search ({upper:g} um/s): the maximum is at least this"
    return {"threshold": best, "trials": len(trials), "reason": reason,
            "wall_s": round(time.perf_counter() - t0, 3)}


def coverage_value(kind: str, thresholds, coverage: float) -> tuple[float | None, int]:
    """(the value covering `coverage` of the cases, k = ceil(coverage n)); None thresholds are
    infeasible everywhere. None when the k-th value is such a case."""
    n = len(thresholds)
    if n == 0:
        raise InputError("the study has no cases")
    k = max(1, math.ceil(coverage * n - 1e-9 * n))
    if kind == "min-precompression":
        vals = sorted(math.inf if t is None or not math.isfinite(t) else float(t) for t in thresholds)
    else:
        vals = sorted((-math.inf if t is None or not math.isfinite(t) else float(t) for t in thresholds),
                      reverse=True)
    v = vals[k - 1]
    return (v if math.isfinite(v) else None), k


def run_coverage(study, kind: str, coverage: float, upper: float, tol: float, workers: int | None = None,
                 scheduler: str | None = None, log=None, warm: bool = True) -> CoverageResult:
    """The per-case searches of `study` on Dask and the coverage value (see the module doc)."""
    import os

    import numpy as np
    import pandas as pd

    from cgfem.config import dump_config
    from cgfem.study.execute import _start, _stop, warm_up

    if kind not in KINDS:
        raise InputError(f"design kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    coverage = check_coverage(coverage)
    log = log or (lambda msg: None)
    t0 = time.perf_counter()
    if warm and scheduler is None:
        warm_up(study.base_data)
    client, cluster, n_workers = _start(workers or os.cpu_count() or 1, scheduler)
    results: dict[str, dict] = {}
    try:
        from distributed import as_completed

        if scheduler is not None and warm:
            client.submit(warm_up, study.base_data, pure=False).result()
        futures = {client.submit(case_threshold, kind, dump_config(c.cfg), upper, tol,
                                 study.spec.refine_on_capacity,
                                 key=f"cgfem-design-{study.spec.name}-{c.name}", pure=False): c
                   for c in study.cases}
        col = KINDS[kind][0]
        for fut in as_completed(futures):
            case = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # the worker died: the case has no threshold
                res = {"threshold": None, "trials": 0, "reason": f"worker lost: {type(exc).__name__}: {exc}",
                       "wall_s": 0.0}
            results[case.name] = res
            th = res["threshold"]
            log(f"[{time.perf_counter() - t0:7.1f} s] {case.name}: {col} = "
                + (f"{th:.4f}" if th is not None else "none") + f" ({res['trials']} trials, {res['wall_s']:.1f} s)"
                + (f" {res['reason']}" if res["reason"] else "") + f" | {len(results)}/{len(study.cases)}")
    finally:
        _stop(client, cluster)
    col = KINDS[kind][0]
    rows = [{"case": c.name, **c.values, col: results[c.name]["threshold"], "trials": results[c.name]["trials"],
             "reason": results[c.name]["reason"], "wall_s": results[c.name]["wall_s"]} for c in study.cases]
    table = pd.DataFrame(rows, columns=["case", *study.columns, col, "trials", "reason", "wall_s"])
    table[col] = np.asarray([np.nan if v is None else v for v in table[col]], dtype=float)
    value, k = coverage_value(kind, [results[c.name]["threshold"] for c in study.cases], coverage)
    at_end = kind == "max-velocity" and value is not None and value >= upper
    return CoverageResult(kind, coverage, value, len(study.cases), k, table, at_end,
                          time.perf_counter() - t0)
