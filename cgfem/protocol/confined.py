"""The radially confined steps of the protocol through the confined-column reduction.

When the specimen is laterally uniform (every element layer in one growth state, flat node planes:
`Column.exact`, and in-plane isotropic layer stresses: `Column.isotropic`), the discrete equations
of the model in every radially confined step (precompression, daily permeation, re-equilibration
after growth, platen moves, transfer to the CC chamber, confined compression) have a laterally
uniform solution, and it is the solution of the confined column (cgfem/protocol/predictor.py)
mapped onto the mesh: u_z and p of every node from its node plane, no lateral displacement. The
model's residual of the mapped state is round-off (tests/test_confined.py), so these steps here
solve the column and map it, without the model's Newton or assembly, and the table fields of the
mapped states (centroid fields, platen stress, element volumes) come from the column's layers.
Growth of a specimen whose layers are uniform is solved once per layer and broadcast. Only the
free release (no radial confinement) runs on the model's mesh.

Every function here has the signature of the reference function it stands for and calls it when
the route does not apply: `predictor.ROUTE` False, a model without node planes, a laterally
non-uniform specimen or state (the column is then the reference's Newton predictor, nothing more).
"""

from __future__ import annotations

import time

import numpy as np

from cgfem.protocol import permeation as _pm
from cgfem.protocol import predictor as _pred
from cgfem.protocol.postgrowth_solves import compress as _compress
from cgfem.protocol.postgrowth_solves import unload as _unload
from cgfem.protocol.predictor import column_for
from cgfem.solver.newton import NewtonResult

__all__ = ["centroid_fields", "column_for", "compress", "drained_equilibrium", "element_volumes",
           "grow", "mechanics", "permeate_steady", "permeate_transient", "platen_stress", "route_applies",
           "transfer"]


def _uniform(sp, x, gs):
    """(column, u_z, p) when the route applies to the state x, else None."""
    col = column_for(sp, gs)
    if col is None:
        return None
    s = col.uniform(x)
    return None if s is None else (col, s[0], s[1])


def route_applies(sp, gs) -> bool:
    """True when the confined steps of the specimen in growth state `gs` go through the column."""
    return column_for(sp, gs) is not None


def _mapped(col, x, uz, p=None):
    p = np.zeros_like(uz) if p is None else p
    stress = col.layer_stress(uz)
    if not col.isotropic(stress[1]):
        return None
    return col.prolong(x, uz, p, lateral=0.0)


# ------------------------------------------------------------------------------ bioreactor steps
def drained_equilibrium(sp, x, gs, *, platen_from: float, platen_to: float, name: str,
                        bc="bioreactor_drained", progress=None, first_fraction: float | None = 1.0):
    """`cgfem.protocol.permeation.drained_equilibrium` (same arguments and result)."""
    t0 = time.perf_counter()
    col = column_for(sp, gs) if bc == "bioreactor_drained" else None
    if col is not None:
        uz, _ = col.restrict(x)
        out = col.drained(uz, top=platen_to - sp.height0_mm)
        xn = None if out is None else _mapped(col, x, out[0])
        if xn is not None:
            if progress is not None:
                progress(1.0, NewtonResult(True, out[1]))
            return xn, _pm.StepStats(name, True, 1, out[1], 0, time.perf_counter() - t0,
                                     dict(route="column"))
    return _pm.drained_equilibrium(sp, x, gs, platen_from=platen_from, platen_to=platen_to,
                                   name=name, bc=bc, progress=progress,
                                   first_fraction=first_fraction)


def permeate_steady(sp, x, gs, velocity_mm_per_s: float, *, current_area=True, progress=None,
                    predictor: bool = True, warm=None):
    """`cgfem.protocol.permeation.permeate_steady` (same arguments and result). On the column:
    Newton at the full inflow from `warm` = (yesterday's steady state, yesterday's drained state)
    at the same inflow if given, else the steady state by inflow continuation; if there is none,
    the column's pressure-controlled branch decides (a steady state on it at the target inflow,
    or the verdict of `cgfem.protocol.capacity.steady_state_verdict`)."""
    t0 = time.perf_counter()
    col = column_for(sp, gs) if predictor else None
    v = velocity_mm_per_s
    if col is not None:
        uz, p = col.restrict(x)
        out = None if warm is None else _warm_steady(col, uz, v, *warm)
        if out is None:
            out = col.steady_state(uz, p, v)
        extra = dict(route="column", predictor="column", velocity_fraction_reached=1.0)
        if out is None:
            # the inflow continuation stalled: the pressure-controlled branch of the column
            uz_d = col.drained(uz, top=float(uz[-1]))
            if uz_d is not None:
                mx, P, why, _, s_best = col.pressure_trace(uz_d[0], v)
                if mx >= v:
                    out = col.steady_state(s_best[0], s_best[1], v)
                    extra["via_pressure_control"] = True
                else:
                    from cgfem.protocol.capacity import steady_state_verdict

                    raise steady_state_verdict(sp, gs, x, v, mx, P, why,
                                               col.reached * v, column=col)
        if out is not None:
            xn = _mapped(col, x, out[0], out[1])
            if xn is not None:
                if progress is not None:
                    progress(1.0, NewtonResult(True, out[2]))
                return xn, _pm.StepStats("permeation_steady", True, 1, out[2], 0,
                                         time.perf_counter() - t0, extra)
    return _pm.permeate_steady(sp, x, gs, v, current_area=current_area, progress=progress,
                               predictor=predictor)


def _warm_steady(col, uz, v, x_warm, x_warm_base):
    """Newton at the full inflow v from the steady state x_warm of the day before (at the same
    inflow), moved by the change of the drained state since x_warm_base (the steady state moves
    little from one day to the next); None when Newton does not converge from it."""
    uz_prev = col.restrict(x_warm_base)[0]
    uz_s, p_s = col.restrict(x_warm)
    start = uz + (uz_s - uz_prev)
    start[0] = 0.0
    y, its, _ = col._solve(col._y(start, p_s), "permeation", v, 0.0, 1.0, None, *col._scales(v, 1.0))
    return None if y is None else (y[0::2].copy(), y[1::2].copy(), its)


def mechanics(sg, rho):
    """`sg.mechanics(rho)` (the growth state of the assembly), kept for the last state asked."""
    last = _MECHANICS.get("last")
    if last is not None and last[0] is sg and last[1] == rho:
        return last[2]
    gs = sg.mechanics(rho)
    _MECHANICS["last"] = (sg, rho, gs)
    return gs


_MECHANICS: dict = {}


def permeate_transient(sp, x, gs, velocity_mm_per_s: float, ramp_s: float, *, dt0: float = 10.0,
                       steady_rtol: float = 1e-4, hold_max_s: float = 2e4, current_area=True,
                       progress=None, predictor: bool = True):
    """`cgfem.protocol.permeation.permeate_transient` (same arguments, time stepping and result):
    each backward-Euler step on the column, where the reference accepts the column step as the
    model's solution without an iteration; a step the column does not solve is the model's."""
    from cgfem.solver.newton import newton

    s = _uniform(sp, x, gs) if predictor else None
    if s is None or not s[0].isotropic(s[0].layer_stress(s[1])[1]):
        return _pm.permeate_transient(sp, x, gs, velocity_mm_per_s, ramp_s, dt0=dt0,
                                      steady_rtol=steady_rtol, hold_max_s=hold_max_s,
                                      current_area=current_area, progress=progress,
                                      predictor=predictor)
    col, uz, p = s
    t0 = time.perf_counter()
    dm = sp.model.bc("permeation")
    f0 = dm.stats["factorizations"]
    # the column state (uz, p) and its layer stretches; xm: the model's state when a step was
    # not the column's
    cur = {"uz": uz, "p": p, "lam": col.stretch(uz), "xm": None, "next": None}

    def solve(fraction, dt):
        v = velocity_mm_per_s * fraction
        out = col.step_state(cur["uz"], cur["p"], v, dt, cur["lam"])
        if out is not None and col.isotropic(col.layer_stress(out[0])[1]):
            cur["next"] = (out[0], out[1], None)
            return NewtonResult(True, 0), out[2]
        xm = cur["xm"]
        xc = col.prolong(x, cur["uz"], cur["p"], lateral=0.0) if xm is None else xm
        Jn = np.linalg.det(sp.model.deformation(xc))
        ev = (lambda y: sp.assembler.assemble(
            y, dm, gs, steady=False, velocity=v, Jn=Jn, dt=dt, current_area=current_area))
        xn, res = newton(ev, xc, dm, sp.model, sp.scales(velocity_mm_per_s, dt),
                         sp.newton_opts, allow_stale_start=True)
        if res.converged:
            cur["next"] = (*col.restrict(xn), xn)
        return res, res.iterations

    def accept():
        cur["uz"], cur["p"], xm = cur["next"]
        cur["xm"] = xm
        cur["lam"] = col.stretch(cur["uz"]) if xm is None else col.layer_means(
            np.linalg.det(sp.model.deformation(xm)))

    def pressure():
        return float(cur["p"][-1]) if cur["xm"] is None else _pm.supply_pressure(sp, cur["xm"])

    t, nsteps, nit = _pm.ramp_and_hold(sp, solve, accept, pressure, ramp_s, dt0=dt0,
                                       steady_rtol=steady_rtol, hold_max_s=hold_max_s,
                                       progress=progress)
    stats = _pm.StepStats("permeation_transient", True, nsteps, nit,
                          dm.stats["factorizations"] - f0, time.perf_counter() - t0,
                          dict(time_s=t, route="column"))
    xm = cur["xm"]
    return (xm if xm is not None else col.prolong(x, cur["uz"], cur["p"], lateral=0.0)), stats


# ------------------------------------------------------------------------------ fields of a state
def centroid_fields(sp, x, gs):
    """`cgfem.protocol.specimen.centroid_fields`: from the column's layers on a mapped state."""
    s = _uniform(sp, x, gs)
    if s is not None:
        col, uz, p = s
        stress = col.layer_stress(uz)
        if col.isotropic(stress[1]):
            return col.centroid_fields(x, uz, p, gs, stress)
    from cgfem.protocol.specimen import centroid_fields as reference

    return reference(sp, x, gs)


def platen_stress(sp, x, gs, dm_name="permeation") -> float:
    """`cgfem.protocol.fields.platen_stress`: the column's supply-side total stress on a mapped
    state (the reaction does not depend on the constraint set: no face flux is assembled)."""
    s = _uniform(sp, x, gs)
    if s is not None and s[0].isotropic(s[0].layer_stress(s[1])[1]):
        return s[0].platen_stress(s[1], s[2])
    from cgfem.protocol.fields import platen_stress as reference

    return reference(sp, x, gs, dm_name)


def element_volumes(sp, x, gs) -> np.ndarray:
    """`DiscreteModel.element_volumes(x)`: V0 lam of the element's layer on a mapped state."""
    s = _uniform(sp, x, gs)
    if s is not None:
        return s[0].element_volumes(s[1])
    return sp.model.element_volumes(x)


# ------------------------------------------------------------------------------ postgrowth steps
def transfer(sp, x, gs, dm_from, dm_to, *, name: str, progress=None, assembler=None):
    """`cgfem.protocol.postgrowth_solves.unload` for the transfer to the CC chamber (radius held,
    supply face freed): on the column, the drained state with the supply plane free of load."""
    s = _uniform(sp, x, gs) if dm_to.name == "cc_transfer" and assembler is None else None
    if s is not None:
        col, uz, p = s
        t0 = time.perf_counter()
        force = abs(col.platen_stress(uz, np.zeros_like(uz))) * sp.model.face_area("supply")
        out = col.drained(uz, top=None)
        xn = None if out is None else _mapped(col, x, out[0])
        if xn is not None:
            return xn, dict(name=name, steps=1, newton_iterations=out[1],
                            wall_s=time.perf_counter() - t0, released_force_N=float(force),
                            route="column")
    return _unload(sp, x, gs, dm_from, dm_to, name=name, progress=progress, assembler=assembler)


def compress(sp, x, gs, dm, target_mm: float, *, name: str, progress=None):
    """`cgfem.protocol.postgrowth_solves.compress` (drained confined compression to the flat
    supply height target_mm): on the column."""
    s = _uniform(sp, x, gs) if dm.name == "bioreactor_drained" else None
    if s is not None:
        col, uz, _ = s
        t0 = time.perf_counter()
        out = col.drained(uz, top=target_mm - sp.height0_mm)
        xn = None if out is None else _mapped(col, x, out[0])
        if xn is not None:
            return xn, dict(name=name, steps=1, newton_iterations=out[1],
                            wall_s=time.perf_counter() - t0, route="column")
    return _compress(sp, x, gs, dm, target_mm, name=name, progress=progress)


# ------------------------------------------------------------------------------ growth
_INTENSIVE = ("U", "F0p", "F0c", "Jg_pg", "Jg_col", "stimulated_days")
_MASSES = ("m_gag", "m_col", "m_other")


def _layer_representatives(sp, sg, stimulated):
    """One element per layer when every element of each layer is in its representative's growth
    state (the per-volume masses to 1e-13) and stimulus, else None."""
    layout = sp.model.column_layout()
    if layout is None:
        return None
    geo = _pred._geometry(sp)
    rep = geo.order[geo.starts]
    L = layout.layer
    if not np.array_equal(stimulated, stimulated[rep][L]):
        return None
    for name in _INTENSIVE:
        a = getattr(sg, name)
        if not np.array_equal(a, a[rep][L]):
            return None
    for name in _MASSES:
        c = getattr(sg, name) / sg.V0
        if np.abs(c - c[rep][L]).max() > 1e-13 * max(np.abs(c).max(), 1e-300):
            return None
    return rep, L


def grow(sp, sg, stimulated, gp, params, **kw):
    """`cgfem.growth.state.grow`: solved once per layer and broadcast when every element of a
    layer is in the same growth state and stimulus (the element growth routine is per element,
    so this is the per-element result; masses scale by the layer's growth ratio)."""
    from dataclasses import fields

    from cgfem.growth.state import SpecimenGrowth
    from cgfem.growth.state import grow as reference

    rl = _layer_representatives(sp, sg, stimulated) if _pred.ROUTE else None
    if rl is None:
        return reference(sg, stimulated, gp, params, **kw)
    rep, L = rl
    sub = SpecimenGrowth(**{f.name: getattr(sg, f.name)[rep] for f in fields(SpecimenGrowth)})
    new, report = reference(sub, stimulated[rep], gp, params, **kw)
    out = {}
    for f in fields(SpecimenGrowth):
        a = getattr(new, f.name)
        if f.name in _MASSES:
            old = getattr(sub, f.name)
            ratio = np.divide(a, old, out=np.ones_like(a, dtype=float), where=old != 0)
            out[f.name] = getattr(sg, f.name) * ratio[L]
        elif f.name == "V0":
            out[f.name] = sg.V0
        else:
            out[f.name] = np.ascontiguousarray(a[L])
    return SpecimenGrowth(**out), report
