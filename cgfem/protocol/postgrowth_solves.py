"""Solves of the postgrowth experiments: unloading released constraints, confined compression.

Both are steps (`cgfem.solver.steps.Step`) with secant or column-scaling predictors, finished by a
tight full-Newton polish, on the named boundary-condition sets of the model (`DiscreteModel.bc`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from cgfem.errors import NumericalError
from cgfem.solver.newton import NewtonOptions, SteppingOptions
from cgfem.solver.steps import Start, Step, run_step


def _current(sp, x):
    u, _ = sp.model.split(x)
    return sp.mesh.p.T + u


def _step_opts(sp) -> SteppingOptions:
    """Try each step whole first (good predictors); cut back as the run's stepping options say."""
    s = sp.step_opts
    return SteppingOptions(1.0, s.min_fraction, s.cutback, s.grow, s.easy_iterations)


def _polish(sp, evaluate, x, dm):
    """One or two more full Newton iterations at a tight absolute tolerance (1e-12 of the typical
    nodal force): measurement-grade equilibrium at the end of each step (the configured
    tolerance is relative to the step's first residual, and the modified Newton converges only
    linearly to it). Keeps x when round-off forbids more."""
    opts = NewtonOptions(max_iter=4, rtol=1e-12, atol=1e-12,
                         max_line_search=sp.newton_opts.max_line_search,
                         reuse_factorization=False)       # full Newton: quadratic at the end
    xp, res = run_step(Step("polish", dm, sp.model, lambda lam: evaluate, sp.scales(), opts), x)
    return xp, res.newton_iterations


def _fail(sp, cres, what, step):
    from cgfem.protocol.permeation import _explain

    reached = f" (reached {cres.lam:.1%} of the step)" if cres is not None else ""
    raise NumericalError(_explain(cres.failure if cres else None, sp, what) + reached, step=step)


def unload(sp, x, gs, dm_from, dm_to, *, name: str, progress=None, assembler=None):
    """Remove the constraints of `dm_from` that `dm_to` frees: their reactions in the equilibrium
    state x (constraint set dm_from) become dead loads, reduced to zero by continuation.

    `assembler`: the one to use once the constraints are gone (default sp.assembler; the free
    release uses sp.free_assembler). Returns (x, StepStats-like dict). Raises NumericalError when
    the continuation stalls.
    """
    asm, model = assembler or sp.assembler, sp.model
    released = model.released_dofs(dm_from, dm_to)
    ev = sp.assembler.assemble(x, dm_from, gs, steady=True, with_tangent=False)
    if not ev.ok:
        raise NumericalError(f"{name}: the starting state has inverted or collapsed elements",
                             step=name)
    r = np.where(released, ev.R_full, 0.0)

    def residual(lam):
        f = (1.0 - lam) * r
        return lambda y: asm.assemble(y, dm_to, gs, steady=True, f_ext=f)

    def start(xc, lo, hi, history):
        xs = history.secant(lo, hi)                              # secant predictor
        return Start(xc) if xs is None else Start(xs, predicted=True)

    step = Step(name, dm_to, model, residual, sp.scales(), sp.newton_opts, stepping=_step_opts(sp),
                start=start, retry_within=math.inf, progress=progress)
    t0 = time.perf_counter()
    x1, cres = run_step(step, x)
    relaxed = None
    if not cres.converged:
        # the continuation cut back to solver.stepping.min_fraction of the step: the dead-load
        # path has a limit point there (docs/theory.md, "Robust steps"); the pseudo-time
        # regularisation reaches the unloaded equilibrium past it
        from cgfem.solver.relax import relax

        x1, relaxed = relax(step, x1, cres.lam)
        if not relaxed.converged:
            from cgfem.protocol.permeation import _explain

            raise NumericalError(
                _explain(cres.failure, sp, f"{name} (constraints removed by unloading their reactions)")
                + f" (reached {cres.lam:.1%} of the step with load cut-back down to "
                f"{step.stepping.min_fraction:g} of it; a pseudo-time (viscous) regularisation from "
                f"there reached {relaxed.lam:.1%} in {relaxed.steps} steps: {relaxed.reason})", step=name)
    x1, extra = _polish(sp, lambda y: asm.assemble(y, dm_to, gs, steady=True), x1, dm_to)
    out = dict(name=name, steps=len(cres.steps),
               newton_iterations=cres.newton_iterations + extra + (relaxed.newton_iterations if relaxed else 0),
               wall_s=time.perf_counter() - t0,
               released_force_N=float(np.abs(r).sum()))
    if relaxed is not None:
        out["relaxation"] = dict(stalled_at=cres.lam, pseudo_time_steps=relaxed.steps,
                                 newton_iterations=relaxed.newton_iterations)
    return x1, out


def compress(sp, x, gs, dm, target_mm: float, *, name: str, progress=None):
    """Drained confined compression: move every supply-face node from its current height to the
    flat platen height `target_mm` (continuation; axial column-scaling predictor)."""
    mesh, model, asm = sp.mesh, sp.model, sp.assembler
    bottom, top = model.plane_nodes(0), model.plane_nodes(mesh.n_thickness)
    col = model.node_column
    Z = mesh.p[2]
    z_start = _current(sp, x)[top, 2]

    def start(xc, lo, hi, _history):
        """Each column's nodes keep their relative heights between drain and supply face."""
        xt = xc.copy()
        u, _ = model.split(xt)
        z = Z + u[:, 2]
        zb, zt = z[bottom], z[top]
        new_sup = z_start + hi * (target_mm - z_start)
        frac = (z - zb[col]) / (zt[col] - zb[col])
        u[:, 2] += frac * (new_sup - zt)[col]
        u[top, 2] = new_sup - Z[top]
        return Start(xt)

    step = Step(name, dm, model, lambda lam: (lambda y: asm.assemble(y, dm, gs, steady=True)),
                sp.scales(), sp.newton_opts, stepping=_step_opts(sp), start=start,
                progress=progress)
    t0 = time.perf_counter()
    x1, cres = run_step(step, x)
    if not cres.converged:
        _fail(sp, cres, f"{name} (drained confined compression)", name)
    x1, extra = _polish(sp, lambda y: asm.assemble(y, dm, gs, steady=True), x1, dm)
    return x1, dict(name=name, steps=len(cres.steps),
                    newton_iterations=cres.newton_iterations + extra,
                    wall_s=time.perf_counter() - t0)
