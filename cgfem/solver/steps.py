"""One step runner: a load path solved increment by increment with Newton's method.

A `Step` describes one quasi-static step of the protocol, in the spirit of FElupe's Step/Job
(https://felupe.readthedocs.io, `felupe.Step`, `felupe.Job`): the constraint set (`dm`), the load
path (`residual(lam)`: the evaluation of the discrete equations at the load parameter lam), the
predictor (`start`: the Newton start of an increment lo -> hi, boundary values at hi included),
the Newton and stepping options. `run_step(step, x0)` advances lam from `lam0` to `lam1` with the
cut-back/grow control of `cgfem.solver.newton.continuation` (or, without stepping options, solves
once at `lam1`); `solve_increment` is the solve of one increment, for loops with a control of
their own (the pressure stepping of `cgfem.protocol.permeation.flux_capacity`).

Failure is a value here as in `newton`: the caller turns an unconverged `ContinuationResult` into
a `NumericalError` with its physical reading.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from cgfem.solver.newton import (ContinuationResult, NewtonOptions, NewtonResult, Scales,
                                 SteppingOptions, StepRecord, continuation, newton)

__all__ = ["History", "Start", "Step", "run_step", "solve_increment"]


@dataclass
class Start:
    """The Newton start of one increment."""

    x: np.ndarray
    #: the predictor solves the same discrete equations (e.g. the confined column on a laterally
    #: uniform specimen): Newton runs with `Step.exact_opts`, which may accept the start as it is
    exact: bool = False
    #: the start is an extrapolation away from the converged state of the previous increment; if
    #: Newton fails from it, `Step.retry_within` decides whether to solve again from that state
    predicted: bool = False


class History:
    """The converged states of a step so far, its start included (the last two are kept)."""

    def __init__(self, lam: float, x: np.ndarray):
        self.count = 1
        self._last = [(lam, x)]

    def add(self, lam: float, x: np.ndarray) -> None:
        self._last = (self._last + [(lam, x)])[-2:]
        self.count += 1

    def secant(self, lo: float, hi: float) -> np.ndarray | None:
        """The secant extrapolation of the last two converged states to hi, when the last one is
        at lo; None otherwise."""
        if self.count < 2 or self._last[-1][0] != lo:
            return None
        (l1, x1), (l0, x0) = self._last[-1], self._last[-2]
        if not l1 > l0:
            return None
        return x1 + (hi - l1) / (l1 - l0) * (x1 - x0)


@dataclass
class Step:
    """One step of the protocol: constraint set, load path, predictor, options."""

    name: str
    dm: object                     # the DofMap of the constraint set (DiscreteModel.bc)
    model: object                  # the DiscreteModel
    #: the load path: lam -> (x -> Evaluation), the residual and tangent at the load lam
    residual: Callable[[float], Callable]
    scales: Scales
    opts: NewtonOptions
    #: None: one Newton solve at lam1 from the given state (no predictor, no progress report)
    stepping: SteppingOptions | None = None
    #: (converged x at lo, lo, hi, History) -> Start; None: start from the converged state
    start: Callable | None = None
    #: Newton options of an exact start (Start.exact); None: `opts`
    exact_opts: NewtonOptions | None = None
    #: a predicted start (Start.predicted) that fails after at most this many iterations is
    #: solved again from the converged state with `opts` (math.inf: always; None: never)
    retry_within: float | None = None
    #: from the second increment on, Newton starts with the factorization the previous solve on
    #: this constraint set left (`newton(..., allow_stale_start=True)`)
    reuse_across_steps: bool = False
    lam0: float = 0.0
    lam1: float = 1.0
    progress: Callable | None = None       # progress(lam, NewtonResult) after each increment


def solve_increment(step: Step, x: np.ndarray, lo: float, hi: float,
                    history: History | None = None) -> tuple[np.ndarray, NewtonResult]:
    """Newton solve of the increment lo -> hi from the converged state x at lo; the converged
    state is added to `history`. Returns (x_new, NewtonResult) (x_new is a start when not
    converged, as `newton` returns)."""
    history = history if history is not None else History(lo, x)
    start = step.start(x, lo, hi, history) if step.start is not None else Start(x)
    evaluate = step.residual(hi)
    opts = step.exact_opts if (start.exact and step.exact_opts is not None) else step.opts
    stale = step.reuse_across_steps and history.count > 1
    xn, res = newton(evaluate, start.x, step.dm, step.model, step.scales, opts,
                     allow_stale_start=stale)
    if (not res.converged and start.predicted and step.retry_within is not None
            and res.iterations <= step.retry_within):
        xn, res2 = newton(evaluate, x, step.dm, step.model, step.scales, step.opts)
        res2.iterations += res.iterations
        res = res2
    if res.converged:
        history.add(hi, xn)
    return xn, res


def run_step(step: Step, x0: np.ndarray) -> tuple[np.ndarray, ContinuationResult]:
    """Solve the step from the state x0 at lam0. With `step.stepping`: continuation in lam from
    lam0 to lam1 (cut back on failure, grow after easy increments); the last converged state and
    lam are returned when the smallest increment fails. Without: one Newton solve at lam1."""
    if step.stepping is None:
        x, res = newton(step.residual(step.lam1), x0, step.dm, step.model, step.scales, step.opts)
        if res.converged:
            return x, ContinuationResult(True, step.lam1, [StepRecord(step.lam1, res.iterations)],
                                         None, res.iterations)
        return x, ContinuationResult(False, step.lam0, [], res, res.iterations)
    history = History(step.lam0, x0)
    return continuation(x0, lambda x, lo, hi: solve_increment(step, x, lo, hi, history),
                        step.stepping, lam0=step.lam0, lam1=step.lam1, progress=step.progress)
