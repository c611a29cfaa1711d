"""Jacobians of the plan's measures on every candidate day by finite differences of the model.

One model run at the base point carries every candidate day (postgrowth on all of them); each
estimated key gets two more runs (``difference: central``) or one (``forward``). Every run is
``cgfem.evaluate`` of a validated config (no files), executed on the same Dask workers as
``cgfem study`` (`cgfem.study.execute`: a LocalCluster of one-thread workers, or ``--scheduler``).

Scheme and step. Relative step h_i = `REL_STEP` x max(|theta_i|, typical_i) (typical_i = |theta_i|,
or min(1, 0.1 x the width of the key's schema bounds) where theta_i = 0), as in `cgfem fit`.
Central differences (f(theta + h) - f(theta - h)) / 2h have a truncation error ~ h^2 f''' / 6,
i.e. ~1e-6 relative for outputs that are smooth on the scale of the key; the model's outputs
carry a numerical noise of ~1e-10 relative (Newton tolerance), which enters as ~1e-10 / 1e-3 =
1e-7 relative. Both are far below any statistical uncertainty the plan predicts. Where a schema
bound is closer than h on one side, the one-sided second-order formula (-3 f(theta) + 4 f(theta +
h) - f(theta + 2h)) / 2h on the other side keeps the same order with the same two runs;
``forward`` uses (f(theta + h) - f(theta)) / h (backward near an upper bound; error ~h f''/2,
~1e-3 relative). Every step stays inside the schema bounds.

On/off triggers: the measures are smooth in the keys only while no element changes its
stimulated state. Each run's per-layer stimulated fractions of every day are compared with the
base run's; if one side of a central difference toggled an element and the other did not, the
derivative is taken from the untoggled side (first order) and a note says so; if both sides (or
the only side) toggled, the note warns that the derivative contains a jump.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from cgfem.errors import ConfigError, NumericalError

__all__ = ["REL_STEP", "JacobianResult", "StepPlan", "compute_jacobian", "evaluate_point", "plan_steps",
           "typical_scale"]

REL_STEP = 1e-3
MAX_SHRINK = 6          # a step is shrunk by 10 at most this often to fit between close bounds


@dataclass
class StepPlan:
    index: int
    key: str
    theta: float
    h: float
    offsets: tuple[int, ...]        # multiples of h of the runs of this key
    formula: str                    # central | one_sided_forward2 | one_sided_backward2 | forward | backward


@dataclass
class JacobianResult:
    days: list[int]
    labels: list[str]               # measure labels (measure[slice])
    values: np.ndarray              # (K, M) model values at the base point
    J: np.ndarray                   # (K, M, p) d value / d key (units of measure per unit of key)
    steps: list[StepPlan]
    runs: list[dict] = field(default_factory=list)    # label, key, offset, value, wall_s
    notes: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    workers: int = 0


# ------------------------------------------------------------------------------ steps
def typical_scale(theta: float, lo: float, hi: float) -> float:
    """|theta|, or where theta = 0 min(1, 0.1 x the width of the bounds) (1 if unbounded)."""
    if theta != 0:
        return abs(theta)
    span = hi - lo
    return min(1.0, 0.1 * span) if math.isfinite(span) and span > 0 else 1.0


def _inside(x: float, bounds) -> bool:
    lo, hi, lo_open, hi_open = bounds
    return (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi)


def plan_steps(keys, theta, bounds, scheme: str = "central") -> list[StepPlan]:
    """The difference runs of every key (module doc); ConfigError if the bounds leave no room."""
    out = []
    for i, (k, t, b) in enumerate(zip(keys, theta, bounds)):
        h = REL_STEP * max(abs(t), typical_scale(t, b[0], b[1]))
        for _ in range(MAX_SHRINK + 1):
            up, dn = _inside(t + h, b), _inside(t - h, b)
            choice = None
            if scheme == "central":
                if up and dn:
                    choice = ((1, -1), "central")
                elif up and _inside(t + 2 * h, b):
                    choice = ((1, 2), "one_sided_forward2")
                elif dn and _inside(t - 2 * h, b):
                    choice = ((-1, -2), "one_sided_backward2")
            elif up:
                choice = ((1,), "forward")
            elif dn:
                choice = ((-1,), "backward")
            if choice:
                out.append(StepPlan(i, k, float(t), float(h), *choice))
                break
            h /= 10.0
        else:
            raise ConfigError(f"estimate[{i}]: expected room for a difference step inside the bounds of {k}, "
                              f"got {k} = {t:g} with bounds [{b[0]:g}, {b[1]:g}]")
    return out


def derivative(f0: np.ndarray, fs: dict[int, np.ndarray], step: StepPlan, use: str | None = None) -> np.ndarray:
    """The difference quotient of `step` from the base values f0 and the runs fs[offset];
    `use` = 'forward' / 'backward' forces one first-order side of a central pair."""
    h = step.h
    form = use or step.formula
    if form == "central":
        return (fs[1] - fs[-1]) / (2 * h)
    if form == "one_sided_forward2":
        return (-3 * f0 + 4 * fs[1] - fs[2]) / (2 * h)
    if form == "one_sided_backward2":
        return (3 * f0 - 4 * fs[-1] + fs[-2]) / (2 * h)
    if form == "forward":
        return (fs[1] - f0) / h
    if form == "backward":
        return (f0 - fs[-1]) / h
    raise ValueError(form)


# ------------------------------------------------------------------------------ one model run
def evaluate_point(cfg_data: dict, days: list[int], measures: list[tuple[str, str, str]]) -> dict:
    """A worker task: evaluate the model of `cfg_data` and return the measures on `days` (K, M),
    the per-layer stimulated fractions of every growth day, status, reason and wall time. Never
    raises for a model problem (status failed / no_steady_state with the reason)."""
    t0 = time.perf_counter()
    try:
        from cgfem.evaluation import evaluate
        from cgfem.config import load_config_dict

        r = evaluate(load_config_dict(cfg_data))
        if r.status != "done":
            return {"status": r.status, "reason": r.reason, "wall_s": time.perf_counter() - t0}
        values = np.empty((len(days), len(measures)))
        for j, (table, measure, sl) in enumerate(measures):
            df = r.tables[table]
            if table == "slices":
                df = df[df["slice"].astype(str) == sl]
            by_day = dict(zip(df["day"].astype(int), df[measure].astype(float)))
            for i, d in enumerate(days):
                if d not in by_day:
                    return {"status": "failed", "reason": f"{table}.csv has no row for day {d}"
                            + (f", slice {sl}" if sl else ""), "wall_s": time.perf_counter() - t0}
                values[i, j] = by_day[d]
        prof = r.tables["profiles"].sort_values(["day", "layer"])
        stim = prof["stimulated_fraction"].to_numpy(float) if "stimulated_fraction" in prof else np.zeros(0)
        stim_days = prof["day"].to_numpy(int) if "day" in prof else np.zeros(0, int)
        return {"status": "done", "reason": "", "values": values, "stimulated": stim,
                "stimulated_days": stim_days, "wall_s": time.perf_counter() - t0}
    except Exception as exc:  # a bug or bad input in one run: reported with the run's key and step
        return {"status": "failed", "reason": f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                "wall_s": time.perf_counter() - t0}


# ------------------------------------------------------------------------------ all runs
def _short(key: str) -> str:
    parts = key.split(".")
    return ".".join(parts[-2:]) if len(parts) > 1 else key


def _set(d: dict, key: str, value) -> None:
    *parents, leaf = key.split(".")
    for p in parents:
        d = d[p]
    d[leaf] = value


def run_jobs(jobs: list[dict], base_data: dict, workers: int | None, scheduler: str | None,
             log) -> tuple[list[dict], int]:
    """Run every job (cfg, days, measures) on Dask (the `cgfem study` cluster helpers): the results
    in job order and the number of workers; progress lines through `log`."""
    from distributed import as_completed

    from cgfem.study.execute import _start, _stop, warm_up

    n_workers = workers or os.cpu_count() or 1
    if scheduler is None:
        t_w = time.perf_counter()
        warm_up(base_data)
        log(f"numba cache warmed by a tiny run in {time.perf_counter() - t_w:.1f} s")
    client, cluster, n_workers = _start(n_workers, scheduler)
    results: list[dict | None] = [None] * len(jobs)
    t0 = time.perf_counter()
    futures: dict = {}
    try:
        if scheduler is not None:
            client.submit(warm_up, base_data, pure=False).result()
        for i, job in enumerate(jobs):
            fut = client.submit(evaluate_point, job["cfg"], job["days"], job["measures"],
                                key=f"cgfem-plan-{os.getpid()}-{i}", pure=False)
            futures[fut] = i
        finished = 0
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # the worker died (memory, killed)
                res = {"status": "failed", "reason": f"worker lost: {type(exc).__name__}: {exc}", "wall_s": 0.0}
            results[i] = res
            finished += 1
            elapsed = time.perf_counter() - t0
            eta = elapsed / finished * (len(jobs) - finished)
            from cgfem.evaluation import short_reason

            note = "" if res["status"] == "done" else f" ({res['status']}: {short_reason(res['reason'])})"
            log(f"[{elapsed:7.1f} s] run {finished}/{len(jobs)}: {jobs[i]['label']} {res['status']} in "
                f"{res['wall_s']:.1f} s{note} | ETA {eta:.0f} s")
            if res["status"] != "done":         # the plan needs every run: stop at the first failure
                client.cancel([f for f in futures if not f.done()])
                break
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
    finally:
        _stop(client, cluster)
    return results, n_workers


def compute_jacobian(plan, workers: int | None = None, scheduler: str | None = None, log=None) -> JacobianResult:
    """Every model run of the plan (module doc) -> values and Jacobians on the candidate days."""
    log = log or (lambda m: print(m, file=sys.stderr, flush=True))
    from cgfem.config import load_config_dict

    t0 = time.perf_counter()
    steps = plan_steps(plan.keys, plan.theta, plan.bounds, plan.spec.difference)
    base = plan.cfg.model_dump(mode="json")
    mspec = [(m.table, m.measure, m.slice) for m in plan.measures]
    jobs = [{"label": "base point", "key": None, "offset": 0, "value": None, "cfg": base}]
    for st in steps:
        for off in st.offsets:
            value = st.theta + off * st.h
            d = json.loads(json.dumps(base))
            _set(d, st.key, value)
            try:
                load_config_dict(d)
            except ConfigError as exc:
                raise ConfigError(f"estimate[{st.index}]: the difference step {st.key} = {value:.10g} is not a "
                                  f"valid config: {exc.messages[0]}") from None
            sign = "+" if off > 0 else "-"
            jobs.append({"label": f"{_short(st.key)} {sign}{abs(off) if abs(off) > 1 else ''}h "
                                  f"({st.key} = {value:.6g})",
                         "key": st.key, "offset": off, "value": value, "cfg": d})
    for j in jobs:
        j["days"], j["measures"] = list(plan.days), mspec
    log(f"cgfem plan {plan.spec.name}: {len(jobs)} model runs ({plan.spec.difference} differences, relative "
        f"step {REL_STEP:g}) of {max(plan.days)} growth days, postgrowth on days "
        f"{', '.join(map(str, plan.cfg.postgrowth.days)) or 'none'}")
    results, n_workers = run_jobs(jobs, base, workers, scheduler, log)
    for job, res in zip(jobs, results):
        if res is not None and res["status"] != "done":
            where = ("at the base point" if job["key"] is None else
                     f"for estimate key {job['key']} at the step {job['key']} = {job['value']:.10g} "
                     f"(offset {job['offset']:+d} h)")
            raise NumericalError(f"plan: the model run {where} ended {res['status']}: {res['reason']}")
    f0 = results[0]["values"]
    stim0 = results[0]["stimulated"]
    K, M = f0.shape
    J = np.zeros((K, M, len(plan.keys)))
    notes = []
    r = 1
    runs = [{"label": jobs[0]["label"], "key": None, "offset": 0, "value": None,
             "wall_s": round(results[0]["wall_s"], 3)}]
    for st in steps:
        fs, toggled = {}, {}
        for off in st.offsets:
            res = results[r]
            fs[off] = res["values"]
            toggled[off] = _toggle_days(stim0, res, results[0])
            runs.append({"label": jobs[r]["label"], "key": st.key, "offset": off, "value": jobs[r]["value"],
                         "wall_s": round(res["wall_s"], 3)})
            r += 1
        use = None
        bad = {o: t for o, t in toggled.items() if t}
        if bad:
            if st.formula == "central" and len(bad) == 1:
                use = "backward" if 1 in bad else "forward"
                off = next(iter(bad))
                notes.append(f"{st.key}: the {'+' if off > 0 else '-'}h run changed the stimulated state of an "
                             f"element on day(s) {', '.join(map(str, bad[off]))}; its derivative is the "
                             f"first-order {use} difference of the other side")
            else:
                days_ = sorted({d for t in bad.values() for d in t})
                notes.append(f"warning: {st.key}: the difference run(s) changed the stimulated state of an "
                             f"element on day(s) {', '.join(map(str, days_))} (an on/off trigger near its "
                             f"threshold): its derivatives contain that jump")
        J[:, :, st.index] = derivative(f0, fs, st, use)
    labels = [m.label for m in plan.measures]
    return JacobianResult(list(plan.days), labels, f0, J, steps, runs, notes, time.perf_counter() - t0, n_workers)


def _toggle_days(stim0: np.ndarray, res: dict, base: dict) -> list[int]:
    s = res["stimulated"]
    if s.shape != stim0.shape:
        return sorted(set(res["stimulated_days"].tolist()))
    diff = s != stim0
    return sorted(set(base["stimulated_days"][diff].tolist()))
