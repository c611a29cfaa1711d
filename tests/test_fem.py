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


# ------------------------------------------------------------------------------ element kernels
def _element_case(kind, steady, seed=11):
    """A specimen of either discretisation with a random grown state, F, P, A, p, k, dk/dJ, J_n."""
    from cgfem.constitutive import kernels as ck

    rng = np.random.default_rng(seed)
    sp = build_specimen(small_config(kind=kind, n_thickness=3, n_radial=3))
    m, prm = sp.model, sp.params
    gs0 = day0_growth_state(sp)
    nel = m.nel
    gs = GrowthState(gs0.Hp / (1.0 + 0.03 * rng.random(nel))[:, None, None],
                     gs0.Hc / (1.0 + 0.01 * rng.random(nel))[:, None, None],
                     gs0.phi_s_ref * (1.0 + 0.05 * rng.random(nel)))
    x = _random_state(sp, rng)
    u, p = m.split(x)
    if kind == "axisymmetric":
        u[:, 0] *= m.mesh.p[0] / m.mesh.p[0].max()          # u_r = 0 on the axis
        u[:, 1] = 0.0
    F = np.empty(m._F.shape)
    J = m.compute_F(u, F)
    P, A = np.empty(m._P.shape), np.empty(m._A.shape)
    status = np.zeros(J.shape, dtype=np.int8)
    ck.solid_pk1_tangent(F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu, prm.fib_dir, prm.fib_mod,
                         P, A, status)
    assert not status.any()
    k = prm.k0_mm2_per_MPa_s * (0.5 + rng.random(J.shape))
    dk = prm.k0_mm2_per_MPa_s * rng.standard_normal(J.shape)
    Jn = J * (1.0 + 0.01 * rng.standard_normal(J.shape))
    c_mass, s = (0.0, 1.0) if steady else (1.0, 7.0)
    return sp, gs, F, P, A, np.array(p), k, dk, Jn, c_mass, s


def _reference_element_matrices(m, F, P, A, p, k, dk, Jn, c_mass, s):
    """(Ke, Re, u rows, p rows) of the weak form (tests/reference/kernels_np.py) in the element dof
    order of the model, node rotations applied (3D)."""
    import reference.kernels_np as ref

    b = m.bases
    nen = b.Nq.shape[1]
    if m.kind == "axisymmetric":
        B, nc = ref.virtual_gradients_axi_np(b.dN, b.Nq, m.Rq), 2
    else:
        B, nc = ref.virtual_gradients_3d_np(b.dN), 3
    ndn = nc + 1
    ur = (ndn * np.arange(nen)[:, None] + np.arange(nc)[None, :]).ravel()
    pr = ndn * np.arange(nen) + nc
    Ru, Rp, Kuu, Kup, Kpu, Kpp = ref.up_element_np(B, b.dN, b.Nq, b.dV, F, P, A, p[m.tE], k, dk, Jn,
                                                   c_mass, s)
    nel, nd = m.nel, ndn * nen
    Ke, Re = np.zeros((nel, nd, nd)), np.zeros((nel, nd))
    Re[:, ur], Re[:, pr] = Ru, Rp
    for rows, cols, blk in ((ur, ur, Kuu), (ur, pr, Kup), (pr, ur, Kpu), (pr, pr, Kpp)):
        Ke[:, rows[:, None], cols[None, :]] = blk
    if m.kind != "axisymmetric":                 # local (rotated) displacement components
        T = np.zeros((nel, nd, nd))
        T[:, pr, pr] = 1.0
        for a in range(nen):
            T[:, 4 * a:4 * a + 3, 4 * a:4 * a + 3] = m.Qel[:, a]
        Ke = np.einsum("eji,ejk,ekl->eil", T, Ke, T)
        Re = np.einsum("eji,ej->ei", T, Re)
    return Ke, Re, ur, pr


@pytest.mark.parametrize("kind", ["quarter_disk", "axisymmetric"])
@pytest.mark.parametrize("steady", [True, False])
@pytest.mark.parametrize("fused", [True, False])
def test_element_kernels_equal_the_weak_form(kind, steady, fused):
    """Element residuals and tangents of both discretisations, with the solid stress read from the
    constitutive kernels or evaluated inside (fused), equal the weak form evaluated literally with
    dense virtual gradients and complex-step derivatives, block by block to 1e-12 of the block;
    the residual-only call gives the same residual and leaves the tangent array alone."""
    sp, gs, F, P, A, p, k, dk, Jn, c_mass, s = _element_case(kind, steady)
    m = sp.model
    status = np.zeros(Jn.shape, dtype=np.int8)
    out = {}
    for with_tangent in (True, False):
        m._Ke[...] = np.nan
        m.element_matrices(F, P, A, p, k, dk, Jn, c_mass, s, with_tangent, fused=fused, gs=gs,
                           params=sp.params, status=status)
        out[with_tangent] = (m._Ke.copy(), m._Re.copy())
    Ke, Re = out[True]
    Ke_ref, Re_ref, ur, pr = _reference_element_matrices(m, F, P, A, p, k, dk, Jn, c_mass, s)
    for rows in (ur, pr):
        err = np.abs(Re[:, rows] - Re_ref[:, rows]).max() / np.abs(Re_ref[:, rows]).max()
        assert err < 1e-12, err
        for cols in (ur, pr):
            blk = (slice(None), rows[:, None], cols[None, :])
            scale = np.abs(Ke_ref[blk]).max()
            assert scale > 0.0
            err = np.abs(Ke[blk] - Ke_ref[blk]).max() / scale
            assert err < 1e-12, (rows.size, cols.size, err)
    assert np.array_equal(out[False][1], Re)
    assert np.isnan(out[False][0]).all()           # residual only: the tangent is not touched


@pytest.mark.parametrize("kind", ["quarter_disk", "axisymmetric"])
@pytest.mark.parametrize("current_area", [True, False])
def test_supply_inflow_is_velocity_times_face_area(kind, current_area):
    """The supply-face residuals add up to s v times the deformed (or reference) face area: the
    area of the deformed quadrilaterals (shoelace formula, exact for in-plane bilinear motion) in
    3D, of the annuli pi (r_1^2 - r_0^2) between the deformed edge radii in the meridian plane."""
    rng = np.random.default_rng(4)
    sp = build_specimen(small_config(kind=kind, n_thickness=3, n_radial=3))
    m = sp.model
    x = _random_state(sp, rng)
    u, _ = m.split(x)
    X = m.mesh.p
    if kind == "axisymmetric":
        u[:, 0] *= X[0] / X[0].max()
        r = X[0][m.fquads] + u[m.fquads, 0]
        area = np.pi * np.abs(r[:, 1] ** 2 - r[:, 0] ** 2) if current_area else m.fdA.sum(axis=1)
    else:
        x_ = X[0][m.fquads] + (u[m.fquads, 0] if current_area else 0.0)
        y_ = X[1][m.fquads] + (u[m.fquads, 1] if current_area else 0.0)
        area = 0.5 * np.abs(np.sum(x_ * np.roll(y_, -1, axis=1) - np.roll(x_, -1, axis=1) * y_, axis=1))
    sv = 7.0 * 5e-4
    m.face_matrices(u, sv, current_area)
    nd = m._Rf.shape[1] // m.fquads.shape[1]
    inflow = m._Rf[:, nd - 1::nd].sum(axis=1)
    assert np.abs(inflow - sv * area).max() <= 1e-13 * sv * area.max()
    assert np.abs(np.delete(m._Rf, np.s_[nd - 1::nd], axis=1)).max() == 0.0
