"""No solver failure where a solution exists (docs/theory.md, "Robust steps").

The shipped shear study (configs/study_power_shear.yaml, seed 1) had three failed cases: case_0069
(day 4) and case_0175 (day 0), whose flux continuation stalled below 0.5 um/s although the
pressure-controlled curve passes it, and case_0064, whose free-swelling release on day 12 stalled
at 70.2 % of the step (a limit point of the dead-load path). They now end done or contact_lost,
and the states the remedies accept are checked against independent solves: the pressure-controlled
problem at the accepted supply pressure, reached by its own continuation; the released state
against the equilibrium, stability and a second path to it.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cgfem.config import load_config_dict
from cgfem.config.keys import set_value
from cgfem.evaluation import evaluate
from cgfem.protocol import permeation as pm
from cgfem.protocol.runner import Sink, run_protocol
from cgfem.solver.newton import ContinuationResult, NewtonOptions, newton
from cgfem.solver.steps import run_step
from support import small_config

ROOT = Path(__file__).resolve().parents[1]
V = 0.5e-3                      # the shipped study's velocity, mm/s


@pytest.fixture(scope="module")
def shear_study():
    from cgfem.study.spec import load_study

    return load_study(ROOT / "configs" / "study_power_shear.yaml")


def _case_config(study, i, **sets):
    d = study.cases[i].cfg.model_dump()
    for key, value in sets.items():
        set_value(d, key.replace("__", "."), value)
    return load_config_dict(d)


class Capture(Sink):
    """Keeps the drained state and the permeation state of one day (in memory)."""

    def __init__(self, day):
        self.day, self.state, self.x = day, None, None

    def day_state(self, ctx, state, warm=None):
        if state.day == self.day:
            self.state = state

    def day_recorded(self, ctx, state, x, cf, stim):
        if state.day == self.day:
            self.x = x.copy()


def _pressure_branch_reference(sp, x_drained, gs, P):
    """The pressure-controlled steady state at supply pressure P, by its own continuation from the
    drained state and a full-Newton polish at 1e-12: independent of the flux-controlled solve."""
    step = replace(pm.pressure_step(sp, gs, V), stepping=sp.step_opts, lam0=0.0, lam1=P)
    x0 = x_drained.copy()
    sp.model.set_pressure(x0, 0.0)
    x, cres = run_step(step, x0)
    assert cres.converged
    tight = NewtonOptions(max_iter=6, rtol=1e-12, atol=1e-14, reuse_factorization=False)
    x, res = newton(step.residual(P), x, step.dm, sp.model, step.scales, tight)
    return x, pm.inflow(sp, x, gs, step.dm)


def _assert_same_state(sp, x, x_ref, rtol):
    u, p = sp.model.split(x)
    u_ref, p_ref = sp.model.split(x_ref)
    assert np.abs(u - u_ref).max() <= rtol * np.abs(u_ref).max()
    assert np.abs(p - p_ref).max() <= rtol * np.abs(p_ref).max()


def test_the_three_failed_cases_end_done_or_contact_lost(shear_study):
    """The growth protocol of each case (12 days, no postgrowth): no `failed`; case_0175 and
    case_0064 have a tensile supply-platen stress on day 0."""
    got = {}
    for i in (69, 175, 64):
        r = evaluate(shear_study.cases[i].cfg, postgrowth=False)
        got[i] = (r.status, r.contact_lost_day)
    assert got[69] == ("done", None)
    assert got[175] == ("contact_lost", 0)
    assert got[64] == ("contact_lost", 0)


@pytest.mark.parametrize("case, day", [(69, 4), (175, 0)])
def test_the_accepted_permeation_state_is_the_pressure_branch_state(shear_study, case, day):
    """The day's steady state equals the pressure-controlled state at its own supply pressure: the
    inflow is the prescribed 0.5 um/s and the fields agree to solver tolerance (every solve
    converges to 1e-8 relative residuals; 1e-6 leaves room for the conditioning)."""
    cfg = _case_config(shear_study, case, protocol__growth__days=day, postgrowth__days=[],
                       protocol__contact_check=False)
    cap = Capture(day)
    out = run_protocol(cfg, cap)
    assert out.status == "done"
    sp = out.ctx.sp
    gs = cap.state.growth.mechanics(out.ctx.rho)
    P = pm.supply_pressure(sp, cap.x)
    _, p = sp.model.split(cap.x)
    assert np.ptp(p[sp.mesh.nodes("supply")]) <= 1e-9 * P      # laterally uniform specimen
    x_ref, q_ref = _pressure_branch_reference(sp, cap.state.x, gs, P)
    assert q_ref == pytest.approx(V, rel=1e-6)
    _assert_same_state(sp, cap.x, x_ref, 1e-6)


def test_a_stalled_flux_continuation_is_finished_on_the_pressure_branch(shear_study, monkeypatch):
    """case_0069 day 4 with the flux continuation forced to stall at once: the target is solved
    on the pressure-controlled branch (regula falsi in the supply pressure, then the flux Newton)
    and the state is the pressure-branch state at the target inflow."""
    import cgfem.solver.steps as steps

    cfg = _case_config(shear_study, 69, protocol__growth__days=4, postgrowth__days=[])
    cap = Capture(4)
    out = run_protocol(cfg, cap)
    sp = out.ctx.sp
    gs = cap.state.growth.mechanics(out.ctx.rho)
    stalled = lambda x, solve_at, opts, **kw: (x, ContinuationResult(False, kw.get("lam0", 0.0), [], None, 0))
    monkeypatch.setattr(steps, "continuation", stalled)
    x, st = pm.permeate_steady(sp, cap.state.x, gs, V)
    assert st.converged and st.extra["via_pressure_control"] and st.extra["branch_route"] == "newton"
    assert abs(st.extra["branch_flux_error_um_per_s"]) <= pm.BRANCH_FLUX_RTOL * V * 1e3
    monkeypatch.undo()
    P = pm.supply_pressure(sp, x)
    assert P == pytest.approx(st.extra["branch_supply_pressure_MPa"], rel=1e-9)
    x_ref, q_ref = _pressure_branch_reference(sp, cap.state.x, gs, P)
    assert q_ref == pytest.approx(V, rel=1e-6)
    _assert_same_state(sp, x, x_ref, 1e-6)
    _assert_same_state(sp, x, cap.x, 1e-6)                   # the state the run accepted


def test_pressure_branch_failure_names_what_was_tried(shear_study, monkeypatch):
    """When neither the flux Newton from the pressure-branch state nor the flux continuation from
    the bracketing state converges, the case is failed with a reason naming both."""
    import cgfem.solver.steps as steps

    cfg = _case_config(shear_study, 69, protocol__growth__days=4, postgrowth__days=[])
    cap = Capture(4)
    out = run_protocol(cfg, cap)
    sp = out.ctx.sp
    gs = cap.state.growth.mechanics(out.ctx.rho)
    monkeypatch.setattr(steps, "continuation",
                        lambda x, solve_at, opts, **kw: (x, ContinuationResult(False, kw.get("lam0", 0.0), [], None, 0)))
    real_run_step = pm.run_step

    def failing_flux_newton(step, x0):
        if step.name == "permeation_steady" and step.stepping is None:
            return x0, ContinuationResult(False, step.lam0, [], None, 0)
        return real_run_step(step, x0)

    monkeypatch.setattr(pm, "run_step", failing_flux_newton)
    with pytest.raises(pm.NumericalError) as info:
        pm.permeate_steady(sp, cap.state.x, gs, V)
    msg = str(info.value)
    assert "although a steady state exists" in msg and "on the pressure-controlled branch" in msg
    assert "the flux-controlled Newton from that state failed" in msg and "a flux continuation from" in msg


# ------------------------------------------------------------------------------------------ release
def _release_reference(sp, res, gs):
    """The release of `res` (a PostgrowthResult) again, by pseudo-time relaxation straight from the
    transferred state (lam = 0): another path to the same end state."""
    from cgfem.solver.relax import relax
    from cgfem.solver.steps import Step

    model = sp.model
    dm_t, dm_f = model.bc("cc_transfer"), model.bc("free_swelling")
    ev = sp.assembler.assemble(res.x_transfer, dm_t, gs, steady=True, with_tangent=False)
    r = np.where(model.released_dofs(dm_t, dm_f), ev.R_full, 0.0)
    asm = sp.free_assembler
    step = Step("release", dm_f, model, lambda lam: (lambda y: asm.assemble(y, dm_f, gs, steady=True,
                                                                             f_ext=(1 - lam) * r)),
                sp.scales(), sp.newton_opts)
    x, rr = relax(step, res.x_transfer, 0.0)
    assert rr.converged
    return x


def _check_released(sp, x, gs):
    """x is an equilibrium of the free-swelling equations (no load left) and a stable one."""
    dm = sp.model.bc("free_swelling")
    ev = sp.free_assembler.assemble(x, dm, gs, steady=True)
    assert ev.ok
    assert np.abs(ev.R).max() <= 1e-10 * sp.scales().force
    K = ev.K.toarray()
    assert np.linalg.eigvalsh(0.5 * (K + K.T))[0] > 0.0


def test_the_release_past_a_limit_point_of_the_dead_load_path(shear_study):
    """case_0064, day 12 (contact check off: this disk loses platen contact on day 0): the
    dead-load release stalls at a limit point; the pseudo-time regularisation reaches a stable
    free-swelling equilibrium, the same as a pseudo-time path straight from the transferred state."""
    cfg = _case_config(shear_study, 64, postgrowth__days=[12], protocol__contact_check=False)
    out = run_protocol(cfg, Sink())
    assert out.status == "done", out.failure
    res = out.ctx.postgrowth[0]
    assert 0.5 < res.stats["release"]["relaxation"]["stalled_at"] < 0.9       # the limit point
    sp = out.ctx.sp
    gs = out.ctx.kept[12].growth.mechanics(out.ctx.rho)
    _check_released(sp, res.x_released, gs)
    x_ref = _release_reference(sp, res, gs)
    _check_released(sp, x_ref, gs)
    u, _ = sp.model.split(res.x_released)
    u_ref, _ = sp.model.split(x_ref)
    assert np.abs(u - u_ref).max() <= 1e-8 * np.abs(u_ref).max()


def _tiny_postgrowth():
    """One growth day on a coarse disk, postgrowth on day 1 (day 0 would be trivial: the day-0 disk
    returns to its stress-free reference when the platen is removed)."""
    return small_config({"protocol": {"growth": {"days": 1}, "permeation": {"velocity_um_per_s": 0.3}},
                         "postgrowth": {"days": [1]},
                         "output": {"vtu": False, "figures": False}}, n_thickness=3, n_radial=2,
                        kind="axisymmetric")


def test_a_stalled_release_is_relaxed_to_the_continuation_result(monkeypatch):
    """With the load continuation of the transfer and the release forced to stall at once, the
    pseudo-time regularisation from the start reaches the states the continuation reaches."""
    import cgfem.protocol.postgrowth_solves as ps

    cfg = _tiny_postgrowth()
    plain = run_protocol(cfg, Sink())
    real = ps.run_step

    def stalled(step, x0):
        if step.name in ("transfer", "release"):
            return x0, ContinuationResult(False, 0.0, [], None, 0)
        return real(step, x0)

    monkeypatch.setattr(ps, "run_step", stalled)
    relaxed = run_protocol(cfg, Sink())
    assert plain.status == relaxed.status == "done"
    a, b = plain.ctx.postgrowth[0], relaxed.ctx.postgrowth[0]
    assert b.stats["release"]["relaxation"]["stalled_at"] == 0.0
    for xa, xb in ((a.x_transfer, b.x_transfer), (a.x_released, b.x_released)):
        ua, _ = plain.ctx.sp.model.split(xa)
        ub, _ = relaxed.ctx.sp.model.split(xb)
        assert np.abs(ua).max() > 1e-3                  # the grown disk moves (mm)
        assert np.abs(ua - ub).max() <= 1e-9 * np.abs(ua).max()
    for k, v in a.release_row.items():
        if k != "wall_s":
            assert b.release_row[k] == pytest.approx(v, rel=1e-8, abs=1e-12), k


def test_a_release_that_no_remedy_solves_is_failed_with_what_was_tried(monkeypatch):
    import cgfem.protocol.postgrowth_solves as ps
    import cgfem.solver.relax as rl

    real = ps.run_step
    monkeypatch.setattr(ps, "run_step", lambda step, x0: (
        (x0, ContinuationResult(False, 0.0, [], None, 0)) if step.name == "release" else real(step, x0)))
    monkeypatch.setattr(rl, "relax", lambda step, x, lam, **kw: (x, rl.RelaxResult(
        False, lam, 200, 0, 1e4, None, "no equilibrium within 200 pseudo-time steps")))
    r = evaluate(_tiny_postgrowth())
    assert r.status == "failed"
    assert r.reason.startswith("day 1, postgrowth: release: release (constraints removed by unloading")
    assert "load cut-back down to" in r.reason and "pseudo-time (viscous) regularisation" in r.reason
    assert "no equilibrium within 200 pseudo-time steps" in r.reason
