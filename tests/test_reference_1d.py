"""Self-checks of the independent 1D reference solutions in tests/reference/.

Nothing here imports ``cgfem``: these references exist to verify the 3D solver independently.
Units: mm, s, MPa; k in mm^2/(MPa s); v in mm/s (0.5 um/s = 5e-4 mm/s).
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

try:
    from tests.reference import oned
    from tests.reference.material_1d import Material1D
except ImportError:  # pytest run without the repository root on sys.path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.reference import oned
    from tests.reference.material_1d import Material1D

V05 = 5e-4  # 0.5 um/s in mm/s
H0 = 0.29
H = 0.25
LAM0 = H / H0  # homogeneous precompression stretch 0.862 (14 % compression)


@pytest.fixture(scope="module")
def mat():
    return Material1D()


@pytest.fixture(scope="module")
def mat_hm():
    return Material1D(law="holmes_mow")


@pytest.fixture(scope="module")
def day0_exp():
    return oned.solve_permeation(V05)


@pytest.fixture(scope="module")
def day0_hm(mat_hm):
    return oned.solve_permeation(V05, material=mat_hm)


# =====================================================================================================
# Material
# =====================================================================================================
def _full_tensor_stress(m: Material1D, F, Hp, Hc):
    """Full 3x3 evaluation of A2 + A4 + A6 with the actual direction vectors (no diagonal shortcut)."""
    Fp, Fc = F @ Hp, F @ Hc
    T = -m.alpha1 * np.linalg.det(Fp) ** (-m.alpha2) * np.eye(3)
    J = np.linalg.det(Fc)
    T = T + m.mu * (Fc @ Fc.T - np.eye(3)) / J
    c45, s45 = math.cos(math.radians(45)), math.sin(math.radians(45))
    c35, s35 = math.cos(math.radians(35)), math.sin(math.radians(35))
    dirs = [((1, 0, 0), m.gamma1), ((0, 1, 0), m.gamma2), ((0, 0, 1), m.gamma3)]
    for sg in (1, -1):
        dirs += [((c45, sg * s45, 0), m.delta), ((c35, 0, sg * s35), m.delta), ((0, c35, sg * s35), m.delta)]
    for a, k in dirs:
        a = np.asarray(a, float)
        fa = Fc @ a
        lam2 = fa @ fa
        if lam2 > 1.0:
            T = T + k * (lam2 - 1.0) ** 2 * np.outer(fa, fa) / J
    return T


def test_prestretch_gives_zero_day0_stress(mat):
    c1, c1b, c3 = mat.prestretch()
    assert c1 == c1b
    # T^p(I) = -alpha1 I = -0.046 MPa must be balanced by a COL tension of +0.046 MPa in every direction
    t = mat.stress_diag(1.0, (1, 1, 1), (c1, c1, c3))
    assert max(abs(x) for x in t) < 1e-10
    tc = mat.col_stress_diag(c1, c1, c3)
    assert tc == pytest.approx((mat.alpha1,) * 3, abs=1e-12)
    # gamma3 (0.27) < gamma1 (0.53): the axial direction needs the larger pre-stretch
    assert 1.0 < c1 < c3 < 1.2
    # perturbing the pre-stretch breaks the balance (test can fail): 1e-4 strain -> ~1e-4 MPa stress
    t_bad = mat.stress_diag(1.0, (1, 1, 1), (c1 * 1.0001, c1, c3))
    assert max(abs(x) for x in t_bad) > 1e-6


def test_diagonal_reduction_matches_full_tensor(mat):
    c = mat.prestretch()
    for lam_r, lam_z, Hp, Hc in [
        (1.0, 0.7, (1, 1, 1), c),
        (1.0, 1.15, (1, 1, 1), c),
        (0.97, 0.85, (0.98, 0.98, 0.98), tuple(x / 1.01 for x in c)),
        (1.03, 1.3, (1.0, 1.0, 1.0), (1.08, 1.05, 0.95)),  # lateral E1 != E2 stretch
    ]:
        F = np.diag([lam_r, lam_r, lam_z])
        T = _full_tensor_stress(mat, F, np.diag(Hp), np.diag(Hc))
        # +/- pairs cancel the off-diagonal terms for diagonal F
        assert np.max(np.abs(T - np.diag(np.diag(T)))) < 1e-14
        assert np.allclose(np.diag(T), mat.stress_diag(lam_z, Hp, Hc, lam_r), atol=1e-13, rtol=1e-12)


def test_dTzz_dlam_matches_finite_difference(mat):
    c = mat.prestretch()
    # includes stretches on both sides of the fibre switch points (E3: lam_z c3 = 1 at lam_z = 0.911)
    for lz in (0.3, 0.58, 0.86, 0.9, 0.93, 1.0, 1.05, 1.4):
        for Hp, Hc in [((1, 1, 1), c), ((0.97,) * 3, tuple(x / 1.005 for x in c))]:
            d = 1e-6
            fd = (mat.stress_diag(lz + d, Hp, Hc)[2] - mat.stress_diag(lz - d, Hp, Hc)[2]) / (2 * d)
            an = mat.dTzz_dlam(lz, Hp, Hc)
            assert an > 0.0  # T_zz strictly increasing in lam_z (needed by the 1D inverse)
            assert an == pytest.approx(fd, rel=1e-7, abs=1e-9)


def test_stress_softening_of_secant_aggregate_modulus(mat):
    # H_A(eps) = |T_zz(1 - eps)| / eps, drained confined compression from the stress-free day-0 state.
    ha = {e: mat.aggregate_modulus(e) for e in (0.15, 0.30, 0.45)}
    # "stress-softening": minimum at 30 % (pre-tensed COL goes slack, then PG stiffening takes over)
    assert ha[0.30] < ha[0.15]
    assert ha[0.30] < ha[0.45]
    # order of magnitude of cartilage aggregate moduli, 0.1 - 1 MPa
    assert all(0.1 < v < 1.0 for v in ha.values())
    # small-strain limit: H_A(eps -> 0) equals the tangent confined modulus dT_zz/dlam at lam = 1
    assert mat.aggregate_modulus(1e-7) == pytest.approx(mat.dTzz_dlam(1.0), rel=1e-5)
    # mechanism: at 15 % the axial family E3 is slack (0.85 * c3 = 0.85 * 1.098 = 0.933 < 1)
    assert 0.85 * mat.prestretch()[2] < 1.0


def test_permeability_laws(mat, mat_hm):
    # e0 = 0.886 / 0.114 = 7.7719...
    assert mat.e0 == pytest.approx(0.886 / 0.114, rel=1e-14)
    # day 0 (phi_s_ref = 0.114): (e - e0)/(1 + e0) = J - 1, so the exponential law is k0 exp(M (J - 1))
    for lam in (0.5, 0.862, 1.0, 1.2):
        assert mat.permeability(lam) == pytest.approx(mat.k0 * math.exp(mat.M * (lam - 1.0)), rel=1e-13)
    assert mat_hm.permeability(1.0) == pytest.approx(mat.k0, rel=1e-14)
    # Holmes-Mow: d ln k / dJ at J = 1 is M + 2 / e0 * (1 + e0) = 8.88 + 2/0.886 = 11.137
    d = 1e-6
    slope = (math.log(mat_hm.permeability(1 + d)) - math.log(mat_hm.permeability(1 - d))) / (2 * d)
    assert slope == pytest.approx(8.88 + 2 / 0.886, rel=1e-8)
    # pore collapse (J = phi_s): Holmes-Mow k -> 0, exponential stays finite
    assert mat_hm.permeability(0.114) == 0.0
    assert mat.permeability(0.114) > 0.0
    # growth: more solid per reference volume -> smaller e -> smaller k at the same stretch
    assert mat.permeability(0.9, phi_s_ref=0.13) < mat.permeability(0.9, phi_s_ref=0.114)


# =====================================================================================================
# 1D steady permeation
# =====================================================================================================
def test_tiny_flux_limit_is_linear_darcy_through_homogeneous_precompression(mat):
    # v -> 0: lam -> h/H0 = 0.8621 uniformly, so k -> k(lam0) = k0 exp(M (lam0 - 1))
    #   = 2.46e-3 * exp(-8.88 * 0.13793) = 7.23e-4 mm^2/(MPa s), and dp/dz = v / k(lam0) over the
    # current height h:  dp = h v / k(lam0)  (in Z: dp/dZ = lam0 v / k(lam0), times H0).
    k_lam0 = mat.permeability(LAM0)
    errs = []
    for v in (5e-7, 1.5e-7):
        r = oned.solve_permeation(v)
        lin = H * v / k_lam0
        errs.append(r.pressure_drop / lin - 1.0)
        # p linear in Z and lam uniform to O(v)
        Zc = r.Z_centroid
        assert np.allclose(r.centroid["p"], lin * Zc / H0, rtol=1e-2)
        assert np.allclose(r.centroid["lam"], LAM0, atol=50 * lin)
        # C -> drained equilibrium stress T_zz(lam0)
        assert r.C == pytest.approx(mat.stress_diag(LAM0)[2], abs=lin)
    # The deviation is SECOND order in v: write lam = lam0 + v lam1(Z) + O(v^2). The constraint gives
    # int lam1 dZ = 0, so dp = v int phi(lam) dZ with phi = lam/k is v H0 phi(lam0) + v^2 phi'(lam0) *
    # int lam1 dZ + O(v^3) = h v / k(lam0) (1 + O(v^2)). Flux 5e-7 -> 1.5e-7 (10/3 smaller) -> relative
    # error (10/3)^2 = 11.1x smaller (a first-order error would shrink only 3.3x). Measured: 4.16e-7 at
    # 5e-7 mm/s. (Much smaller fluxes hit the integrator's absolute tolerance on p.)
    assert abs(errs[0]) < 1e-4
    assert errs[0] / errs[1] == pytest.approx((10 / 3) ** 2, rel=0.05)


def test_darcy_in_current_configuration_reproduces_pressure_drop(day0_exp, mat):
    r = day0_exp
    # Independent quadrature over the CURRENT height: dp = int_0^h v / k(lam(z)) dz, with z(Z) inverted
    # from the solution; compared with the pressure drop from equilibrium, T_zz(H0) - C.
    def lam_at_z(z):
        if z <= 0.0:
            return float(r.lam(0.0))
        if z >= r.h:
            return float(r.lam(r.H0))
        Z = brentq(lambda Z: r.z(Z) - z, 0.0, r.H0, xtol=1e-15)
        return float(r.lam(Z))

    dp_z, _ = quad(lambda z: r.v / mat.permeability(lam_at_z(z)), 0.0, r.h, epsabs=1e-13, epsrel=1e-11,
                   limit=200)
    assert dp_z == pytest.approx(r.pressure_drop, rel=1e-8)
    # the integrated Darcy state agrees with the equilibrium pressure everywhere
    assert r.pressure_drop_equilibrium == pytest.approx(r.pressure_drop, rel=1e-9)
    Zs = np.linspace(0, H0, 37)
    assert np.allclose(r.p(Zs), r.p_darcy(Zs), atol=1e-9)
    # equilibrium T_zz - p = C at every point
    assert np.allclose(r.T_zz(Zs) - r.p(Zs), r.C, atol=1e-12)


def test_platen_constraint(day0_exp):
    r = day0_exp
    assert abs(r.height - H) < 1e-10
    # independent Gauss-Legendre quadrature of int lam dZ on the dense solution
    x, w = np.polynomial.legendre.leggauss(30)
    tot = 0.0
    for a, b in zip(r.Z_bounds[:-1], r.Z_bounds[1:]):
        Zq = 0.5 * (a + b) + 0.5 * (b - a) * x
        tot += 0.5 * (b - a) * np.dot(w, r.lam(Zq))
    assert abs(tot - H) < 1e-9
    assert abs(float(r.z(H0)) - H) < 1e-10


def test_independent_of_integration_substeps_and_form(day0_exp):
    ref = day0_exp
    for kw in (dict(substeps=7), dict(max_step=H0 / 300), dict(shoot_form="z"),
               dict(rtol=1e-13, atol=1e-16)):
        r = oned.solve_permeation(V05, **kw)
        assert r.pressure_drop == pytest.approx(ref.pressure_drop, rel=1e-9), kw
        assert r.C == pytest.approx(ref.C, rel=1e-9), kw
        assert np.allclose(r.centroid["lam"], ref.centroid["lam"], rtol=1e-9), kw


def test_small_strain_linear_free_upstream_closed_form():
    # Linear confined material T = H_A eps, k = k0 exp(M eps), small-strain Darcy dp/dZ = w/k, free
    # upstream (solid traction-free at the supply face, so C = -dp). With eps = (C + p)/H_A:
    #   H_A/M [exp(M (C + dp)/H_A) - exp(M C/H_A)] = w H/k0  ->  w = (H_A k0 / (M H)) (1 - exp(-M dp/H_A))
    # and w saturates at w_sat = H_A k0 / (M H) = 0.5 * 2.46e-3 / (8.88 * 0.29) = 4.78e-4 mm/s.
    H_A, k0, M = 0.5, 2.46e-3, 8.88
    row = oned.LinearRow(H_A, k0, M)
    w_sat = H_A * k0 / (M * H0)
    for frac in (0.2, 0.6, 0.9, 0.99):
        w = frac * w_sat
        r = oned.solve_permeation(w, [row] * 3, supply="free", small_strain=True)
        dp_exact = -(H_A / M) * math.log(1.0 - w / w_sat)
        assert r.pressure_drop == pytest.approx(dp_exact, rel=1e-9)
        assert abs(r.supply_stress) < 1e-12
        assert r.C == pytest.approx(-dp_exact, rel=1e-9)
    # above saturation (the closed form has no dp) the solver must refuse
    with pytest.raises(oned.NoSteadyStateError, match="no steady"):
        oned.solve_permeation(1.01 * w_sat, [row], supply="free", small_strain=True)


def test_small_strain_linear_platen_closed_form():
    # Same linear model between platens (int (1 + eps) dZ = h). From H_A deps/dZ = w / (k0 e^{M eps}):
    #   exp(M eps(Z)) = exp(M eps0) + M a Z,  a = w / (k0 H_A),
    #   int_0^H0 eps dZ = [(A + BZ) ln(A + BZ) - (A + BZ)] / (M B) |_0^H0 = h - H0,  A = e^{M eps0}, B = M a.
    H_A, k0, M = 0.5, 2.46e-3, 8.88
    row = oned.LinearRow(H_A, k0, M, lam_min=0.05)
    # w must be small enough that the 14 % mean compression is reachable: as eps0 -> -inf the mean
    # strain tends to (ln(B H0) - 1)/M, = -0.21 for w = 2e-4 (B H0 = 0.419) but -0.13 for w = 4e-4.
    w = 2e-4
    a = w / (k0 * H_A)
    B = M * a

    def mean_eps_int(eps0):
        A = math.exp(M * eps0)
        F = lambda x: (x * math.log(x) - x)  # noqa: E731
        return (F(A + B * H0) - F(A)) / (M * B)

    eps0 = brentq(lambda e: mean_eps_int(e) - (H - H0), -0.9, 0.0, xtol=1e-16)
    epsH = math.log(math.exp(M * eps0) + B * H0) / M
    dp_exact = H_A * (epsH - eps0)
    r = oned.solve_permeation(w, [row] * 4, small_strain=True)
    assert r.pressure_drop == pytest.approx(dp_exact, rel=1e-9)
    assert r.C == pytest.approx(H_A * eps0, rel=1e-9)


def test_layered_and_unlayered_agree(day0_exp):
    ref = day0_exp  # 12 equal rows
    one = oned.solve_permeation(V05, n_layers=1)
    odd = oned.solve_permeation(V05, n_layers=5, thicknesses=[0.01, 0.03, 0.05, 0.08, 0.12])
    for r in (one, odd):
        assert r.pressure_drop == pytest.approx(ref.pressure_drop, rel=1e-9)
        assert r.C == pytest.approx(ref.C, rel=1e-9)
        Zs = np.linspace(0.0, H0, 23)
        assert np.allclose(r.lam(Zs), ref.lam(Zs), rtol=1e-8)
        assert np.allclose(r.p(Zs), ref.p(Zs), atol=1e-9)


def test_nonuniform_rows_interface_conditions(mat):
    # 3 drain-side rows "grown": denser solid (phi_s_ref 0.114 -> 0.125), PG and COL maps relaxed by growth.
    g_p, g_c = 1.04, 1.01
    spec0 = oned.day0_rows(12, mat)
    grown = oned.grown_row_spec(mat, g_p, g_c, 0.125)
    rows = [grown] * 3 + spec0[3:]
    r = oned.solve_permeation(V05, rows)
    assert abs(r.height - H) < 1e-10
    # at the interface Z = 3 H0/12: p and T_zz continuous (sigma = C + p), lam jumps
    Zi = r.Z_bounds[3]
    lam_below = r.segments[2].sol(Zi)[0]
    lam_above = r.segments[3].sol(Zi)[0]
    assert abs(lam_above - lam_below) > 1e-3
    t_below = r.rows[2].Tzz(lam_below)
    t_above = r.rows[3].Tzz(lam_above)
    assert t_above == pytest.approx(t_below, abs=1e-12)
    # denser drain rows are less permeable -> larger pressure drop than day 0
    assert r.pressure_drop > oned.solve_permeation(V05).pressure_drop


def test_exponential_law_has_steady_state_at_half_um_per_s(day0_exp, mat):
    r = day0_exp
    # Jensen lower bound: lam/k(lam) = lam e^{-M(lam-1)}/k0 is convex for lam > 2/M = 0.225, and the mean
    # of lam over Z is h/H0, so dp = v int lam/k dZ >= H0 v lam0 / k(lam0) = h v / k(lam0) = 0.173 MPa.
    lb = H * V05 / mat.permeability(LAM0)
    assert r.pressure_drop > lb
    # the supply face stays in compression (contact with the platen), the drain is most compressed
    assert r.supply_stress < 0.0
    assert r.C < r.supply_stress
    assert np.all(np.diff(r.centroid["lam"]) > 0)
    assert np.all(np.diff(r.centroid["tresca"]) < 0)  # Tresca largest at the drain
    # pressure drop = supply stress - drain stress (p(0) = 0)
    assert r.pressure_drop == pytest.approx(r.supply_stress - r.C, rel=1e-9)
    # drain-side row compacted but pores open
    assert 0.114 < r.centroid["lam"][0] < LAM0
    # row averages and centroid values agree to second order in the row thickness
    assert np.allclose(r.average["lam"], r.centroid["lam"], rtol=5e-3)


def test_holmes_mow_at_half_um_per_s(day0_exp, day0_hm, mat_hm):
    # Eq. 6 as printed: k ~ (e/e0)^2 drops much faster under compaction -> much larger drop.
    assert day0_hm.pressure_drop > 3.0 * day0_exp.pressure_drop
    assert abs(day0_hm.height - H) < 1e-10
    # beyond the critical flux the solver reports nonexistence clearly
    v_max = oned.max_steady_velocity(material=mat_hm)
    assert V05 < v_max < 6e-4
    oned.solve_permeation(0.995 * v_max, material=mat_hm)  # still exists
    with pytest.raises(oned.NoSteadyStateError, match=r"no steady permeation state at v = .* um/s"):
        oned.solve_permeation(1.005 * v_max, material=mat_hm)
    with pytest.raises(oned.NoSteadyStateError):
        oned.solve_permeation(6e-4, material=mat_hm)


def test_equilibrium_1d(mat):
    # homogeneous rows: lam = h/H0 in every row, T_zz = C uniform
    eq = oned.equilibrium_1d(H)
    assert np.allclose(eq.lam, LAM0, rtol=1e-13)
    assert eq.C == pytest.approx(mat.stress_diag(LAM0)[2], rel=1e-12)
    # layered: uniform T_zz, constraint, and the softer (grown) rows deform differently
    rows = [oned.grown_row_spec(mat, 1.04, 1.01, 0.125)] * 4 + oned.day0_rows(8, mat)
    eq2 = oned.equilibrium_1d(H, rows)
    assert np.allclose(eq2.T_zz, eq2.C, atol=1e-12)
    assert float(np.dot(eq2.lam, np.diff(eq2.Z_bounds))) == pytest.approx(H, abs=1e-13)
    assert abs(eq2.lam[0] - eq2.lam[-1]) > 1e-3
    # permeation with a tiny flux tends to the drained equilibrium
    r = oned.solve_permeation(1e-9, rows)
    assert r.C == pytest.approx(eq2.C, abs=1e-5)


# =====================================================================================================
# Terzaghi
# =====================================================================================================
def test_terzaghi_initial_condition_and_boundaries():
    Hl, c_v, p0 = 0.3, 1.2e-3, 0.2
    t0 = 1e-9 * Hl ** 2 / c_v  # T_v = 1e-9
    z = np.array([0.0, 0.1, 0.25, 0.5, 0.75]) * Hl
    p = oned.terzaghi_pressure(z, t0, Hl, c_v, p0, n_terms=4000)
    assert np.allclose(p, p0, rtol=2e-3)
    # drained face p = 0 at all times; zero slope at the impermeable base
    t = 0.05 * Hl ** 2 / c_v
    assert abs(oned.terzaghi_pressure(Hl, t, Hl, c_v, p0)) < 1e-14
    d = 1e-6 * Hl
    slope0 = (oned.terzaghi_pressure(d, t, Hl, c_v, p0) - oned.terzaghi_pressure(-d, t, Hl, c_v, p0)) / (2 * d)
    assert abs(slope0) < 1e-9
    assert 0 < oned.terzaghi_pressure(0.0, t, Hl, c_v, p0) < p0


def test_terzaghi_satisfies_consolidation_pde():
    Hl, c_v, p0 = 0.3, 1.2e-3, 0.2
    for Tv in (0.02, 0.2, 0.8):
        t = Tv * Hl ** 2 / c_v
        z = np.linspace(0.05, 0.95, 7) * Hl
        dz, dt = 1e-4 * Hl, 1e-5 * t
        p = lambda zz, tt: oned.terzaghi_pressure(zz, tt, Hl, c_v, p0, n_terms=400)  # noqa: E731
        p_zz = (p(z + dz, t) - 2 * p(z, t) + p(z - dz, t)) / dz ** 2
        p_t = (p(z, t + dt) - p(z, t - dt)) / (2 * dt)
        scale = np.max(np.abs(p_t))
        assert np.max(np.abs(c_v * p_zz - p_t)) < 1e-4 * scale


def test_terzaghi_degree_of_consolidation():
    # U(T_v) = 1 - sum 8/((2m+1)^2 pi^2) exp(-(2m+1)^2 pi^2 T_v/4); textbook U = 50 % at T_v = 0.197,
    # 90 % at T_v = 0.848 (early-time U = sqrt(4 T_v / pi): sqrt(0.2508) = 0.5008; late-time
    # 1 - (8/pi^2) exp(-pi^2 0.848/4) = 1 - 0.8106 * 0.1234 = 0.8999).
    assert oned.terzaghi_degree_of_consolidation(0.197) == pytest.approx(0.5, abs=1e-3)
    assert oned.terzaghi_degree_of_consolidation(0.848) == pytest.approx(0.9, abs=1e-3)
    assert oned.terzaghi_degree_of_consolidation(0.01) == pytest.approx(math.sqrt(0.04 / math.pi), rel=1e-6)
    # U equals 1 - mean(p)/p0 of the pressure series (independent quadrature)
    Hl, c_v, p0 = 0.3, 1.2e-3, 0.2
    for Tv in (0.05, 0.3):
        t = Tv * Hl ** 2 / c_v
        mean_p, _ = quad(lambda zz: float(oned.terzaghi_pressure(zz, t, Hl, c_v, p0)), 0, Hl, epsabs=1e-14)
        assert 1 - mean_p / (Hl * p0) == pytest.approx(oned.terzaghi_degree_of_consolidation(Tv), abs=1e-10)
    # settlement -> p0 H / H_A
    H_A = 0.5
    s_inf = oned.terzaghi_settlement(1e6, Hl, c_v, p0, H_A)
    assert s_inf == pytest.approx(p0 * Hl / H_A, rel=1e-12)


def test_terzaghi_double_drainage_mirrors_single():
    # A layer of thickness L drained at both faces is two single-drained half-layers (H = L/2) mirrored
    # about the mid-plane (zeta = |z - L/2| from the symmetry plane).
    L, c_v, p0 = 0.4, 1e-3, 0.1
    t = 0.1 * (L / 2) ** 2 / c_v
    z = np.linspace(0, L, 17)
    pd = oned.terzaghi_pressure_double(z, t, L, c_v, p0)
    ps = oned.terzaghi_pressure(np.abs(z - L / 2), t, L / 2, c_v, p0)
    assert np.allclose(pd, ps, atol=1e-13)
    assert abs(pd[0]) < 1e-14 and abs(pd[-1]) < 1e-14
    s = oned.terzaghi_settlement(t, L, c_v, p0, 0.5, both_faces=True)
    assert s == pytest.approx(oned.terzaghi_degree_of_consolidation(0.1) * p0 * L / 0.5, rel=1e-12)
