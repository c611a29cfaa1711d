"""`fit()`: weighted least squares inside the schema bounds, standard errors and identifiability.

See :mod:`cgfem.fit` for the estimation, the standard errors and the identifiability analysis.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cgfem.config.keys import get
from cgfem.fit.data import Measurement
from cgfem.fit.objective import Model, jacobian, param_bounds

__all__ = ["NULL_TOL", "FitResult", "Identifiability", "fit", "identifiability", "insensitive"]

NULL_TOL = 1e-6          # singular value / largest below this: a direction the data do not see


@dataclass
class FitResult:
    keys: list
    initial: np.ndarray
    estimate: np.ndarray
    standard_error: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    identifiable: np.ndarray
    correlation: np.ndarray
    singular_values: np.ndarray
    condition_number: float
    chi2: float
    dof: int
    reduced_chi2: float
    notes: list
    data: list
    model_initial: np.ndarray
    model_fitted: np.ndarray
    evaluations: int
    wall_s: float
    model_wall_s: float
    success: bool
    message: str
    unidentifiable_combinations: list = field(default_factory=list)
    trials: list = field(default_factory=list)      # every parameter vector a model run used
    # (J^T J)^-1 on the identifiable subspace, parameter units (NaN rows/columns: not identifiable);
    # standard_error = sqrt(diag); not scaled by the reduced chi-square
    covariance: np.ndarray | None = None

    def parameter_rows(self):
        scale = math.sqrt(self.reduced_chi2) if self.dof > 0 else float("nan")
        rows = []
        for i, k in enumerate(self.keys):
            se = self.standard_error[i]
            rows.append({"key": k, "initial": self.initial[i],
                         "estimate": self.estimate[i] if self.identifiable[i] else float("nan"),
                         "standard_error": se, "standard_error_scaled": se * scale,
                         "relative_standard_error": se / abs(self.estimate[i]) if self.estimate[i] else float("inf"),
                         "lower_bound": self.lower[i], "upper_bound": self.upper[i],
                         "identifiable": bool(self.identifiable[i])})
        return rows

    def residual_rows(self):
        out = []
        for m, y0, y in zip(self.data, self.model_initial, self.model_fitted):
            out.append({"line": m.line, "day": m.day, "measure": m.measure, "slice": m.slice,
                        "value": m.value, "sd": m.sd, "model_initial": float(y0),
                        "model_fitted": float(y), "residual": float(y - m.value),
                        "weighted_residual": float((y - m.value) / m.sd)})
        return out


def insensitive(J0, typ, keys, x0) -> tuple[np.ndarray, list[str]]:
    """Keys the model does not depend on at all (e.g. unstimulated rates when every element is
    stimulated): a zero column of the scaled Jacobian at the start. (mask, notes)."""
    col = np.linalg.norm(J0 * typ, axis=0)
    dead = col <= NULL_TOL * max(col.max(), 1e-300)
    notes = []
    for i in np.flatnonzero(dead):
        why = ("an on/off trigger threshold changes the model only in steps"
               if "threshold" in keys[i] else "e.g. every element is stimulated, so an unstimulated "
               "rate never enters")
        notes.append(f"{keys[i]}: not identifiable: the data do not depend on it (zero Jacobian "
                     f"column at the start; {why}); kept at {x0[i]:.6g}")
    return dead, notes


@dataclass
class Identifiability:
    identifiable: np.ndarray
    standard_error: np.ndarray
    correlation: np.ndarray
    singular_values: np.ndarray      # of the scaled Jacobian, relative to the largest
    condition_number: float
    combinations: list               # the unidentifiable parameter combinations, as text
    notes: list
    covariance: np.ndarray | None = None   # (J^T J)^-1, NaN rows/columns for unidentifiable keys


def identifiability(J, typ, keys, dead, x) -> Identifiability:
    """At the optimum `x`: the scaled Jacobian's singular values, the parameter combinations the data
    cannot determine, the covariance (J^T J)^-1 on the identifiable subspace, standard errors and
    correlations; `dead` keys (see :func:`insensitive`) are not identifiable."""
    Js = J * typ
    U_, s, Vt = np.linalg.svd(Js, full_matrices=False)
    smax = s.max() if s.size and s.max() > 0 else 1.0
    null = s <= NULL_TOL * smax
    p = len(keys)
    identifiable = ~dead.copy()
    combos, notes = [], []
    for k in np.flatnonzero(null):
        v = Vt[k]
        involved = [i for i in range(p) if abs(v[i]) > 0.1]
        if all(dead[i] for i in involved):
            continue
        terms = " ".join(f"{'+' if v[i] >= 0 else '-'} {abs(v[i]):.2f} {keys[i]}" for i in involved)
        combos.append(terms.lstrip("+ "))
        notes.append(f"not identifiable: the combination {terms.lstrip('+ ')} (each key relative to "
                     f"its starting size) does not change the model (singular value "
                     f"{s[k] / smax:.2e} of the largest)")
        identifiable[involved] = False
    keep = ~null
    # covariance on the identifiable subspace (pseudo-inverse), in parameter units
    Sinv2 = np.where(keep, 1.0 / np.where(keep, s, 1.0) ** 2, 0.0)
    cov_s = (Vt.T * Sinv2) @ Vt
    cov = cov_s * np.outer(typ, typ)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se[~identifiable] = np.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[~identifiable, :] = np.nan
    corr[:, ~identifiable] = np.nan
    np.fill_diagonal(corr, np.where(identifiable, 1.0, np.nan))
    cond = float(s.max() / s[keep].min()) if keep.any() else float("inf")
    for i in np.flatnonzero(identifiable):
        if se[i] > abs(x[i]) and x[i] != 0:
            notes.append(f"{keys[i]}: poorly determined: standard error {se[i]:.3g} exceeds the "
                         f"estimate {x[i]:.3g}")
    if cond > 1e4:
        notes.append(f"the scaled Jacobian is ill-conditioned (condition number {cond:.3g}): "
                     f"the estimates are strongly correlated")
    cov = cov.copy()
    cov[~identifiable, :] = np.nan
    cov[:, ~identifiable] = np.nan
    return Identifiability(identifiable, se, corr, s / smax, cond, combos, notes, cov)


def fit(cfg, data: list[Measurement], keys: list[str], log=None, max_evaluations: int = 200,
        threads: int = 1) -> FitResult:
    """Weighted least squares of the data over the `keys` of `cfg` within their schema bounds."""
    from scipy.optimize import least_squares

    t_start = time.perf_counter()
    model = Model(cfg, data, keys, log, threads)
    x0 = np.array([float(get(cfg, k)) for k in keys])
    b = [param_bounds(k) for k in keys]
    lo = np.array([lb + (1e-9 * max(1.0, abs(lb)) if lo_open else 0.0) for lb, _, lo_open, _ in b])
    hi = np.array([ub - (1e-9 * max(1.0, abs(ub)) if hi_open else 0.0) for _, ub, _, hi_open in b])
    span = np.where(np.isfinite(hi - lo), hi - lo, np.inf)
    typ = np.where(np.abs(x0) > 0, np.abs(x0), np.minimum(1.0, 0.1 * span))
    y0 = model(x0).copy()
    # 1. keys the model does not depend on: fixed at the starting value, reported
    dead, notes = insensitive(jacobian(model, x0, typ, lo, hi), typ, keys, x0)
    free = np.flatnonzero(~dead)
    x = x0.copy()
    success, message = True, "no identifiable parameter"
    if free.size:
        def fun(z):
            xx = x0.copy()
            xx[free] = z
            return (model(xx) - model.values) / model.sd

        def jac(z):
            xx = x0.copy()
            xx[free] = z
            return jacobian(model, xx, typ, lo, hi, idx=free)

        res = least_squares(fun, x0[free], jac=jac, bounds=(lo[free], hi[free]), x_scale=typ[free],
                            method="trf", xtol=1e-6, ftol=1e-8, gtol=1e-8,
                            max_nfev=max_evaluations)
        x[free] = res.x
        success, message = bool(res.status > 0), str(res.message)
    # 2. at the optimum: singular values, covariance, correlation
    ident = identifiability(jacobian(model, x, typ, lo, hi), typ, keys, dead, x)
    notes += ident.notes
    yf = model(x)
    r = (yf - model.values) / model.sd
    chi2 = float(r @ r)
    dof = len(data) - int(ident.identifiable.sum())
    return FitResult(list(keys), x0, x, ident.standard_error, lo, hi, ident.identifiable, ident.correlation,
                     ident.singular_values, ident.condition_number, chi2, dof,
                     chi2 / dof if dof > 0 else float("nan"), notes, data, y0, yf,
                     model.evaluations, time.perf_counter() - t_start, model.wall_s, success,
                     message, ident.combinations, [list(k) for k in model.cache], ident.covariance)
