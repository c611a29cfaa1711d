"""The plan from its Jacobians: per-day information, identifiability, the optimal and baseline designs.

``compute_plan(plan, ...)`` runs the model (cgfem.plan.jacobian) and then ``design_plan(plan, jac)``,
which is pure numpy on the Jacobians (cgfem.plan.design) and writes nothing.

Designs compared (docs/guide-plan.md):
* ``optimal``: the best integer allocation for the plan's criterion;
* ``last_day``: the fixed disks, every other disk on the last candidate day;
* ``equal``: the disks as evenly as possible over the candidate days with the fixed minima kept:
  each further disk goes to the day with the fewest, ties to the latest such day (so remainders
  sit on the latest days, which carry the most information on growth rates);
* ``paper``: the paper's durations, days 0, 6 and 12 (Sec. 2.6: day-0 controls, 6 and 12 days of
  growth), filled in the same way, where all three are candidates (otherwise omitted with a note).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cgfem.errors import InputError
from cgfem.plan.design import (ENUMERATION_LIMIT, Designer, Identifiability, Optimum, baseline_designs,
                               day_information, efficiency, identifiability, measurement_sd,
                               optimal_allocation)
from cgfem.plan.jacobian import JacobianResult, compute_jacobian, typical_scale

__all__ = ["DesignResult", "PlanResult", "compute_plan", "design_plan"]

DESIGN_ORDER = ("optimal", "last_day", "equal", "paper")


@dataclass
class DesignResult:
    name: str
    n: np.ndarray                   # (K,) disks per candidate day
    loss: float
    criterion: float                # reported value (cgfem.plan.design.Designer.value)
    se: np.ndarray                  # (p,) SE in each key's unit (NaN: not identifiable; inf: singular)
    information: np.ndarray         # (p, p) in the keys' units
    efficiency: float               # against the optimal design (1 = as good)


@dataclass
class PlanResult:
    plan: object
    jac: JacobianResult
    sd: np.ndarray                  # (K, M) SD of each measure on each day (its unit)
    I_days: np.ndarray              # (K, p, p) information of one disk per day (keys' units)
    scale: np.ndarray               # (p,) scale of each key
    ident: Identifiability
    designer: Designer
    optimum: Optimum
    designs: dict[str, DesignResult]
    enumeration_limit: int
    notes: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def not_identifiable(self) -> list[str]:
        return [k for k, ok in zip(self.plan.keys, self.ident.identifiable) if not ok]


def compute_plan(plan, workers: int | None = None, scheduler: str | None = None, log=None,
                 enumeration_limit: int = ENUMERATION_LIMIT) -> PlanResult:
    jac = compute_jacobian(plan, workers=workers, scheduler=scheduler, log=log)
    return design_plan(plan, jac, enumeration_limit)


def design_plan(plan, jac: JacobianResult, enumeration_limit: int = ENUMERATION_LIMIT) -> PlanResult:
    t0 = time.perf_counter()
    notes = list(jac.notes)
    sd_abs = np.array([m.sd for m in plan.measures])
    rel = np.array([m.relative for m in plan.measures])
    sd = measurement_sd(jac.values, sd_abs, rel)
    for i, d in enumerate(jac.days):
        for j, m in enumerate(plan.measures):
            if not sd[i, j] > 0:
                notes.append(f"{m.label} on day {d}: the model value is 0, so its relative SD {m.sd_text} is 0; "
                             f"this measurement is left out (no information)")
    I_days = day_information(jac.J, sd)
    scale = np.array([typical_scale(t, b[0], b[1]) for t, b in zip(plan.theta, plan.bounds)])
    ident = identifiability(I_days, scale)
    keys = plan.keys
    if ident.rank == 0:
        raise InputError("measures: expected measures that depend on at least one estimated key on the "
                         "candidate days, got none that does (every Jacobian entry is 0)")
    ckey = keys.index(plan.criterion_key) if plan.criterion == "se" else None
    if ckey is not None and not ident.identifiable[ckey]:
        raise InputError(f"criterion: expected se:<an identifiable key>, got se:{plan.criterion_key}, which "
                         f"no allocation of disks to the candidate days determines (no measure of these "
                         f"days depends on it independently of the other keys)")
    for i in np.flatnonzero(~ident.identifiable):
        notes.append(f"{keys[i]}: not identifiable: no allocation of disks to the candidate days determines "
                     f"it (its projection on the null space of the information of all candidate days has "
                     f"norm {ident.null_projection[i]:.2f}); no SE, and the criteria are computed on the "
                     f"identifiable keys (rank {ident.rank} of {len(keys)})")
    for v in ident.null_vectors.T:
        involved = [i for i in range(len(keys)) if abs(v[i]) > 0.1]
        if len(involved) > 1:
            terms = " ".join(f"{'+' if v[i] >= 0 else '-'} {abs(v[i]):.2f} {keys[i]}" for i in involved)
            notes.append(f"not identifiable: the combination {terms.lstrip('+ ')} (each key relative to its "
                         f"size) changes no measure")
    designer = Designer(I_days, scale, plan.criterion, ckey, ident)
    N = plan.specimens
    fixed = np.array([plan.fixed[d] for d in plan.days], int)
    baselines, bnotes = baseline_designs(plan.days, N, fixed)
    notes += bnotes
    opt = optimal_allocation(designer, N, fixed, limit=enumeration_limit,
                             extra_starts={k: baselines[k] for k in ("equal", "last_day")})
    designs = {}
    for name in DESIGN_ORDER:
        n = opt.n if name == "optimal" else baselines.get(name)
        if n is None:
            continue
        loss = designer.loss(n)
        designs[name] = DesignResult(name, np.asarray(n, int), loss, designer.value(loss),
                                     designer.standard_errors(n), designer.information(n),
                                     efficiency(designer, loss, opt.loss))
    if not math.isfinite(opt.loss):
        notes.append("warning: no allocation of the disks estimates every identifiable key (every design's "
                     "information is singular): add specimens or candidate days")
    return PlanResult(plan, jac, sd, I_days, scale, ident, designer, opt, designs, enumeration_limit, notes,
                      time.perf_counter() - t0)
