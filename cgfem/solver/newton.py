"""Newton iteration with a residual line search, and adaptive load/time stepping.

Failure is a value (`NewtonResult.converged = False` with a reason); only the protocol layer turns
repeated failure at the smallest step into a `NumericalError` with a physical explanation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from cgfem.solver.linear import solver_for


@dataclass
class NewtonOptions:
    max_iter: int = 25
    rtol: float = 1e-8
    atol: float = 1e-12
    max_line_search: int = 6
    reuse_factorization: bool = True   # modified Newton: keep the factorization while it contracts
    reuse_ratio: float = 0.2           # ... by at least this factor per iteration
    stagnation_after: int = 6          # from here on, give up when 3 iterations do not gain 10x
    # a start whose residual already meets rtol x the nodal scales (tighter than the usual test,
    # which is relative to the first residual) is returned without an iteration: predictors that
    # solve the same discrete equations (cgfem/protocol/predictor.py) then cost one residual evaluation
    accept_converged_start: bool = False


@dataclass
class NewtonResult:
    converged: bool
    iterations: int
    reason: str = ""
    residual_u: float = np.nan
    residual_p: float = np.nan
    min_pore: float = np.nan
    worst_element: int = -1
    times: dict = field(default_factory=dict)


@dataclass
class Scales:
    """Typical nodal force (N) and nodal fluid flow (mm^3, or mm^3/s in steady state)."""

    force: float
    flow: float


def _norms(R, is_p):
    ru = float(np.abs(R[~is_p]).max()) if (~is_p).any() else 0.0
    rp = float(np.abs(R[is_p]).max()) if is_p.any() else 0.0
    return ru, rp


def newton(evaluate: Callable, x: np.ndarray, dm, model, scales: Scales,
           opts: NewtonOptions, allow_stale_start: bool = False) -> tuple[np.ndarray, NewtonResult]:
    """Solve R(x) = 0 on the free dofs of `dm`; `evaluate(x)` returns an assembly Evaluation.

    `allow_stale_start`: begin with the factorization the previous solve on this pattern left
    (time stepping); otherwise each call starts with a fresh factorization, so that a result does
    not depend on what was solved before (a resumed run repeats an uninterrupted one exactly).
    The linear solver is the one attached to `dm` (`cgfem.solver.linear.solver_for`, of the kind
    `model.linear_solver`). Returns the final x (the input x unchanged when not converged) and the
    result record.
    """
    t_asm = t_fac = t_sol = 0.0
    is_p = dm.is_pressure
    solver = solver_for(dm, model.linear_solver)
    t0 = time.perf_counter()
    ev = evaluate(x)
    t_asm += time.perf_counter() - t0
    if not ev.ok:
        return x, NewtonResult(False, 0, "pore_collapse" if ev.min_J > 0 else "inverted",
                               min_pore=ev.min_pore, worst_element=ev.worst_element)
    ru0, rp0 = _norms(ev.R, is_p)
    tol_u = max(opts.rtol * max(ru0, scales.force), opts.atol * scales.force)
    tol_p = max(opts.rtol * max(rp0, scales.flow), opts.atol * scales.flow)
    merit = ru0 / scales.force + rp0 / scales.flow
    merit_tol = tol_u / scales.force + tol_p / scales.flow
    history = [merit]
    xk = x
    # a factorization left by the previous solve on this pattern is tried first (modified Newton)
    stale = (allow_stale_start and opts.reuse_factorization
             and solver.has_factorization)
    for it in range(1, opts.max_iter + 1):
        ru, rp = _norms(ev.R, is_p)
        if ru <= tol_u and rp <= tol_p and (it > 1 or (
                opts.accept_converged_start and ru <= opts.rtol * scales.force
                and rp <= opts.rtol * scales.flow)):
            return xk, NewtonResult(True, it - 1, "", ru, rp, ev.min_pore, ev.worst_element,
                                    dict(assembly=t_asm, factorization=t_fac, solve=t_sol))
        step = None
        for attempt in (0, 1):
            if not stale:
                t0 = time.perf_counter()
                try:
                    solver.factorize(ev.K)
                except RuntimeError:         # SuperLU: "Factor is exactly singular"
                    return x, NewtonResult(False, it, "singular", ru, rp, ev.min_pore, ev.worst_element)
                t_fac += time.perf_counter() - t0
                dm.stats["factorizations"] += 1
            t0 = time.perf_counter()
            dxf = solver.solve(-ev.R)
            t_sol += time.perf_counter() - t0
            dm.stats["solves"] += 1
            if np.all(np.isfinite(dxf)):
                step = _line_search(evaluate, xk, dxf, dm, model, scales, opts, merit, is_p,
                                    it, full_newton=not stale)
            if step is not None and step[0] is not None:
                break
            if not stale:
                break
            stale = False            # the old factorization did not help: refactor and retry
        t_asm += step[3] if step is not None else 0.0
        if step is None or step[0] is None:
            evt = step[1] if step is not None else None
            if evt is None:
                return x, NewtonResult(False, it, "singular", ru, rp, ev.min_pore, ev.worst_element)
            reason = "line_search"
            if not evt.ok:
                reason = "pore_collapse" if evt.min_J > 0 else "inverted"
            return x, NewtonResult(False, it, reason, ru, rp, evt.min_pore, evt.worst_element)
        xk, ev, merit_new = step[0], step[1], step[2]
        history.append(merit_new)
        if it >= opts.stagnation_after and merit_new > 0.1 * history[-4]:
            # three iterations without a tenfold reduction: not converging (e.g. past a fold)
            ru, rp = _norms(ev.R, is_p)
            return x, NewtonResult(False, it, "stagnation", ru, rp, ev.min_pore, ev.worst_element)
        stale = opts.reuse_factorization and _keep_factorization(merit, merit_new, merit_tol,
                                                                 opts.reuse_ratio)
        merit = merit_new
    ru, rp = _norms(ev.R, is_p)
    return x, NewtonResult(False, opts.max_iter, "max_iterations", ru, rp, ev.min_pore,
                           ev.worst_element)


def _keep_factorization(merit, merit_new, merit_tol, ratio, max_stale_iterations=3) -> bool:
    """Reuse the factorization if it contracts fast enough to converge within a few solves
    (a linear rate rho needs log(tol/r)/log(rho) more iterations; full Newton needs ~2)."""
    rho = merit_new / max(merit, 1e-300)
    if rho >= ratio or merit_new <= merit_tol:
        return rho < ratio
    return np.log(merit_tol / merit_new) / np.log(rho) <= max_stale_iterations


def _line_search(evaluate, xk, dxf, dm, model, scales, opts, merit, is_p, it, full_newton):
    """Backtracking on the scaled residual; returns (x, evaluation, merit, assembly time) or
    (None, last evaluation, None, time) when no step length is acceptable."""
    dx = np.zeros(model.ndof)
    dx[dm.free] = dxf
    dx = model.local_to_global(dx)
    alpha, evt, t_asm = 1.0, None, 0.0
    for _ in range(opts.max_line_search):
        xt = xk + alpha * dx
        t0 = time.perf_counter()
        evt = evaluate(xt)
        t_asm += time.perf_counter() - t0
        if evt.ok:
            ru_t, rp_t = _norms(evt.R, is_p)
            merit_t = ru_t / scales.force + rp_t / scales.flow
            # a full Newton step may raise the residual at first; accept it unless it blows up
            if merit_t < merit or (full_newton and alpha == 1.0 and merit_t < 10.0 * merit
                                   and it <= 3):
                return xt, evt, merit_t, t_asm
        alpha *= 0.5
        if not full_newton:
            break                    # a stale factorization that does not descend: refactor
    return None, evt, None, t_asm


@dataclass
class SteppingOptions:
    initial_fraction: float = 0.1
    min_fraction: float = 1e-4
    cutback: float = 0.5
    grow: float = 1.5
    easy_iterations: int = 5


@dataclass
class StepRecord:
    lam: float
    iterations: int


@dataclass
class ContinuationResult:
    converged: bool
    lam: float
    steps: list
    failure: NewtonResult | None = None
    newton_iterations: int = 0


def continuation(x0: np.ndarray, solve_at: Callable[[np.ndarray, float, float], tuple],
                 opts: SteppingOptions, lam0: float = 0.0, lam1: float = 1.0,
                 progress: Callable | None = None) -> tuple[np.ndarray, ContinuationResult]:
    """Advance a load parameter from lam0 to lam1 with cut-back/grow step control.

    `solve_at(x, lam_old, lam_new)` returns (x_new, NewtonResult) starting from the converged x at
    lam_old. On failure at the smallest step the last converged x and lam are returned.
    """
    x, lam = x0, lam0
    span = lam1 - lam0
    dlam = opts.initial_fraction * span
    steps, total_it, last_fail = [], 0, None
    while lam < lam1 - 1e-14 * abs(span):
        target = min(lam + dlam, lam1)
        xn, res = solve_at(x, lam, target)
        total_it += res.iterations
        if res.converged:
            x, lam = xn, target
            steps.append(StepRecord(lam, res.iterations))
            if progress is not None:
                progress(lam, res)
            if res.iterations <= opts.easy_iterations:
                dlam *= opts.grow
        else:
            last_fail = res
            dlam *= opts.cutback
            if dlam < opts.min_fraction * span:
                return x, ContinuationResult(False, lam, steps, res, total_it)
    return x, ContinuationResult(True, lam, steps, last_fail, total_it)
