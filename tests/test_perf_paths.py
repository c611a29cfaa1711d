"""The fast paths of the 3D solver give the answers of the reference paths they replace.

* `fem.kernels.biphasic_fused` (solid tangent per point, symmetric solid block) equals
  `constitutive.kernels.solid_pk1_tangent` + `fem.kernels.biphasic_elements` (1e-12 relative);
* the lazy tangent of `Assembler.assemble` equals the eager one;
* `fem.sparsity.csr_pattern` equals the sorted-unique pattern of the element blocks, entry by entry;
* the confined-column predictor (`cgfem/protocol/predictor.py`) solves the 3D discrete equations of the
  laterally uniform specimen to round-off, and the steady state, precompression and transient steps
  reached from it equal tight reference solves (full Newton to 1e-12, continuation);
* on a specimen that is not laterally uniform the predictor is only a start: same converged state.
"""

from dataclasses import replace

import numpy as np
import pytest

from cgfem.fem.assembly import GrowthState
from cgfem.protocol import permeation as pm
from cgfem.protocol.predictor import Column
from cgfem.protocol.specimen import build_specimen, day0_growth_state

from support import limited_threads, small_config

V = 5e-4


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with limited_threads(1):
        yield


def _random_state(sp, rng, amp=0.02):
    x = np.zeros(sp.model.ndof)
    u, p = sp.model.split(x)
    u[:] = amp * rng.standard_normal(u.shape) * 0.29
    u[:, 2] += -0.1 * sp.mesh.p[2]
    p[:] = 0.05 * rng.standard_normal(p.shape)
    return x


@pytest.mark.parametrize("steady", [True, False])
def test_fused_kernel_equals_reference_kernels(steady):
    rng = np.random.default_rng(7)
    sp = build_specimen(small_config(n_thickness=3, n_radial=3))
    gs0 = day0_growth_state(sp)
    nel = sp.model.nel
    # element-wise different grown states
    Hp = gs0.Hp / (1.0 + 0.03 * rng.random(nel))[:, None, None]
    Hc = gs0.Hc / (1.0 + 0.01 * rng.random(nel))[:, None, None]
    gs = GrowthState(Hp, Hc, gs0.phi_s_ref * (1.0 + 0.05 * rng.random(nel)))
    dm = sp.model.dofmap("fd", p_fixed="drain", supply_uz=False)
    asm = sp.assembler
    for trial in range(3):
        x = _random_state(sp, rng)
        Jn = np.linalg.det(sp.model.deformation(x)) * 1.01
        kw = dict(steady=steady, velocity=V, Jn=Jn, dt=7.0, current_area=True)
        out = {}
        for fused in (False, True):
            asm.fused, asm.lazy_tangent = fused, False
            try:
                ev = asm.assemble(x, dm, gs, **kw)
                evr = asm.assemble(x, dm, gs, with_tangent=False, **kw)
            finally:
                asm.fused, asm.lazy_tangent = type(asm).fused, type(asm).lazy_tangent
            assert ev.ok
            out[fused] = (ev.K.toarray(), ev.R_full, evr.R_full)
        K0, R0, r0 = out[False]
        K1, R1, r1 = out[True]
        assert np.abs(K1 - K0).max() <= 1e-12 * np.abs(K0).max()
        assert np.abs(R1 - R0).max() <= 1e-12 * np.abs(R0).max()
        assert np.abs(r1 - R0).max() <= 1e-12 * np.abs(R0).max()
        assert np.abs(r0 - R0).max() == 0.0


def test_lazy_tangent_equals_eager_tangent():
    rng = np.random.default_rng(3)
    sp = build_specimen(small_config(n_thickness=3, n_radial=2))
    gs = day0_growth_state(sp)
    dm = sp.model.dofmap("permeation", p_fixed="drain")
    x = _random_state(sp, rng)
    asm = sp.assembler
    lazy = asm.assemble(x, dm, gs, steady=True, velocity=V)
    x_before = x.copy()
    x[:] = 0.0                                     # the lazy tangent keeps its own copy of x
    asm.lazy_tangent = False
    try:
        eager = asm.assemble(x_before, dm, gs, steady=True, velocity=V)
    finally:
        asm.lazy_tangent = type(asm).lazy_tangent
    assert np.array_equal(lazy.R, eager.R)
    assert np.array_equal(lazy.K.toarray(), eager.K.toarray())


def _unique_pattern(m, constrained):
    gidx = np.full(m.ndof, -1, dtype=np.int64)
    free = np.flatnonzero(~constrained)
    gidx[free] = np.arange(free.size)
    nfree = free.size
    keys, shapes = [], []
    for edofs in (m.edofs, m.fdofs):
        r = gidx[edofs]
        R = np.broadcast_to(r[:, :, None], (r.shape[0], r.shape[1], r.shape[1]))
        C = np.broadcast_to(r[:, None, :], R.shape)
        keys.append(np.where((R >= 0) & (C >= 0), R * nfree + C, -1).ravel())
        shapes.append(R.shape)
    keys = np.concatenate(keys)
    valid = keys >= 0
    uniq, inv = np.unique(keys[valid], return_inverse=True)
    pos = np.full(keys.size, -1, dtype=np.int64)
    pos[valid] = inv
    n_e = int(np.prod(shapes[0]))
    indptr = np.zeros(nfree + 1, dtype=np.int32)
    np.cumsum(np.bincount(uniq // nfree, minlength=nfree), out=indptr[1:])
    return indptr, (uniq % nfree).astype(np.int32), pos[:n_e].reshape(shapes[0]), pos[n_e:].reshape(shapes[1])


@pytest.mark.parametrize("constraints", [dict(p_fixed="drain"), dict(p_fixed="all"),
                                         dict(p_fixed="none", supply_uz=False, rim_radial=False,
                                              drain_uz=False, pin_axial_node=0)])
def test_sparse_pattern_equals_unique_pairs(constraints):
    sp = build_specimen(small_config(n_thickness=3, n_radial=4))
    dm = sp.model.dofmap("t", **constraints)
    ref = _unique_pattern(sp.model, dm.constrained)
    for a, b in zip(ref, (dm.indptr, dm.indices, dm.pos_e, dm.pos_f)):
        assert a.dtype == b.dtype and np.array_equal(a, b)


# ------------------------------------------------------------------------------ predictor
def _tight(sp):
    return replace(sp.newton_opts, rtol=1e-12, reuse_factorization=False)


def _precompressed(nt=6, nr=3, **over):
    sp = build_specimen(small_config(over, n_thickness=nt, n_radial=nr))
    gs = day0_growth_state(sp)
    x, st = pm.drained_equilibrium(sp, np.zeros(sp.model.ndof), gs, platen_from=0.29,
                                   platen_to=0.25, name="pre")
    return sp, gs, x, st


def test_one_step_precompression_equals_stepped_reference():
    sp, gs, x, st = _precompressed()
    assert st.steps == 1 and st.factorizations == 0
    sp.newton_opts = _tight(sp)
    xr, str_ = pm.drained_equilibrium(sp, np.zeros(sp.model.ndof), gs, platen_from=0.29,
                                      platen_to=0.25, name="pre", first_fraction=None)
    assert str_.steps > 1
    assert np.abs(x - xr).max() <= 1e-13


def test_column_predictor_solves_the_3d_equations_of_the_confined_disk():
    sp, gs, x0, _ = _precompressed()
    col = Column(sp, gs)
    assert col.exact
    xp = col.steady(x0, V)
    dm = sp.model.dofmap("permeation", p_fixed="drain")
    ev = sp.assembler.assemble(xp, dm, gs, steady=True, velocity=V)
    sc = sp.scales(V)
    is_p = dm.free % 4 == 3
    assert np.abs(ev.R[~is_p]).max() < 1e-12 * sc.force
    assert np.abs(ev.R[is_p]).max() < 1e-12 * sc.flow


def test_steady_from_predictor_equals_tight_continuation():
    sp, gs, x0, _ = _precompressed()
    x_new, st = pm.permeate_steady(sp, x0, gs, V)
    assert st.extra.get("predictor") == "column" and st.factorizations == 0
    sp.newton_opts = _tight(sp)
    x_ref, st_ref = pm.permeate_steady(sp, x0, gs, V, predictor=False)
    assert st_ref.steps > 1
    p_new, p_ref = pm.supply_pressure(sp, x_new), pm.supply_pressure(sp, x_ref)
    assert abs(p_new - p_ref) <= 1e-10 * p_ref
    assert np.abs(x_new - x_ref).max() <= 1e-10 * np.abs(x_ref).max()


def test_predictor_on_a_nonuniform_specimen_is_only_a_start():
    """Growth that differs inside a layer: the column uses layer means, Newton finishes the job and
    reaches the state of the flux continuation."""
    sp, gs, x0, _ = _precompressed()
    rng = np.random.default_rng(5)
    nel = sp.model.nel
    gs = GrowthState(gs.Hp / (1 + 0.01 * rng.random(nel))[:, None, None], gs.Hc,
                     gs.phi_s_ref * (1 + 0.01 * rng.random(nel)))
    x0, _ = pm.drained_equilibrium(sp, x0, gs, platen_from=0.25, platen_to=0.25, name="eq")
    assert not Column(sp, gs).exact
    v = 0.6 * V
    x_new, st = pm.permeate_steady(sp, x0, gs, v)
    assert st.extra.get("predictor") == "column" and st.newton_iterations > 0
    sp.newton_opts = _tight(sp)
    x_ref, _ = pm.permeate_steady(sp, x0, gs, v, predictor=False)
    p_ref = pm.supply_pressure(sp, x_ref)
    assert abs(pm.supply_pressure(sp, x_new) - p_ref) <= 1e-8 * p_ref


def test_transient_step_from_predictor_equals_tight_newton_step():
    sp, gs, x0, _ = _precompressed()
    col = Column(sp, gs)
    dm = sp.model.dofmap("permeation", p_fixed="drain")
    Jn = np.linalg.det(sp.model.deformation(x0))
    dt, v = 25.0, 0.3 * V
    xp = col.step(x0, v, dt, col.layer_means(Jn))
    ev = lambda y: sp.assembler.assemble(y, dm, gs, steady=False, velocity=v, Jn=Jn, dt=dt)
    x_ref, res = pm.newton(ev, x0, dm, sp.model, sp.scales(V, dt), _tight(sp))
    assert res.converged and res.iterations > 1
    assert np.abs(xp - x_ref).max() <= 1e-10 * np.abs(x_ref).max()
    x_acc, res_acc = pm.newton(ev, xp, dm, sp.model, sp.scales(V, dt),
                               replace(sp.newton_opts, accept_converged_start=True))
    assert res_acc.converged and res_acc.iterations == 0 and x_acc is xp
