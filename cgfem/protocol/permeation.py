"""Bioreactor steps: precompression (drained) and permeation (steady or ramp + hold).

Boundary conditions (paper Fig. 4): symmetry planes u_n = 0; outer cylinder u_r = 0 (frictionless
chamber wall); drain face u_z = 0 and p = 0; supply face u_z set by the platen and, in permeation,
a prescribed inflow per current (or reference) face area. Drained steps hold p = 0 everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from cgfem.errors import NumericalError
from cgfem.solver.newton import NewtonResult, newton
from cgfem.solver.steps import Start, Step, run_step, solve_increment

#: predicted starts (uniform strain, confined column) that already meet the tolerance are accepted
#: without a Newton iteration (NewtonOptions.accept_converged_start); False only for benchmarks
ACCEPT_CONVERGED_START = True
#: flux-continuation steps after the first start with the previous step's factorization
REUSE_ACROSS_STEPS = True


def _predicted(opts):
    return replace(opts, accept_converged_start=ACCEPT_CONVERGED_START)


@dataclass
class StepStats:
    name: str
    converged: bool = True
    steps: int = 0
    newton_iterations: int = 0
    factorizations: int = 0
    wall_s: float = 0.0
    extra: dict = field(default_factory=dict)


def _platen_predictor(sp, x, dz):
    """Add a uniform axial strain increment taking the supply face down by dz (mm)."""
    u, _ = sp.model.split(x)
    u[:, 2] += dz * sp.mesh.p[2] / sp.height0_mm


def set_platen(sp, x, height_mm: float) -> np.ndarray:
    """Copy of x with the supply-face nodes at z = height_mm (u_z prescribed)."""
    x = x.copy()
    u, _ = sp.model.split(x)
    sup = sp.mesh.nodes("supply")
    u[sup, 2] = height_mm - sp.height0_mm
    return x


def drained_equilibrium(sp, x, gs, *, platen_from: float, platen_to: float, name: str,
                        bc="bioreactor_drained", progress=None,
                        first_fraction: float | None = 1.0):
    """Drained equilibrium while the platen moves from one height to another (continuation).

    `first_fraction`: the first continuation step (fraction of the platen travel; None: the
    configured `solver.stepping.initial_fraction`). The default tries the whole travel in one step:
    the uniform-strain predictor is the exact drained solution of the homogeneous confined disk
    (day 0), and a start that already meets the tolerance is accepted without an iteration."""
    import time

    t0 = time.perf_counter()
    dm = sp.model.bc(bc)
    asm = sp.assembler
    x = set_platen(sp, x, platen_from)
    sp.model.set_pressure(x, 0.0)
    f0 = dm.stats["factorizations"]

    def start(xc, lo, hi, _history):
        xt = xc.copy()
        h_lo = platen_from + lo * (platen_to - platen_from)
        h_hi = platen_from + hi * (platen_to - platen_from)
        _platen_predictor(sp, xt, h_hi - h_lo)
        return Start(set_platen(sp, xt, h_hi), exact=True)

    step = Step(name, dm, sp.model, lambda lam: (lambda y: asm.assemble(y, dm, gs, steady=True)),
                sp.scales(), sp.newton_opts, exact_opts=_predicted(sp.newton_opts))
    if platen_from != platen_to:
        opts = sp.step_opts
        if first_fraction is not None:
            opts = replace(opts, initial_fraction=max(first_fraction, opts.min_fraction))
        step = replace(step, stepping=opts, start=start, progress=progress)
    x, cres = run_step(step, x)
    stats = StepStats(name, cres.converged, len(cres.steps), cres.newton_iterations,
                      dm.stats["factorizations"] - f0, time.perf_counter() - t0)
    if not cres.converged:
        raise NumericalError(_explain(cres.failure, sp, "drained equilibrium"), step=name)
    return x, stats


def permeate_steady(sp, x, gs, velocity_mm_per_s: float, *, current_area=True, progress=None,
                    predictor: bool = True):
    """Direct steady state by continuation in the inflow 0 -> v (no solid-velocity term).

    `predictor`: every step starts from the confined-column steady state at its target inflow
    (cgfem/protocol/predictor.py) and the first step takes the whole inflow; on a laterally uniform
    specimen that state solves the 3D equations and the solve ends after the residual check.
    Otherwise the steps start from a secant extrapolation of the last two states."""
    import time

    t0 = time.perf_counter()
    dm = sp.model.bc("permeation")
    asm = sp.assembler
    f0 = dm.stats["factorizations"]
    column = None
    if predictor:
        from cgfem.protocol.predictor import make_column

        column = make_column(sp, gs)
    column_fails = [np.inf]             # the column has no steady state at or above this fraction

    def start(xc, lo, hi, history):
        if column is not None and hi < column_fails[0]:
            xp = column.steady(xc, hi * velocity_mm_per_s)
            if xp is None:
                column_fails[0] = hi
                return Start(xc)
            return Start(xp, exact=True, predicted=True)
        xs = history.secant(lo, hi)                          # secant predictor
        return Start(xc) if xs is None else Start(xs, predicted=True)

    # a fold in the flux (no steady state beyond it) shows as repeated cutbacks: stop at 2 % of
    # the flux and let the pressure-controlled continuation decide; if a steady state exists it
    # also delivers the start from which Newton reaches the target flux
    opts = replace(sp.step_opts, min_fraction=max(sp.step_opts.min_fraction, 0.02))
    if column is not None:
        opts = replace(opts, initial_fraction=1.0)
    step = Step("permeation_steady", dm, sp.model,
                lambda lam: (lambda y: asm.assemble(y, dm, gs, steady=True,
                                                    velocity=lam * velocity_mm_per_s,
                                                    current_area=current_area)),
                sp.scales(velocity_mm_per_s), sp.newton_opts, stepping=opts, start=start,
                exact_opts=_predicted(sp.newton_opts), retry_within=2,
                # from the second step on, start with the factorization of the previous step
                reuse_across_steps=REUSE_ACROSS_STEPS, progress=progress)
    x_start = x
    x, cres = run_step(step, x)
    stats = StepStats("permeation_steady", cres.converged, len(cres.steps), cres.newton_iterations,
                      dm.stats["factorizations"] - f0, time.perf_counter() - t0,
                      dict(velocity_fraction_reached=cres.lam))
    if column is not None:
        stats.extra["predictor"] = "column"
    if not cres.converged:
        reached = cres.lam * velocity_mm_per_s * 1e3
        target = velocity_mm_per_s * 1e3
        # on the mesh (not the column): the pressure branch brackets the target with mesh states
        diag = flux_capacity(sp, x_start, gs, velocity_mm_per_s, column=False)
        tried = ""
        if diag.max_flux_mm_per_s >= velocity_mm_per_s and diag.bracket is not None:
            # a steady state exists: solve the target on the pressure-controlled branch
            xn, branch = target_on_pressure_branch(sp, gs, velocity_mm_per_s, diag.bracket, step)
            if xn is not None:
                stats.converged = True
                stats.newton_iterations += branch["newton_iterations"]
                stats.extra.update(via_pressure_control=True, velocity_fraction_reached=1.0,
                                   **{k: v for k, v in branch.items() if k != "newton_iterations"})
                stats.wall_s = time.perf_counter() - t0
                return xn, stats
            tried = "; " + branch["diagnosis"]
        if diag.max_flux_mm_per_s < velocity_mm_per_s:
            from cgfem.protocol.capacity import steady_state_verdict

            # no steady state on this mesh: the specimen's (mesh-converged) capacity decides
            raise steady_state_verdict(sp, gs, x_start, velocity_mm_per_s, diag.max_flux_mm_per_s,
                                       diag.pressure_at_max_MPa, diag.reason, reached * 1e-3)
        raise NumericalError(
            f"the solver failed at {reached:.4g} um/s (target {target:.4g} um/s) although a steady "
            f"state exists (pressure-controlled continuation reaches "
            f"{diag.max_flux_mm_per_s * 1e3:.4g} um/s): "
            + _explain(cres.failure, sp, "steady permeation") + tried, step="permeation")
    return x, stats


@dataclass
class FluxCapacity:
    """Result of a pressure-controlled continuation: the flux-pressure curve of the specimen."""

    max_flux_mm_per_s: float
    pressure_at_max_MPa: float
    reason: str
    curve: list
    x_at_max: np.ndarray | None = None
    #: when the target flux was reached: the two converged states of the curve around it,
    #: ((P_lo, q_lo, x_lo), (P_hi, q_hi, x_hi)) with q_lo < target <= q_hi (MPa, mm/s)
    bracket: tuple | None = None


def inflow(sp, x, gs, dm) -> float:
    """Mean inflow per supply-face area (mm/s) of a pressure-controlled steady state."""
    ev = sp.assembler.assemble(x, dm, gs, steady=True, with_tangent=False)
    return -sp.model.fluid_flow(ev.R_full, "supply") / sp.model.face_area("supply")


def pressure_step(sp, gs, v_scale_mm_per_s: float) -> Step:
    """The pressure-controlled steady problem (constraint set `pressure_control`): the load
    parameter is the prescribed supply pressure, MPa (drain p = 0); each increment starts from the
    converged state with the supply pressure set to the new value."""
    dm = sp.model.bc("pressure_control")
    sup = sp.mesh.nodes("supply")

    def start(xc, lo, hi, _history):
        xt = xc.copy()
        sp.model.set_pressure(xt, hi, sup)
        return Start(xt)

    return Step("pressure_control", dm, sp.model,
                lambda P: (lambda y: sp.assembler.assemble(y, dm, gs, steady=True)),
                sp.scales(v_scale_mm_per_s), sp.newton_opts, start=start)


def flux_capacity(sp, x_drained, gs, v_target_mm_per_s: float, dp0_MPa: float = 0.05,
                  dp_max_MPa: float = 20.0, column: bool = True) -> FluxCapacity:
    """Trace the steady flux as a function of a prescribed supply pressure (drain p = 0).

    Pressure control has a solution up to pore collapse even where flux control has none: if the
    flux peaks below the target, no steady state exists at that flux (the compacting drain layer
    throttles the flow faster than the pressure drives it). Stops at the peak, at the target, or
    when the drain-side pores close. A laterally uniform specimen is traced on its exact confined
    column (`Column.pressure_trace`, the same stepping; cgfem/protocol/confined.py) unless
    `column` is False (the mesh's continuation, which also brackets the target: `bracket`).
    """
    from cgfem.protocol.predictor import column_for

    col = column_for(sp, gs) if column else None
    s = None if col is None else col.uniform(x_drained)
    if s is not None and col.isotropic(col.layer_stress(s[0])[1]):
        # a laterally uniform confined specimen: the same continuation on its exact column
        mx, P, reason, curve, best = col.pressure_trace(s[0], v_target_mm_per_s, dp0_MPa, dp_max_MPa)
        return FluxCapacity(mx, P, reason, curve, col.prolong(x_drained, best[0], best[1], 0.0))
    step = pressure_step(sp, gs, v_target_mm_per_s)
    dm = step.dm
    x = x_drained.copy()
    P, dP, q_x = 0.0, dp0_MPa, 0.0          # q_x: the inflow of the state x
    curve = [(0.0, 0.0)]
    best = (0.0, 0.0)
    x_best = x
    bracket = None
    reason = "pressure limit reached"
    while P < dp_max_MPa:
        xn, res = solve_increment(step, x, P, P + dP)
        if not res.converged:
            if dP < max(1e-4 * dp0_MPa, 0.01 * P):          # pressure resolved to 1 %
                reason = ("the drain-side pores close" if res.reason == "pore_collapse"
                          else f"pressure continuation stopped ({res.reason})")
                break
            dP *= 0.5
            continue
        below = (P, q_x, x)
        x, P = xn, P + dP
        q = q_x = inflow(sp, x, gs, dm)
        curve.append((P, q))
        if q > best[0]:
            best, x_best = (q, P), x
        if q >= v_target_mm_per_s:
            reason = "target flux reached"
            bracket = (below, (P, q, x))
            break
        if q < best[0]:
            if dP < 0.05 * dp0_MPa:
                reason = "the flux decreases with pressure beyond this point"
                break
            x, P, dP, q_x = x_best, best[1], 0.25 * dP, best[0]   # refine around the peak
            continue
        dP *= 1.5
    return FluxCapacity(best[0], best[1], reason, curve, x_best, bracket)


#: the supply pressure of the target flux on the pressure-controlled branch is accepted when its
#: inflow is within this fraction of the target (the flux-controlled Newton then starts within
#: its tolerance on a laterally uniform specimen)
BRANCH_FLUX_RTOL = 1e-9


def target_on_pressure_branch(sp, gs, v_mm_per_s: float, bracket, flux_step: Step,
                              max_evaluations: int = 40):
    """The steady state at the target inflow `v_mm_per_s`, found on the pressure-controlled curve.

    `bracket` ((P_lo, q_lo, x_lo), (P_hi, q_hi, x_hi)): two converged pressure-controlled states
    with q_lo < v <= q_hi (`FluxCapacity.bracket`). The supply pressure P* whose inflow equals v is
    the root of the 1D function P -> inflow(P) - v on [P_lo, P_hi] (Illinois regula falsi, each
    evaluation a pressure-controlled Newton solve from the nearer bracketing state); from that
    state the flux-controlled Newton of `flux_step` runs at v (on a laterally uniform specimen the
    state already meets its tolerance). If it fails, a short flux continuation runs from the
    bracketing state at q_lo to v. Returns (x, info) with info the Newton iterations, the supply
    pressure and the number of pressure solves, or (None, info) with info["diagnosis"] naming
    what was tried."""
    pstep = pressure_step(sp, gs, v_mm_per_s)
    dm = pstep.dm
    (Pa, qa, xa), (Pb, qb, xb) = bracket
    fa, fb = qa - v_mm_per_s, qb - v_mm_per_s
    n_eval = n_it = 0
    side = 0
    x_root, P_root, f_root = (xb, Pb, fb) if abs(fb) <= abs(fa) else (xa, Pa, fa)
    diagnosis = ""
    while abs(f_root) > BRANCH_FLUX_RTOL * v_mm_per_s and n_eval < max_evaluations:
        if not Pb - Pa > 1e-14 * Pb:
            break
        P = Pb - fb * (Pb - Pa) / (fb - fa)
        P = min(max(P, Pa + 1e-3 * (Pb - Pa)), Pb - 1e-3 * (Pb - Pa))   # strictly inside
        x0, P0 = (xa, Pa) if P - Pa <= Pb - P else (xb, Pb)
        xn, res = solve_increment(pstep, x0, P0, P)
        n_eval += 1
        n_it += res.iterations
        if not res.converged:
            sub = replace(pstep, stepping=replace(sp.step_opts, initial_fraction=0.25,
                                                  min_fraction=1e-3), lam0=P0, lam1=P)
            xn, cres = run_step(sub, x0)
            n_it += cres.newton_iterations
            if not cres.converged:
                diagnosis = (f"the pressure-controlled solve at {P:.6g} MPa between the bracketing "
                             f"states failed ({_explain(cres.failure, sp, 'pressure control')})")
                return None, dict(diagnosis=diagnosis, newton_iterations=n_it)
        f = inflow(sp, xn, gs, dm) - v_mm_per_s
        if abs(f) < abs(f_root):
            x_root, P_root, f_root = xn, P, f
        if f < 0:
            Pa, fa, xa = P, f, xn
            if side == -1:
                fb *= 0.5                    # Illinois: the retained end's value halved
            side = -1
        else:
            Pb, fb, xb = P, f, xn
            if side == 1:
                fa *= 0.5
            side = 1
    info = dict(branch_supply_pressure_MPa=float(P_root), branch_pressure_solves=n_eval,
                branch_flux_error_um_per_s=float(f_root) * 1e3)
    # the flux-controlled Newton at the target from the pressure-branch state
    direct = replace(flux_step, stepping=None, start=None, reuse_across_steps=False,
                     opts=flux_step.exact_opts or flux_step.opts)
    xn, res = run_step(direct, x_root)
    n_it += res.newton_iterations
    if res.converged:
        return xn, dict(info, newton_iterations=n_it, branch_route="newton")
    newton_why = res.failure.reason if res.failure is not None else "not converged"
    # a short flux continuation from the bracketing state below the target
    lam0 = max(qa, 0.0) / v_mm_per_s
    hist_start = lambda xc, lo, hi, history: (                           # noqa: E731
        Start(xc) if history.secant(lo, hi) is None else Start(history.secant(lo, hi), predicted=True))
    cont = replace(flux_step, start=hist_start, exact_opts=None, reuse_across_steps=False,
                   retry_within=2, lam0=lam0, lam1=1.0, progress=None,
                   stepping=replace(flux_step.stepping or sp.step_opts, initial_fraction=0.25,
                                    min_fraction=1e-4))
    xc, cres = run_step(cont, xa)
    n_it += cres.newton_iterations
    if cres.converged:
        return xc, dict(info, newton_iterations=n_it, branch_route="flux_continuation")
    reached = cres.lam * v_mm_per_s * 1e3
    diagnosis = (f"on the pressure-controlled branch the inflow {(v_mm_per_s + f_root) * 1e3:.6g} "
                 f"um/s is reached at a supply pressure of {P_root:.6g} MPa ({n_eval} pressure "
                 f"solves), but the flux-controlled Newton from that state failed ({newton_why}) and "
                 f"a flux continuation from {qa * 1e3:.4g} um/s stopped at {reached:.4g} um/s ("
                 + _explain(cres.failure, sp, "steady permeation") + ")")
    return None, dict(info, diagnosis=diagnosis, newton_iterations=n_it)


def supply_pressure(sp, x) -> float:
    """Mean pore pressure over the supply-face nodes, MPa."""
    _, p = sp.model.split(x)
    return float(p[sp.mesh.nodes("supply")].mean())


def ramp_and_hold(sp, solve, accept, pressure, ramp_s: float, *, dt0: float, steady_rtol: float,
                  hold_max_s: float, progress=None):
    """The adaptive backward-Euler time loop of a transient permeation: the inflow ramps over
    ramp_s, then holds until the supply pressure changes by less than steady_rtol per step.

    solve(fraction, dt) -> (res, iterations): one step to the inflow fraction `fraction` of the
    target (res.converged, res.iterations as a NewtonResult); accept(): make the step's state the
    current one; pressure(): the current supply pressure, MPa. A step that fails is cut back
    (sp.step_opts.cutback) down to 1e-6 ramp_s, then NumericalError. Returns (t, steps, iterations).
    """
    opts = sp.step_opts
    t, dt = 0.0, min(dt0, ramp_s)
    nsteps = nit = 0
    p_old = pressure()
    while t < ramp_s + hold_max_s:
        if t < ramp_s:
            dt = min(dt, ramp_s - t)
        t_new = t + dt
        res, iterations = solve(min(t_new / ramp_s, 1.0), dt)
        nit += iterations
        if not res.converged:
            dt *= opts.cutback
            if dt < 1e-6 * ramp_s:
                raise NumericalError(
                    f"transient permeation stopped at t = {t:.4g} s: "
                    + _explain(res, sp, "transient permeation"), step="permeation")
            continue
        accept()
        t = t_new
        nsteps += 1
        p_new = pressure()
        change = abs(p_new - p_old) / max(abs(p_new), 1e-12)
        p_old = p_new
        if progress is not None:
            progress(t, res)
        if res.iterations <= opts.easy_iterations:
            dt *= opts.grow
        if t >= ramp_s and change < steady_rtol:
            return t, nsteps, nit
    raise NumericalError(f"no steady state within {hold_max_s:g} s of hold", step="permeation")


def permeate_transient(sp, x, gs, velocity_mm_per_s: float, ramp_s: float, *, dt0: float = 10.0,
                       steady_rtol: float = 1e-4, hold_max_s: float = 2e4, current_area=True,
                       progress=None, predictor: bool = True):
    """Backward-Euler ramp of the inflow over ramp_s, then hold until the supply pressure settles
    (`ramp_and_hold`).

    `predictor`: each step's Newton starts from the backward-Euler step of the confined column
    (cgfem/protocol/predictor.py), which on a laterally uniform specimen is the 3D step to round-off."""
    import time

    t0 = time.perf_counter()
    dm = sp.model.bc("permeation")
    asm = sp.assembler
    model = sp.model
    f0 = dm.stats["factorizations"]
    column = None
    if predictor:
        from cgfem.protocol.predictor import make_column

        column = make_column(sp, gs)
    nopts_pred = _predicted(sp.newton_opts)
    cur = {"x": x, "Jn": np.linalg.det(model.deformation(x)), "xn": None}

    def solve(fraction, dt):
        x, Jn = cur["x"], cur["Jn"]
        v = velocity_mm_per_s * fraction
        scales = sp.scales(velocity_mm_per_s, dt)
        ev = lambda y: asm.assemble(y, dm, gs, steady=False, velocity=v, Jn=Jn, dt=dt,
                                    current_area=current_area)
        xp = None if column is None else column.step(x, v, dt, column.layer_means(Jn))
        nit = 0
        if xp is not None:
            xn, res = newton(ev, xp, dm, model, scales, nopts_pred, allow_stale_start=True)
            if not res.converged:        # the column step was not a good start: the plain step
                nit += res.iterations
                xn, res = newton(ev, x, dm, model, scales, sp.newton_opts, allow_stale_start=True)
        else:
            xn, res = newton(ev, x, dm, model, scales, sp.newton_opts, allow_stale_start=True)
        cur["xn"] = xn
        return res, nit + res.iterations

    def accept():
        cur["x"] = cur["xn"]
        cur["Jn"] = np.linalg.det(model.deformation(cur["x"]))

    t, nsteps, nit = ramp_and_hold(sp, solve, accept, lambda: supply_pressure(sp, cur["x"]), ramp_s,
                                   dt0=dt0, steady_rtol=steady_rtol, hold_max_s=hold_max_s,
                                   progress=progress)
    stats = StepStats("permeation_transient", True, nsteps, nit,
                      dm.stats["factorizations"] - f0, time.perf_counter() - t0,
                      dict(time_s=t))
    return cur["x"], stats


def _explain(res: NewtonResult | None, sp, what: str) -> str:
    """A physical reading of a Newton failure."""
    if res is None:
        return f"{what} did not converge"
    layer = None
    if res.worst_element >= 0:
        layer = int(sp.mesh.layer[res.worst_element]) + 1
    where = f" (worst element in layer {layer} of {sp.mesh.n_thickness}, 1 = drain)" if layer else ""
    if res.reason == "pore_collapse":
        return (f"{what}: pore collapse, J fell to the solid volume fraction{where}; "
                "the drain-side layer is compacted to zero porosity")
    if res.reason == "inverted":
        return f"{what}: an element inverted (J <= 0){where}"
    pore = f", min J/phi_s = {res.min_pore:.3g}" if np.isfinite(res.min_pore) else ""
    return f"{what}: Newton failed ({res.reason}){where}{pore}"
