"""Mesh, dof constraints and the consistent tangent of the u-p element kernels."""

import numpy as np
import pytest

from cgfem.fem.assembly import GrowthState
from cgfem.mesh import quarter_disk, scaled_jacobian, split_radial
from cgfem.protocol.specimen import build_specimen, day0_growth_state

from support import small_config


def test_paper_mesh_counts_quality_and_faces():
    m = quarter_disk(1.6, 0.29, 12, 26)
    n, k = split_radial(26)
    assert (n, k) == (21, 5)
    assert m.nel == 12 * (n * n + 2 * n * k) == 7812
    sj = scaled_jacobian(m)
    assert sj.min() > 0.85
    # volume of the chorded quarter cylinder: below pi R^2 H / 4 by less than 0.05 %
    from skfem import Basis, ElementHex1
    vol = Basis(m.to_skfem(), ElementHex1(), intorder=3).dx.sum()
    exact = np.pi * 1.6 ** 2 * 0.29 / 4
    assert 0 < exact - vol < 5e-4 * exact
    r = m.radial_distance()
    assert np.allclose(r[m.nodes("outer")], 1.6)
    assert np.allclose(m.p[2, m.nodes("supply")], 0.29) and np.allclose(m.p[2, m.nodes("drain")], 0)
    assert np.bincount(m.layer).tolist() == [651] * 12
    assert m.face_quads("supply").shape == (651, 4)


def _random_state(sp, rng, amp=0.02):
    x = np.zeros(sp.model.ndof)
    u, p = sp.model.split(x)
    X = sp.mesh.p
    u[:] = amp * rng.standard_normal(u.shape) * 0.29
    u[:, 2] += -0.1 * X[2]          # overall compression so fibres switch on and off
    p[:] = 0.05 * rng.standard_normal(p.shape)
    return x


@pytest.mark.parametrize("steady", [True, False])
def test_tangent_matches_central_differences(steady):
    rng = np.random.default_rng(1)
    sp = build_specimen(small_config(n_thickness=3, n_radial=2))
    gs = day0_growth_state(sp)
    # a grown, residually stressed element state: distinct constituent maps and solid content
    gs = GrowthState(gs.Hp / 1.02, gs.Hc / 1.005, gs.phi_s_ref * 1.05)
    dm = sp.model.dofmap("fd", p_fixed="drain", supply_uz=False)
    x = _random_state(sp, rng)
    Jn = np.linalg.det(sp.model.deformation(x)) * 1.01
    kw = dict(steady=steady, velocity=5e-4, Jn=Jn, dt=7.0, current_area=True)
    ev = sp.assembler.assemble(x, dm, gs, **kw)
    assert ev.ok
    K = ev.K.toarray()
    h = 1e-7
    Kfd = np.empty_like(K)
    for j, d in enumerate(dm.free):
        e = np.zeros(sp.model.ndof)
        e[d] = h
        e = sp.model.local_to_global(e)
        Rp = sp.assembler.assemble(x + e, dm, gs, with_tangent=False, **kw).R
        Rm = sp.assembler.assemble(x - e, dm, gs, with_tangent=False, **kw).R
        Kfd[:, j] = (Rp - Rm) / (2 * h)
    err = np.abs(K - Kfd).max() / np.abs(K).max()
    assert err < 1e-6, err


def test_rim_nodes_constrained_radially_only():
    sp = build_specimen(small_config())
    m = sp.model
    mask = m.constraint_mask(p_fixed="drain")
    rim = sp.mesh.nodes("outer")
    interior_rim = [n for n in rim if n not in set(sp.mesh.nodes("sym_x")) | set(sp.mesh.nodes("sym_y"))
                    and n not in set(sp.mesh.nodes("supply")) | set(sp.mesh.nodes("drain"))]
    assert mask[m.dof(interior_rim, 0)].all()          # u_r = 0
    assert not mask[m.dof(interior_rim, 1)].any()      # u_t free
    assert not mask[m.dof(interior_rim, 2)].any()      # u_z free
    # a tangential unit displacement of a rim node rotates into the global x-y plane
    n = interior_rim[0]
    d = np.zeros(m.ndof)
    d[4 * n + 1] = 1.0
    g = m.local_to_global(d).reshape(-1, 4)[n, :3]
    er = sp.mesh.p[:2, n] / np.hypot(*sp.mesh.p[:2, n])
    assert abs(g[:2] @ er) < 1e-14 and abs(np.linalg.norm(g) - 1) < 1e-14


def test_steady_state_found_through_pressure_control_when_flux_continuation_stalls(monkeypatch):
    """If flux continuation gives up although a steady state exists, the pressure-controlled
    continuation reaches the target flux and Newton finishes there: same state as the direct path."""
    import cgfem.protocol.permeation as pm
    import cgfem.solver.steps as steps
    from cgfem.solver.newton import ContinuationResult

    sp = build_specimen(small_config(n_thickness=3, n_radial=2))
    gs = day0_growth_state(sp)
    x0, _ = pm.drained_equilibrium(sp, np.zeros(sp.model.ndof), gs, platen_from=0.29,
                                   platen_to=0.25, name="pre")
    x_direct, _ = pm.permeate_steady(sp, x0, gs, 2e-4)
    stalled = lambda x, solve_at, opts, **kw: (x, ContinuationResult(False, 0.0, [], None, 0))
    monkeypatch.setattr(steps, "continuation", stalled)        # the flux continuation stalls
    x_fallback, st = pm.permeate_steady(sp, x0, gs, 2e-4)
    assert st.converged and st.extra.get("via_pressure_control")
    assert np.abs(x_fallback - x_direct).max() < 1e-7 * np.abs(x_direct).max()
