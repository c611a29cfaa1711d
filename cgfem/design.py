"""Experimental-design searches by bisection over full protocol runs (`cgfem design ...`).

* `min_precompression`: the smallest precompression (strain of the day-0 height) that keeps the
  supply face in compression (solid-matrix stress_zz < 0 at the platen) on every permeation day;
  the paper used 14 % from "preliminary FEA".
* `max_velocity`: the largest permeation velocity with a steady state on every day (with
  `contact=True`: and the supply face in compression on every day).

Each trial is a complete evaluation in memory (`cgfem.evaluate`: precompression, every growth
day, no postgrowth, `protocol.contact_check` off so that every day runs and the trial is judged
on its whole daily table); no trial writes a file. `cgfem.design_coverage` runs these searches
for every disk of a study (`cgfem design ... STUDY.yaml --coverage C`). The trial table (`trials_table`, which `cgfem design`
writes as design_<search>.csv beside config.resolved.yaml) holds each trial's value, verdict,
days completed, largest supply stress and pressure drop, reason and wall time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path



@dataclass
class Trial:
    iteration: int
    value: float
    feasible: bool
    days_completed: int
    max_supply_stress_zz_MPa: float
    max_pressure_drop_MPa: float
    reason: str
    wall_s: float


def _trial_config(cfg, updates: dict):
    from cgfem.config import load_config_dict
    from cgfem.config.keys import set_value

    d = cfg.model_dump()
    d["postgrowth"]["days"] = []
    d["protocol"]["contact_check"] = False     # every day runs: the search judges contact itself
    d["output"]["vtu"] = False
    d["output"]["figures"] = False
    for dotted, value in updates.items():
        set_value(d, dotted, value)
    return load_config_dict(d)


def _run_trial(cfg, updates: dict, iteration: int, value: float, feasible_fn,
               refine: bool = False) -> Trial:
    """One trial in memory. `refine`: a trial stopped by a mesh verdict (the mesh cannot carry the
    velocity, the disk can) runs again at the resolution the verdict names
    (`cgfem.study.refine.evaluate_refined`, a study's refine_on_capacity), so that a disk is not
    judged infeasible because of its mesh."""
    from cgfem.evaluation import evaluate
    from cgfem.study.refine import evaluate_refined

    tcfg = _trial_config(cfg, updates)
    t0 = time.perf_counter()
    r, tcfg = evaluate_refined(tcfg, lambda c: evaluate(c, postgrowth=False), refine)
    ran = r.error is None
    reason = "" if ran else str(r.error)
    daily = r.tables["daily"]
    ok, why = feasible_fn(ran, daily, tcfg)
    return Trial(iteration, value, ok, len(daily),
                 float(daily["supply_stress_zz_MPa"].max()) if len(daily) else float("nan"),
                 float(daily["pressure_drop_MPa"].max()) if len(daily) else float("nan"),
                 reason or why, time.perf_counter() - t0)


def bisect(cfg, out_dir: Path | None, key: str, lo: float, hi: float, tol: float, feasible_fn,
           to_value, max_iter: int = 30, report=None, side=None, refine: bool = False) -> list[Trial]:
    """Bisection on a scalar x in [lo, hi] for the switch of a monotone predicate.

    `to_value(x)` maps the search variable to the config value of `key`; `side(trial)` is the
    predicate the bisection branches on (default: the trial's feasibility). `out_dir` is not
    written (trials run in memory); it is kept in the signature for callers. `refine`: see
    `_run_trial`."""
    trials: list[Trial] = []
    side = side or (lambda t: t.feasible)

    def run(x):
        t = _run_trial(cfg, {key: to_value(x)}, len(trials), x, feasible_fn, refine)
        trials.append(t)
        if report:
            report(t)
        return side(t)

    s_lo, s_hi = run(lo), run(hi)
    if s_lo == s_hi:
        return trials
    a, b = lo, hi
    for _ in range(max_iter):
        if b - a <= tol:
            break
        mid = 0.5 * (a + b)
        if run(mid) == s_lo:
            a = mid
        else:
            b = mid
    return trials


def _supply_in_compression(ran, daily, cfg):
    n = cfg.protocol.growth.days + 1
    if not ran or len(daily) < n:
        return False, "run stopped before the last day"
    worst = float(daily["supply_stress_zz_MPa"].max())
    if worst >= 0.0:
        day = int(daily.loc[daily["supply_stress_zz_MPa"].idxmax(), "day"])
        return False, f"supply face loses contact (stress_zz {worst:+.4f} MPa on day {day})"
    return True, ""


def _steady_every_day(ran, daily, cfg):
    n = cfg.protocol.growth.days + 1
    if ran and len(daily) >= n:
        return True, ""
    return False, f"no steady state on day {len(daily)}"


def _steady_and_contact(ran, daily, cfg):
    ok, why = _steady_every_day(ran, daily, cfg)
    return _supply_in_compression(ran, daily, cfg) if ok else (ok, why)


def min_precompression(cfg, out_dir: Path | None, strain_hi: float = 0.3, tol: float = 0.0025,
                       report=None, refine: bool = False) -> tuple[float | None, list[Trial]]:
    """Smallest precompression strain (fraction of specimen.height_mm) with contact on every day."""
    H0 = cfg.specimen.height_mm
    n = cfg.protocol.growth.days + 1
    # platen contact improves with precompression; a run that stops (too much compaction for the
    # flux) is on the "enough compression" side of the contact switch, so the search finds the
    # contact threshold; the answer is the smallest trial that is feasible outright
    enough = lambda t: t.feasible or t.days_completed < n          # noqa: E731
    trials = bisect(cfg, out_dir, "protocol.precompression.height_mm", 0.0, strain_hi, tol,
                    _supply_in_compression, lambda s: H0 * (1.0 - s), report=report, side=enough,
                    refine=refine)
    feas = [t.value for t in trials if t.feasible]
    return (min(feas) if feas else None), trials


def max_velocity(cfg, out_dir: Path | None, v_hi_um_per_s: float = 2.0, tol: float = 0.005,
                 report=None, contact: bool = False, refine: bool = False) -> tuple[float | None, list[Trial]]:
    """Largest permeation velocity (um/s) with a steady state on every growth day (`contact`: and
    the supply face in compression on every day: a larger flux pulls the supply side of the disk
    off the platen)."""
    trials = bisect(cfg, out_dir, "protocol.permeation.velocity_um_per_s", 0.0, v_hi_um_per_s,
                    tol, _steady_and_contact if contact else _steady_every_day, lambda v: v,
                    report=report, refine=refine)
    feas = [t.value for t in trials if t.feasible]
    return (max(feas) if feas else None), trials


def trials_table(trials: list[Trial], value_name: str):
    import pandas as pd

    rows = [{"trial": t.iteration, value_name: t.value, "feasible": t.feasible,
             "days_completed": t.days_completed,
             "max_supply_stress_zz_MPa": t.max_supply_stress_zz_MPa,
             "max_pressure_drop_MPa": t.max_pressure_drop_MPa, "reason": t.reason,
             "wall_s": round(t.wall_s, 2)} for t in trials]
    return pd.DataFrame(rows)
