"""Unit / physics tests of the growth layer (docs/verification_growth.md): the element growth routine
(EGR, paper Eqs. 13-18), the two equivalent bookkeepings of the constituent maps, the mass and
porosity bookkeeping (Table 1 rates, Table 2 densities) and the on/off triggers (Sec. 2.5).

Expected values are computed here from the config (rates, densities, volume fractions) or from the
independent reference material in tests/reference/material_1d.py; no paper result is hard-coded.
Units: mm, MPa, mg; rates in %/day.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

from cgfem.constitutive import kernels as ck
from cgfem.constitutive.params import material_params_from_config
from cgfem.constitutive.prestretch import collagen_prestretch
from cgfem.errors import NumericalError
from cgfem.growth.element_growth import STATUS_NO_CONVERGENCE, constituent_maps, grow_elements
from cgfem.growth.params import growth_params_from_config
from cgfem.growth.state import SpecimenGrowth, grow, growth_increments
from cgfem.growth.triggers import stimulated_mask, trigger_threshold, trigger_value
from cgfem.protocol.specimen import CentroidFields
from reference.material_1d import Material1D
from support import small_config

TOL = 1e-12      # local Newton tolerance on max |T^s| (MPa), the value `grow` uses
SHEAR = {"pg": 3.35, "col": 0.59}   # Table 1, shear (Tresca) trigger, stimulated; used as config input


# ----------------------------------------------------------------------------------------- helpers
@pytest.fixture(scope="module")
def cfg():
    return small_config()


@pytest.fixture(scope="module")
def prm(cfg):
    return material_params_from_config(cfg)


@pytest.fixture(scope="module")
def F0c(prm):
    return collagen_prestretch(prm)


def rates(cfg, state):
    r = getattr(cfg.protocol.growth.rates_percent_per_day, state)
    return r.pg, r.col


def egr(prm, U, F0p, F0c, gp, gc, max_iter=50):
    """One call of the numba EGR kernel on (n,3,3) arrays with linear growth stretches gp, gc."""
    n = U.shape[0]
    dF, Un, F0pn, F0cn = (np.empty((n, 3, 3)) for _ in range(4))
    its = np.zeros(n, dtype=np.int32)
    st = np.zeros(n, dtype=np.int8)
    grow_elements(np.ascontiguousarray(U), np.ascontiguousarray(F0p), np.ascontiguousarray(F0c),
                  np.broadcast_to(np.asarray(gp, float), (n,)).copy(),
                  np.broadcast_to(np.asarray(gc, float), (n,)).copy(),
                  *prm.solid_args, TOL, max_iter, dF, Un, F0pn, F0cn, its, st)
    return dF, Un, F0pn, F0cn, its, st


def solid_stress(prm, F, Hp, Hc):
    """Solid-matrix Cauchy stress (n,3,3) at per-element F (n,3,3) with constituent maps Hp, Hc."""
    n = F.shape[0]
    T = np.empty((n, 1, 3, 3))
    st = np.zeros((n, 1), dtype=np.int8)
    ck.solid_cauchy(np.ascontiguousarray(F[:, None]), np.ascontiguousarray(Hp),
                    np.ascontiguousarray(Hc), *prm.solid_args, T, st)
    assert not st.any()
    return T[:, 0]


def one(a):
    return np.asarray(a, float)[None].copy()


def day0_growth(cfg, F0c, n=1, V0=1e-3):
    return SpecimenGrowth.day0(growth_params_from_config(cfg), np.full(n, V0), F0c)


# ======================================================================================= 1. the EGR
def test_reference_material_matches_config(cfg, F0c):
    """The independent reference (Material1D defaults) describes the configured material, so it may
    serve as an oracle below; and it finds the same day-0 COL prestretch."""
    m, c = Material1D(), cfg.material
    assert (m.alpha1, m.alpha2, m.mu) == (c.pg.alpha1_MPa, c.pg.alpha2, c.col.mu_MPa)
    assert (m.gamma1, m.gamma2, m.gamma3, m.delta) == (c.col.gamma1_MPa, c.col.gamma2_MPa,
                                                       c.col.gamma3_MPa, c.col.delta_MPa)
    assert m.phi_s0 == pytest.approx(1.0 - cfg.specimen.composition.water.volume_fraction, abs=1e-15)
    np.testing.assert_allclose(np.diag(F0c), m.prestretch(), rtol=0, atol=1e-11)
    np.testing.assert_allclose(F0c - np.diag(np.diag(F0c)), 0.0, atol=1e-14)


def _reference_stress_free(g_p, g_c):
    """Diagonal stress-free stretch diag(f_r, f_r, f_z) of a grown free element with the
    reference material: T^s(f H^p, f H^c) = 0 with H^p = I/g_p, H^c = F0c/g_c (2 unknowns)."""
    m = Material1D()
    Hp, Hc = (1 / g_p,) * 3, tuple(c / g_c for c in m.prestretch())

    def res(x):
        t = m.stress_diag(x[1], Hp, Hc, lam_r=x[0])
        return [t[0], t[2]]

    # full_output: fsolve reports (and warns about) "no further improvement" at machine precision;
    # judge by the residual instead
    x = fsolve(res, [1.0, 1.0], xtol=1e-14, full_output=True)[0]
    assert max(abs(r) for r in res(x)) < 1e-12
    return x


@pytest.mark.parametrize("state", ["unstimulated", "stimulated", "shear"])
def test_free_element_is_stress_free_after_one_increment(cfg, prm, F0c, state):
    """Eqs. 13-14: after one daily increment the solid stress at the new stress-free
    configuration (F = U_new, H^alpha = U_new^-1 F0^alpha_new) vanishes."""
    cp, cc = (SHEAR["pg"], SHEAR["col"]) if state == "shear" else rates(cfg, state)
    # Eq. 18, dt = 1 day: J_g = 1 + c/100, linear stretch g = J_g^(1/3)
    # (e.g. PG stimulated: J_g = 1 + 4.02/100 = 1.0402, g = 1.0402^(1/3) = 1.013230...)
    gp, gc = (1 + cp / 100) ** (1 / 3), (1 + cc / 100) ** (1 / 3)
    U0, F0p0, F0c0 = one(np.eye(3)), one(np.eye(3)), one(F0c)
    # the day-0 element is stress free (T^p(I) + T^c(F0c) = 0) ...
    assert np.abs(solid_stress(prm, U0, F0p0, F0c0)).max() < 1e-12
    dF, U, F0p, F0c1, its, st = egr(prm, U0, F0p0, F0c0, gp, gc)
    assert st[0] == 0 and its[0] >= 1
    Hp, Hc = constituent_maps(U, F0p, F0c1)
    # ... and the grown one is, at U_new (to 1e-10 MPa, 1e-12 is the local Newton tolerance)
    assert np.abs(solid_stress(prm, U, Hp, Hc)).max() < 1e-10
    # not trivially: the grown constituents at the OLD configuration are far from stress free
    # (PG swells by 1/g_p^3 in volume -> |dT^p| ~ alpha1 alpha2 (J_gp - 1) ~ 1e-3 MPa or more)
    assert np.abs(solid_stress(prm, U0, Hp, Hc)).max() > 1e-3
    # dF symmetric (the 6-unknown formulation) and, for the day-0 transversely isotropic state,
    # diagonal with dF_11 = dF_22
    assert np.allclose(dF[0], dF[0].T, atol=0)
    np.testing.assert_allclose(dF[0] - np.diag(np.diag(dF[0])), 0.0, atol=1e-14)
    assert dF[0, 0, 0] == pytest.approx(dF[0, 1, 1], rel=1e-13)
    # the independent reference finds the same stress-free stretch of the grown element
    fr, fz = _reference_stress_free(gp, gc)
    np.testing.assert_allclose(np.diag(U[0]), [fr, fr, fz], rtol=0, atol=1e-10)
    # Eq. 17: F0^alpha_new = dF dFg^alpha^-1 F0^alpha
    np.testing.assert_allclose(F0p[0], dF[0] / gp, atol=1e-15)
    np.testing.assert_allclose(F0c1[0], dF[0] @ F0c / gc, atol=1e-15)


def test_zero_rates_give_identity_increment(cfg, prm, F0c):
    """dF = I for zero growth (g = 1), both from day 0 and from an already grown state."""
    dF, U, F0p, F0c1, its, st = egr(prm, one(np.eye(3)), one(np.eye(3)), one(F0c), 1.0, 1.0)
    assert st[0] == 0 and its[0] == 0          # the day-0 state already satisfies the tolerance
    np.testing.assert_array_equal(dF[0], np.eye(3))
    np.testing.assert_array_equal(U[0], np.eye(3))
    np.testing.assert_array_equal(F0c1[0], F0c)
    # after one real increment, a zero-rate increment changes nothing (to the Newton tolerance)
    g = (1 + rates(cfg, "stimulated")[0] / 100) ** (1 / 3)
    _, U1, P1, C1, _, _ = egr(prm, one(np.eye(3)), one(np.eye(3)), one(F0c), g, 1.0)
    dF, U2, P2, C2, its, st = egr(prm, U1, P1, C1, 1.0, 1.0)
    assert st[0] == 0
    np.testing.assert_allclose(dF[0], np.eye(3), rtol=0, atol=1e-12)
    np.testing.assert_allclose(U2, U1, rtol=0, atol=1e-12)


@pytest.mark.parametrize("cp,cc", [(4.02, 0.53), (2.68, 0.43), (3.35, 0.59), (0.5, 3.0), (-1.0, 2.0)])
def test_volume_increment_lies_between_constituent_increments(prm, F0c, cp, cc):
    """det dF lies strictly between the COL and PG volumetric growth increments J_g = 1 + c/100.
    (Each constituent alone would be stress free after a change of volume J_g^alpha; the mixture
    balances the PG swelling against the COL tension.) Includes COL-dominated and PG-resorbing cases."""
    Jp, Jc = 1 + cp / 100, 1 + cc / 100
    dF, *_ , st = egr(prm, one(np.eye(3)), one(np.eye(3)), one(F0c), Jp ** (1 / 3), Jc ** (1 / 3))
    assert st[0] == 0
    J = np.linalg.det(dF[0])
    assert min(Jp, Jc) < J < max(Jp, Jc)


def _daily_g(cfg, pattern):
    """Linear growth stretches per day for a stimulated (1) / unstimulated (0) pattern."""
    sp, sc = rates(cfg, "stimulated")
    up, uc = rates(cfg, "unstimulated")
    gp = np.array([(1 + (sp if s else up) / 100) ** (1 / 3) for s in pattern])
    gc = np.array([(1 + (sc if s else uc) / 100) ** (1 / 3) for s in pattern])
    return gp, gc


PATTERN = [1, 1, 0, 1, 0, 0, 1, 1, 1, 0, 1, 0]   # 12 days, mixed stimulation


def test_twelve_increments_equal_one_compounded_increment(cfg, prm, F0c):
    """Isotropic growth is path independent: 12 daily increments give the U of one solve with the
    compounded growth tensors g = prod_d g_d (day-0 state: all tensors diagonal and commuting)."""
    gp, gc = _daily_g(cfg, PATTERN)
    U, P, C = one(np.eye(3)), one(np.eye(3)), one(F0c)
    for d in range(12):
        dF, U, P, C, its, st = egr(prm, U, P, C, gp[d], gc[d])
        assert st[0] == 0
    dF1, U1, P1, C1, its, st = egr(prm, one(np.eye(3)), one(np.eye(3)), one(F0c),
                                   np.prod(gp), np.prod(gc))
    assert st[0] == 0
    np.testing.assert_allclose(U, U1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(P, P1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(C, C1, rtol=0, atol=1e-12)
    # a real change: 12 days grow the element by several percent in volume
    assert np.linalg.det(U1[0]) > 1.05


def test_path_independence_up_to_rotation_for_a_general_state(cfg, prm, F0c):
    """From a non-symmetric (sheared) stress-free history the 12-step U is the one-step symmetric U
    times a rotation: the products of symmetric dF's need not commute. Then U^T U and the maps H
    agree, and U_12 is stress free with the compounded H."""
    A = np.array([[1.02, 0.03, -0.01], [0.0, 0.99, 0.02], [0.01, -0.02, 1.01]])
    # a state that is stress free by construction: U = I and F0^alpha = V A H0^alpha with the
    # symmetric V solving T(V A, V A F0c) = 0
    dF, U0, P0, C0, _, st = egr(prm, one(np.eye(3)), one(A), one(A @ F0c), 1.0, 1.0)
    assert st[0] == 0
    gp, gc = _daily_g(cfg, PATTERN)
    U, P, C = U0, P0, C0
    for d in range(12):
        _, U, P, C, _, st = egr(prm, U, P, C, gp[d], gc[d])
        assert st[0] == 0
    _, U1, P1, C1, _, st = egr(prm, U0, P0, C0, np.prod(gp), np.prod(gc))
    assert st[0] == 0
    np.testing.assert_allclose(U[0].T @ U[0], U1[0].T @ U1[0], rtol=0, atol=1e-12)
    Hp, Hc = constituent_maps(U, P, C)
    Hp1, Hc1 = constituent_maps(U1, P1, C1)
    np.testing.assert_allclose(Hp, Hp1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Hc, Hc1, rtol=0, atol=1e-12)
    assert np.abs(solid_stress(prm, U, Hp, Hc)).max() < 1e-10
    R = U[0] @ np.linalg.inv(U1[0])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


def test_local_nonconvergence_is_reported_per_element(cfg, prm, F0c):
    """Part 2: per-element failures come back as status values; `grow` raises, never silently."""
    n = 3
    U, P, C = (np.tile(a, (n, 1, 1)) for a in (np.eye(3), np.eye(3), F0c))
    gp = np.array([1.0, 1.01, 1.0])             # only element 1 has something to solve
    dF, *_, its, st = egr(prm, U, P, C, gp, np.ones(n), max_iter=0)
    assert st.tolist() == [0, STATUS_NO_CONVERGENCE, 0]
    sg = day0_growth(cfg, F0c, n)
    with pytest.raises(NumericalError, match="element growth routine"):
        grow(sg, np.array([False, True, False]), growth_params_from_config(cfg), prm, max_iter=0)


def test_growth_increment_taylor_vs_exp(cfg, prm, F0c):
    """Eq. 18 (`taylor`, 1 + c dt) vs `exp` (exp(c dt)) volumetric increments, in
    growth_increments and in the masses `grow` produces."""
    c = np.array([4.02, 0.53, -2.0])
    np.testing.assert_allclose(growth_increments(c, 1.0, "taylor"), 1 + c / 100, rtol=1e-15)
    np.testing.assert_allclose(growth_increments(c, 1.0, "exp"), np.exp(c / 100), rtol=1e-15)
    np.testing.assert_allclose(growth_increments(c, 0.5, "taylor"), 1 + 0.5 * c / 100, rtol=1e-15)
    with pytest.raises(ValueError):
        growth_increments(c, 1.0, "euler")
    sp_, sc_ = rates(cfg, "stimulated")
    sg0 = day0_growth(cfg, F0c)
    stim = np.array([True])
    for inc, f in (("taylor", lambda r: 1 + r / 100), ("exp", lambda r: np.exp(r / 100))):
        cfg_i = small_config({"protocol": {"growth": {"increment": inc}}})
        sg, rep = grow(sg0, stim, growth_params_from_config(cfg_i), prm)
        assert sg.m_gag[0] == pytest.approx(sg0.m_gag[0] * f(sp_), rel=1e-14)
        assert sg.m_col[0] == pytest.approx(sg0.m_col[0] * f(sc_), rel=1e-14)
        assert rep.failed == 0 and rep.residual_MPa < 1e-10
    # the two differ at second order: exp(c) - (1 + c) ~ c^2/2 = 0.0402^2/2 = 8.1e-4
    assert np.exp(sp_ / 100) - (1 + sp_ / 100) == pytest.approx((sp_ / 100) ** 2 / 2, rel=0.05)


# ===================================================================== 2. the two bookkeepings agree
def test_stored_maps_equal_direct_isotropic_update(cfg, prm, F0c):
    """The code stores U (FE reference -> stress-free) and F0^alpha; the FE uses
    H^alpha = U^-1 F0^alpha. For isotropic growth this must equal the direct update
    H^alpha_day0 / prod_d g^alpha_d (H^p_day0 = I, H^c_day0 = F0c), whatever the dF's were."""
    rng = np.random.default_rng(4)
    n, days = 5, 12
    pattern = rng.random((days, n)) < 0.5
    sg = day0_growth(cfg, F0c, n)
    for d in range(days):
        sg, rep = grow(sg, pattern[d], growth_params_from_config(cfg), prm)
        assert rep.failed == 0
    Jp = np.prod(np.where(pattern, 1 + rates(cfg, "stimulated")[0] / 100,
                          1 + rates(cfg, "unstimulated")[0] / 100), axis=0)
    Jc = np.prod(np.where(pattern, 1 + rates(cfg, "stimulated")[1] / 100,
                          1 + rates(cfg, "unstimulated")[1] / 100), axis=0)
    gs = sg.mechanics(growth_params_from_config(cfg).rho)
    for e in range(n):
        np.testing.assert_allclose(gs.Hp[e], np.eye(3) / np.cbrt(Jp[e]), rtol=0, atol=1e-13)
        np.testing.assert_allclose(gs.Hc[e], F0c / np.cbrt(Jc[e]), rtol=0, atol=1e-13)
        # H^alpha = U^-1 F0^alpha (explicitly, not through constituent_maps)
        np.testing.assert_allclose(np.linalg.solve(sg.U[e], sg.F0p[e]), gs.Hp[e], atol=1e-14)
    np.testing.assert_allclose(sg.Jg_pg, Jp, rtol=1e-14)
    np.testing.assert_allclose(sg.Jg_col, Jc, rtol=1e-14)
    np.testing.assert_array_equal(sg.stimulated_days, pattern.sum(axis=0))
    # elements with different histories really differ
    assert np.ptp(Jp) > 1e-3
    # and every element stays stress free at its stored U
    assert np.abs(solid_stress(prm, sg.U, gs.Hp, gs.Hc)).max() < 1e-10


# ====================================================================== 3. mass bookkeeping
def test_day0_masses_from_table2(cfg, F0c):
    """m_alpha = phi_alpha rho_T,alpha V0 (Table 2), phi_s_ref = sum phi = 1 - phi_water."""
    c = cfg.specimen.composition
    V0 = np.array([1e-3, 2.5e-3])
    sg = SpecimenGrowth.day0(growth_params_from_config(cfg), V0, F0c)
    np.testing.assert_allclose(sg.m_gag, c.gag.volume_fraction * c.gag.true_density_mg_per_mm3 * V0)
    np.testing.assert_allclose(sg.m_col, c.col.volume_fraction * c.col.true_density_mg_per_mm3 * V0)
    np.testing.assert_allclose(sg.m_other,
                               c.other.volume_fraction * c.other.true_density_mg_per_mm3 * V0)
    gs = sg.mechanics(growth_params_from_config(cfg).rho)
    # 0.064 + 0.014 + 0.036 = 0.114 = 1 - 0.886 (the Table 2 fractions add up to one)
    np.testing.assert_allclose(gs.phi_s_ref, 1 - c.water.volume_fraction, rtol=1e-14)


def test_masses_grow_by_Jg_others_constant_and_content_concentration_by_hand(cfg, prm, F0c):
    """12 permeation-stimulated days on a homogeneous free element (and an unstimulated one):
    GAG, COL masses multiply by J_g = 1 + c/100 each day, Others stay; solid volume fraction per
    reference volume phi_s_ref = sum m/rho_T / V0; content = m / WW_initial, concentration
    = m / WW_final, WW = rho_w (V - V_s) + sum m, V the released (stress-free) volume V0 det U."""
    c = cfg.specimen.composition
    rho = growth_params_from_config(cfg).rho
    V0 = 2e-3
    sg = day0_growth(cfg, F0c, 2, V0)
    m0 = {k: getattr(sg, k).copy() for k in ("m_gag", "m_col", "m_other")}
    stim = np.array([True, False])
    for _ in range(12):
        sg, rep = grow(sg, stim, growth_params_from_config(cfg), prm)
    (sp_, sc_), (up, uc) = rates(cfg, "stimulated"), rates(cfg, "unstimulated")
    # e.g. GAG stimulated: (1 + 4.02/100)^12 = 1.0402^12 = 1.6040...
    Jp = np.array([(1 + sp_ / 100) ** 12, (1 + up / 100) ** 12])
    Jc = np.array([(1 + sc_ / 100) ** 12, (1 + uc / 100) ** 12])
    np.testing.assert_allclose(sg.m_gag, m0["m_gag"] * Jp, rtol=1e-13)
    np.testing.assert_allclose(sg.m_col, m0["m_col"] * Jc, rtol=1e-13)
    np.testing.assert_array_equal(sg.m_other, m0["m_other"])
    np.testing.assert_allclose(sg.Jg_pg, Jp, rtol=1e-13)
    np.testing.assert_allclose(sg.Jg_col, Jc, rtol=1e-13)
    np.testing.assert_array_equal(sg.stimulated_days, [12, 0])
    # solid volume by hand: V_s / V0 = phi_gag Jp + phi_col Jc + phi_other
    phis = c.gag.volume_fraction * Jp + c.col.volume_fraction * Jc + c.other.volume_fraction
    np.testing.assert_allclose(sg.solid_volume(rho) / V0, phis, rtol=1e-13)
    np.testing.assert_allclose(sg.mechanics(rho).phi_s_ref, phis, rtol=1e-13)

    # released volume: the free element's stress-free map, checked against the reference material
    for e in range(2):
        fr, fz = _reference_stress_free(np.cbrt(Jp[e]), np.cbrt(Jc[e]))
        np.testing.assert_allclose(np.diag(sg.U[e]), [fr, fr, fz], rtol=0, atol=1e-10)
    V = V0 * np.linalg.det(sg.U)
    Vs = phis * V0
    m_tot = sg.m_gag + sg.m_col + sg.m_other
    WW = c.water.true_density_mg_per_mm3 * (V - Vs) + m_tot
    # day 0: WW0 = V0 (rho_w phi_w + sum rho phi)
    WW0 = V0 * (c.water.true_density_mg_per_mm3 * c.water.volume_fraction
                + c.gag.true_density_mg_per_mm3 * c.gag.volume_fraction
                + c.col.true_density_mg_per_mm3 * c.col.volume_fraction
                + c.other.true_density_mg_per_mm3 * c.other.volume_fraction)
    content_gag = sg.m_gag / WW0          # normalised by the initial wet weight
    conc_gag = sg.m_gag / WW              # normalised by the final wet weight
    content0 = m0["m_gag"] / WW0
    # content ratio is the pure mass ratio J_g^p ...
    np.testing.assert_allclose(content_gag / content0, Jp, rtol=1e-13)
    # ... concentration ratio is J_g^p WW0/WW, smaller since the element swells with water
    np.testing.assert_allclose(conc_gag / content0, Jp * WW0 / WW, rtol=1e-13)
    assert np.all(WW > WW0) and np.all(conc_gag < content_gag)
    # porosity follows the deposited mass. At a fixed volume (the confined bioreactor, J = h/H0)
    # the void ratio e = J/phi_s_ref - 1 used by the permeability drops as phi_s_ref rises ...
    e0 = c.water.volume_fraction / (1 - c.water.volume_fraction)
    J = cfg.protocol.precompression.height_mm / cfg.specimen.height_mm
    assert np.all(J / phis - 1 < J / (1 - c.water.volume_fraction) - 1)
    # ... while the released free element takes up more water than solid: e = V/V_s - 1 rises
    # (the PG swelling relieved by growth outpaces the deposited volume)
    e = V / Vs - 1
    assert np.all(e > e0)
    # the stimulated element deposits more GAG per wet weight than the unstimulated one
    assert conc_gag[0] > conc_gag[1]


# ============================================================================== 4. triggers
def fields(w_um_s=None, principal=None, phi_s=None, n=None):
    """A CentroidFields with only what the triggers read (flux, principal stresses, phi_s)."""
    n = n or len(w_um_s if w_um_s is not None else principal)
    z = np.zeros((n, 3))
    w = np.zeros((n, 3)) if w_um_s is None else np.asarray(w_um_s, float) * 1e-3   # um/s -> mm/s
    pr = np.zeros((n, 3)) if principal is None else np.asarray(principal, float)
    ph = np.full(n, 0.114) if phi_s is None else np.asarray(phi_s, float)
    return CentroidFields(np.tile(np.eye(3), (n, 1, 1)), np.ones(n), np.zeros((n, 3, 3)), pr,
                          np.zeros(n), w, np.ones(n), ph, z)


def trig(**kw):
    return small_config({"protocol": {"growth": {"trigger": kw}}}).protocol.growth.trigger


def test_permeation_trigger_uniform_flux_stimulates_everything():
    """A uniform 0.5 um/s Darcy flux (any direction) exceeds 0.25 um/s in every element."""
    t = trig(kind="permeation_velocity")
    assert trigger_threshold(t) == t.threshold_um_per_s
    n = 7
    w = np.tile([0.0, 0.0, -0.5], (n, 1))
    assert stimulated_mask(t, fields(w)).all()
    # |w| is the magnitude: (0.3, 0, -0.4) has |w| = 0.5
    assert stimulated_mask(t, fields([[0.3, 0.0, -0.4]])).all()
    # below / above the threshold
    w = [[0, 0, -0.24], [0, 0, 0.26], [0.2, 0.2, 0.0]]     # |w| = 0.24, 0.26, 0.283
    assert stimulated_mask(t, fields(w)).tolist() == [False, True, True]
    # a configured threshold is used
    t2 = trig(kind="permeation_velocity", threshold_um_per_s=0.6)
    assert not stimulated_mask(t2, fields(np.tile([0.0, 0.0, -0.5], (n, 1)))).any()


def test_relative_velocity_is_flux_over_fluid_fraction():
    """velocity: relative -> |w| / phi_f with phi_f = 1 - phi_s (current solid fraction)."""
    t = trig(kind="permeation_velocity", velocity="relative")
    w = [[0, 0, -0.2], [0, 0, -0.2], [0, 0, -0.1]]
    phi_s = [0.5, 0.1, 0.5]
    # 0.2/0.5 = 0.4 > 0.25; 0.2/0.9 = 0.222 < 0.25; 0.1/0.5 = 0.2 < 0.25
    np.testing.assert_allclose(trigger_value(t, fields(w, phi_s=phi_s)), [0.4, 0.2 / 0.9, 0.2],
                               rtol=1e-14)
    assert stimulated_mask(t, fields(w, phi_s=phi_s)).tolist() == [True, False, False]
    # the Darcy form ignores phi_f: none of the three exceeds 0.25
    assert not stimulated_mask(trig(kind="permeation_velocity"), fields(w, phi_s=phi_s)).any()


def test_tresca_trigger_difference_vs_half():
    """tresca: sigma_max - sigma_min (default) or half of it, compared with threshold_MPa."""
    pr = [[-0.10, -0.05, 0.00],    # difference 0.10, half 0.05
          [-0.20, -0.10, -0.05],   # 0.15, 0.075
          [-0.05, -0.05, -0.05],   # 0, 0 (hydrostatic: no shear)
          [-0.03, 0.00, 0.03]]     # 0.06, 0.03
    t = trig(kind="tresca")
    assert trigger_threshold(t) == t.threshold_MPa
    np.testing.assert_allclose(trigger_value(t, fields(principal=pr)), [0.10, 0.15, 0.0, 0.06],
                               atol=1e-15)
    thr = t.threshold_MPa
    expect = [v > thr for v in (0.10, 0.15, 0.0, 0.06)]
    assert stimulated_mask(t, fields(principal=pr)).tolist() == expect
    th = trig(kind="tresca", tresca="half")
    np.testing.assert_allclose(trigger_value(th, fields(principal=pr)), [0.05, 0.075, 0.0, 0.03],
                               atol=1e-15)
    assert stimulated_mask(th, fields(principal=pr)).tolist() == [v > thr for v in
                                                                 (0.05, 0.075, 0.0, 0.03)]
    # the two conventions really select different elements here (default threshold 0.07)
    assert stimulated_mask(t, fields(principal=pr)).sum() > stimulated_mask(th, fields(principal=pr)).sum()


def test_centroid_principal_stresses_give_kernel_tresca():
    """CentroidFields.tresca (from numpy eigvalsh of T) equals the numba kernel on the same T."""
    rng = np.random.default_rng(7)
    A = rng.normal(size=(6, 3, 3)) * 0.05
    T = np.ascontiguousarray(0.5 * (A + A.transpose(0, 2, 1)))
    cf = fields(principal=np.linalg.eigvalsh(T))
    for half in (False, True):
        out = np.empty((6, 1))
        ck.tresca(np.ascontiguousarray(T[:, None]), half, out)
        np.testing.assert_allclose(cf.tresca(half), out[:, 0], rtol=1e-12, atol=1e-15)


def test_kind_none_stimulates_nothing_and_grows_unstimulated(cfg, prm, F0c):
    t = trig(kind="none")
    n = 4
    cf = fields(np.tile([0.0, 0.0, -5.0], (n, 1)), principal=np.tile([-1.0, 0.0, 1.0], (n, 1)))
    m = stimulated_mask(t, cf)
    assert m.dtype == bool and m.shape == (n,) and not m.any()
    sg, _ = grow(day0_growth(cfg, F0c, n), m, growth_params_from_config(cfg), prm)
    np.testing.assert_allclose(sg.Jg_pg, 1 + rates(cfg, "unstimulated")[0] / 100, rtol=1e-15)
    np.testing.assert_allclose(sg.Jg_col, 1 + rates(cfg, "unstimulated")[1] / 100, rtol=1e-15)


# ======================================================================================= growth parameters
def test_growth_params_are_the_config_converted_once():
    """Every number growth reads comes from its config key (Table 1 shear defaults for a tresca
    trigger, Table 2 densities and fractions); frozen; the day-0 masses are phi rho^T V0."""
    import dataclasses

    from cgfem.growth.params import Rates

    cfg = small_config({"specimen": {"composition": {"gag": {"volume_fraction": 0.02},
                                                     "water": {"volume_fraction": 0.88}}},
                        "protocol": {"growth": {"trigger": {"kind": "tresca"}, "increment": "exp",
                                                "dt_days": 0.5, "rate_law": "matrix_feedback",
                                                "feedback_exponent": 0.5}},
                        "material": {"col": {"remodeling_percent_per_day": 2.0}}})
    gp = growth_params_from_config(cfg)
    assert gp.stimulated == Rates(**SHEAR) and gp.unstimulated == Rates(2.68, 0.43)
    assert (gp.dt_days, gp.increment, gp.rate_law, gp.feedback_exponent) == (0.5, "exp", "matrix_feedback", 0.5)
    assert gp.remodeling_percent_per_day == 2.0
    assert (gp.rho.water, gp.rho.col, gp.rho.gag, gp.rho.other) == (1.0, 1.439, 1.852, 1.351)
    assert (gp.phi0.gag, gp.phi0.water) == (0.02, 0.88)
    with pytest.raises(dataclasses.FrozenInstanceError):
        gp.dt_days = 1.0
    sg = SpecimenGrowth.day0(gp, np.array([1e-3, 2e-3]), np.eye(3))
    np.testing.assert_array_equal(sg.m_gag, 0.02 * 1.852 * np.array([1e-3, 2e-3]))
    np.testing.assert_array_equal(sg.m_other, 0.036 * 1.351 * np.array([1e-3, 2e-3]))
