"""Pseudo-time (viscous) regularisation of a quasi-static step: past a limit point of its load path.

A load continuation (`cgfem.solver.steps.run_step`) follows one equilibrium branch R(x, lam) = 0 and
cannot pass a limit point (fold) of that branch: there the tangent dR/dx becomes singular, the
branch turns back in lam, and cut-back only creeps towards the fold. The end state at lam1 may
still exist on another (stable) branch. `relax` reaches it by an implicit gradient flow: every
pseudo-time step solves

    R(x, lam_k) + eta D (x - x_{k-1}) = 0,

with D the absolute diagonal of the tangent at the stalled state on the displacement dofs (a
lumped "viscosity", scaled per dof like the stiffness) and eta > 0 the inverse pseudo-time step.
For eta D larger than the most negative eigenvalue of the tangent the regularised tangent
K + eta D is positive definite, so each step has a solution near x_{k-1} and Newton finds it;
the viscous force eta D (x - x_{k-1}) is the residual of the unregularised equations. lam is
raised to lam1 step by step, eta is cut 4x after an easy step and raised 4x after a failed one
(the regularisation "continued to zero"), and once lam = lam1 the plain Newton of R(x, lam1) = 0
from the relaxed state ends the step: the result is an equilibrium of the unregularised equations
to the configured tolerance; the regularisation only changed the path to it. For a symmetric
(hyperelastic, dead-load) problem the flow decreases the potential energy, so it ends in a stable
equilibrium unless started exactly on an unstable one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from cgfem.solver.newton import NewtonResult, newton

__all__ = ["RelaxResult", "relax"]


@dataclass
class RelaxResult:
    converged: bool
    lam: float                    # the load parameter of the returned state
    steps: int                    # pseudo-time steps taken (converged or not)
    newton_iterations: int
    eta: float                    # the regularisation of the last step
    failure: NewtonResult | None = None
    reason: str = ""


class _Damped:
    """An assembly Evaluation with the viscous term added (residual now, tangent on first use)."""

    def __init__(self, ev, add, diag, pos):
        self._ev, self._diag, self._pos = ev, diag, pos
        self.ok, self.min_J, self.min_pore = ev.ok, ev.min_J, ev.min_pore
        self.worst_element, self.R_full, self.J = ev.worst_element, ev.R_full, ev.J
        self.R = ev.R + add if ev.ok else ev.R

    @property
    def K(self):
        K = self._ev.K.copy()
        K.data[self._pos] += self._diag
        return K


def _diagonal_positions(K) -> np.ndarray:
    """Position of every diagonal entry in K.data (CSR whose pattern holds the diagonal)."""
    n = K.shape[0]
    pos = np.empty(n, dtype=np.int64)
    for i in range(n):
        row = K.indices[K.indptr[i]:K.indptr[i + 1]]
        j = np.nonzero(row == i)[0]
        if j.size == 0:
            raise ValueError(f"row {i} of the tangent has no diagonal entry")
        pos[i] = K.indptr[i] + j[0]
    return pos


def _to_local(model):
    """v (global components) -> node-local components, from `model.local_to_global` applied to the
    unit vectors of each node slot (an orthogonal map per node)."""
    nn = model.nnodes
    ndn = model.ndof // nn
    probes = []
    for c in range(ndn):
        e = np.zeros((nn, ndn))
        e[:, c] = 1.0
        probes.append(model.local_to_global(e.ravel()).reshape(nn, ndn))

    def to_local(v):
        g = v.reshape(nn, ndn)
        return np.stack([(p * g).sum(axis=1) for p in probes], axis=1).ravel()

    return to_local


def relax(step, x0: np.ndarray, lam0: float, *, eta0: float = 1e-2, eta_max: float = 1e4,
          eta_min: float = 1e-8, dlam0: float | None = None, max_steps: int = 200,
          final_iter: int = 12) -> tuple[np.ndarray, RelaxResult]:
    """From the converged state x0 at lam0 of `step` (a `cgfem.solver.steps.Step`), reach the
    equilibrium at step.lam1 by pseudo-time steps (see the module doc). Returns (x, RelaxResult);
    when not converged, x is the last pseudo-time state and RelaxResult.reason says why."""
    dm, model, scales = step.dm, step.model, step.scales
    lam1 = step.lam1
    opts = replace(step.opts, reuse_factorization=False)        # full Newton, the configured limits
    final = replace(opts, max_iter=min(opts.max_iter, final_iter))
    ev0 = step.residual(lam0)(x0)
    if not ev0.ok:
        return x0, RelaxResult(False, lam0, 0, 0, eta0, None, "the start state is not admissible")
    K0 = ev0.K
    pos = _diagonal_positions(K0)
    D = np.abs(K0.data[pos])
    disp = ~dm.is_pressure
    typical = float(np.median(D[disp])) if disp.any() else 1.0
    D = np.where(disp, np.where(D > 0, D, typical), 0.0)
    to_local = _to_local(model)
    free = dm.free
    x, lam, eta = x0, lam0, eta0
    dlam = dlam0 if dlam0 is not None else 0.05 * (lam1 - lam0)
    n_it = 0
    last = None
    for k in range(1, max_steps + 1):
        lam_t = min(lam1, lam + dlam)
        base = step.residual(lam_t)
        x_ref, d = x, eta * D

        def evaluate(y, base=base, x_ref=x_ref, d=d):
            return _Damped(base(y), d * to_local(y - x_ref)[free], d, pos)

        xn, res = newton(evaluate, x, dm, model, scales, opts)
        n_it += res.iterations
        if not res.converged:
            last = res
            eta *= 4.0
            dlam *= 0.5
            if eta > eta_max:
                return x, RelaxResult(False, lam, k, n_it, eta, res,
                                      f"the regularised step failed up to eta = {eta_max:g} ({res.reason})")
            continue
        x, lam = xn, lam_t
        if res.iterations <= 5:
            eta = max(eta * 0.25, eta_min)
            dlam *= 2.0
        if lam >= lam1:
            xe, rese = newton(step.residual(lam1), x, dm, model, scales, final)
            n_it += rese.iterations
            if rese.converged:
                return xe, RelaxResult(True, lam1, k, n_it, eta)
            last = rese
    return x, RelaxResult(False, lam, max_steps, n_it, eta, last,
                          f"no equilibrium within {max_steps} pseudo-time steps")
