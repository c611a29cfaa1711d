"""Solid-matrix kernels (Appendix Eqs. A2-A6): twins, tangent, objectivity, energy, switches."""


import numpy as np
import pytest

from cgfem.constitutive import fiber_table
from cgfem.constitutive.kernels import (
    col_cauchy_point,
    pg_cauchy_point,
    principal_stresses,
    solid_cauchy,
    solid_pk1,
    solid_pk1_tangent,
    tresca,
)


from reference import kernels_np as ref  # noqa: E402  (tests/ is on pytest's pythonpath)

# Table 3 of the paper (MPa, degrees)
ALPHA1, ALPHA2, MU = 0.046, 2.02, 0.11
DIRS, MODS = fiber_table(0.53, 0.53, 0.27, 0.53, 45.0, 35.0, 35.0)
SOLID = (ALPHA1, ALPHA2, MU, DIRS, MODS)
# A rough day-0 collagen prestretch, only to make H^c realistic in random tests
HC0 = np.diag([1.066, 1.066, 1.098])


@pytest.fixture
def rng():
    return np.random.default_rng(20090401)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_F(rng, nel, nqp, scale):
    """I + scale * noise with det > 0.2 (rejection per point)."""
    F = np.empty((nel, nqp, 3, 3))
    for e in range(nel):
        for q in range(nqp):
            while True:
                f = np.eye(3) + scale * rng.standard_normal((3, 3))
                if np.linalg.det(f) > 0.2:
                    F[e, q] = f
                    break
    return F


def random_H(rng, nel, scale=0.08, base=HC0):
    return np.ascontiguousarray(base + scale * rng.standard_normal((nel, 3, 3)))


def run_pk1_tangent(F, Hp, Hc, solid=SOLID):
    P = np.empty_like(F)
    A = np.empty(F.shape + (3, 3))
    st = np.empty(F.shape[:2], dtype=np.int8)
    solid_pk1_tangent(F, Hp, Hc, *solid, P, A, st)
    return P, A, st


def run_pk1(F, Hp, Hc, solid=SOLID):
    P = np.empty_like(F)
    st = np.empty(F.shape[:2], dtype=np.int8)
    solid_pk1(F, Hp, Hc, *solid, P, st)
    return P, st


def run_cauchy(F, Hp, Hc, solid=SOLID):
    T = np.empty_like(F)
    st = np.empty(F.shape[:2], dtype=np.int8)
    solid_cauchy(F, Hp, Hc, *solid, T, st)
    return T, st


def rel_err(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


# ------------------------------------------------------------------ numba == NumPy twin


@pytest.mark.parametrize("scale", [0.03, 0.25])
def test_kernels_match_numpy_twins(rng, scale):
    nel, nqp = 12, 8
    F = random_F(rng, nel, nqp, scale)
    Hp = random_H(rng, nel, 0.05, np.eye(3))
    Hc = random_H(rng, nel)
    P_ref, A_ref = ref.solid_pk1_tangent_np(F, Hp, Hc, *SOLID)
    T_ref = ref.solid_cauchy_np(F, Hp, Hc, *SOLID)

    P, A, st = run_pk1_tangent(F, Hp, Hc)
    P2, st2 = run_pk1(F, Hp, Hc)
    T, st3 = run_cauchy(F, Hp, Hc)
    assert not st.any() and not st2.any() and not st3.any()
    # the random states exercise both sides of the fibre switch
    I4 = np.einsum("eqij,ejk,ak->eqai", F, Hc, DIRS)
    I4 = (I4 ** 2).sum(-1)
    assert (I4 > 1).any() and (I4 < 1).any()

    assert rel_err(P, P_ref) < 1e-12
    assert rel_err(A, A_ref) < 1e-12
    assert np.array_equal(P, P2)  # residual-only kernel gives bit-identical P
    assert rel_err(T, T_ref) < 1e-12


def test_point_functions_match_twins(rng):
    for _ in range(20):
        Fe = np.eye(3) + 0.2 * rng.standard_normal((3, 3))
        if np.linalg.det(Fe) <= 0.2:
            continue
        np.testing.assert_allclose(pg_cauchy_point(Fe, ALPHA1, ALPHA2),
                                   ref.pg_cauchy_np(Fe, ALPHA1, ALPHA2), rtol=1e-13, atol=1e-15)
        Tc = col_cauchy_point(Fe, MU, DIRS, MODS)
        Tc_ref = ref.col_cauchy_np(Fe, MU, DIRS, MODS)
        assert rel_err(Tc, Tc_ref) < 1e-12
        assert np.array_equal(Tc, Tc.T)


def test_principal_stresses_and_tresca_match_twins(rng):
    nel, nqp = 30, 8
    S = rng.standard_normal((nel, nqp, 3, 3))
    T = 0.5 * (S + np.swapaxes(S, -1, -2))
    # degenerate and nearly degenerate cases, rotated
    Q = random_rotation(rng)
    T[0, 0] = Q @ np.diag([0.3, 0.3, -0.1]) @ Q.T
    T[0, 1] = Q @ np.diag([0.2, 0.2, 0.2]) @ Q.T
    T[0, 2] = Q @ np.diag([1.0, 1.0 + 1e-9, -2.0]) @ Q.T
    T[0, 3] = np.diag([-0.05, 0.0, 0.07])
    T[0, 4] = 0.0
    w = np.empty((nel, nqp, 3))
    principal_stresses(T, w)
    w_ref = ref.principal_stresses_np(T)
    assert np.abs(w - w_ref).max() <= 1e-12 * np.abs(w_ref).max()
    assert (np.diff(w, axis=-1) >= 0).all()
    for half in (False, True):
        out = np.empty((nel, nqp))
        tresca(T, half, out)
        assert np.abs(out - ref.tresca_np(T, half)).max() <= 1e-12 * np.abs(w_ref).max()
    out = np.empty((nel, nqp))
    tresca(T, False, out)
    assert out[0, 3] == pytest.approx(0.12, rel=1e-14)  # 0.07 - (-0.05)


# ------------------------------------------------------------------ tangent vs finite differences


def fd_tangent(F, Hp, Hc, h=1e-7):
    """Central differences of the numba residual kernel solid_pk1 (one FD per F_kL).

    h = 1e-7: truncation O(h^2) and round-off O(eps/h) are both ~1e-9 relative here. When the
    +-h stencil straddles the fibre switch, A is continuous but has a kink (f'' jumps), so central
    differences are only first order, O(h); with h = 1e-6 that alone gave 1.03e-6 at I4 = 1 +- 2e-7.
    """
    A = np.empty(F.shape + (3, 3))
    for k in range(3):
        for L in range(3):
            Fp, Fm = F.copy(), F.copy()
            Fp[..., k, L] += h
            Fm[..., k, L] -= h
            A[..., k, L] = (run_pk1(Fp, Hp, Hc)[0] - run_pk1(Fm, Hp, Hc)[0]) / (2 * h)
    return A


def _near_switch_states(rng, n, delta):
    """F with one fibre family of F Hc at I4 = (1 + delta)^2 exactly, others on both sides."""
    F = random_F(rng, n, 1, 0.06)
    Hc = random_H(rng, n, 0.03, np.eye(3))
    for e in range(n):
        a = rng.integers(9)
        lam = np.linalg.norm(F[e, 0] @ Hc[e] @ DIRS[a])
        F[e, 0] *= (1.0 + delta) / lam
    return F, Hc


TANGENT_CASES = ["random_small", "random_large", "switch_+1e-3", "switch_-1e-3", "switch_+1e-7", "switch_-1e-7"]


def tangent_states(rng, case):
    n = 16
    if case == "random_small":
        return random_F(rng, n, 2, 0.03), random_H(rng, n, 0.05, np.eye(3)), random_H(rng, n)
    if case == "random_large":
        return random_F(rng, n, 2, 0.25), random_H(rng, n, 0.05, np.eye(3)), random_H(rng, n)
    delta = float(case.split("_")[1])
    F, Hc = _near_switch_states(rng, n, delta)
    return F, random_H(rng, n, 0.05, np.eye(3)), Hc


@pytest.mark.parametrize("case", TANGENT_CASES)
def test_tangent_matches_central_differences(rng, case):
    F, Hp, Hc = tangent_states(rng, case)
    _, A, st = run_pk1_tangent(F, Hp, Hc)
    assert not st.any()
    I4 = ((np.einsum("eqij,ejk,ak->eqai", F, Hc, DIRS)) ** 2).sum(-1)
    assert (I4 > 1).any() and (I4 < 1).any()  # fibres on both sides of the switch
    A_fd = fd_tangent(F, Hp, Hc)
    # worst pointwise relative error ||A - A_fd||_max / ||A||_max over the points
    err = (np.abs(A - A_fd).max(axis=(2, 3, 4, 5)) / np.abs(A).max(axis=(2, 3, 4, 5))).max()
    print(f"tangent FD check {case}: worst relative error {err:.2e}")
    assert err < 1e-6


def test_tangent_major_symmetry(rng):
    """P derives from an energy, so A_iJkL = A_kLiJ."""
    F, Hp, Hc = tangent_states(rng, "random_large")
    _, A, _ = run_pk1_tangent(F, Hp, Hc)
    assert np.abs(A - np.transpose(A, (0, 1, 4, 5, 2, 3))).max() < 1e-13 * np.abs(A).max()


def test_nonpositive_jacobian_sets_status(rng):
    F = random_F(rng, 2, 3, 0.05)
    F[1, 2] = np.diag([1.0, 1.0, -0.5])
    Hp = random_H(rng, 2, 0.0, np.eye(3))
    Hc = random_H(rng, 2, 0.0)
    P, A, st = run_pk1_tangent(F, Hp, Hc)
    P2, st2 = run_pk1(F, Hp, Hc)
    T, st3 = run_cauchy(F, Hp, Hc)
    for s in (st, st2, st3):
        assert s.tolist() == [[0, 0, 0], [0, 0, 1]]
    assert np.isnan(P[1, 2]).all() and np.isnan(A[1, 2]).all() and np.isnan(T[1, 2]).all()
    assert np.isfinite(P[0]).all() and np.isfinite(A[1, :2]).all()


# ------------------------------------------------------------------ physics properties


def test_objectivity(rng):
    nel, nqp = 6, 4
    F = random_F(rng, nel, nqp, 0.2)
    Hp = random_H(rng, nel, 0.05, np.eye(3))
    Hc = random_H(rng, nel)
    T, _ = run_cauchy(F, Hp, Hc)
    P, _ = run_pk1(F, Hp, Hc)
    for _ in range(3):
        Q = random_rotation(rng)
        QF = np.ascontiguousarray(np.einsum("ij,eqjk->eqik", Q, F))
        TQ, _ = run_cauchy(QF, Hp, Hc)
        PQ, _ = run_pk1(QF, Hp, Hc)
        np.testing.assert_allclose(TQ, np.einsum("ij,eqjk,lk->eqil", Q, T, Q), rtol=0, atol=1e-13)
        np.testing.assert_allclose(PQ, np.einsum("ij,eqjk->eqik", Q, P), rtol=0, atol=1e-13)


def test_fibers_carry_nothing_in_compression():
    # all nine families shorten: lambda^2 of any unit a is between 0.90^2 and 0.96^2
    Fe = np.diag([0.90, 0.93, 0.96])
    J = np.linalg.det(Fe)
    neo = MU / J * (Fe @ Fe.T - np.eye(3))
    Tc = col_cauchy_point(Fe, MU, DIRS, MODS)
    np.testing.assert_allclose(Tc, neo, rtol=1e-14, atol=1e-16)
    np.testing.assert_array_equal(Tc, col_cauchy_point(Fe, MU, DIRS, 100.0 * MODS))
    # a rotated compression state is still fibre-free
    Q = np.array([[np.cos(0.3), -np.sin(0.3), 0.0], [np.sin(0.3), np.cos(0.3), 0.0], [0, 0, 1.0]])
    np.testing.assert_allclose(col_cauchy_point(Q @ Fe, MU, DIRS, MODS), Q @ neo @ Q.T, atol=1e-15)
    # ...while stretching E3 alone switches the E3 family (and the +-13/+-23 ones) on
    Fs = np.diag([0.90, 0.93, 1.05])
    assert np.abs(col_cauchy_point(Fs, MU, DIRS, MODS)
                  - MU / np.linalg.det(Fs) * (Fs @ Fs.T - np.eye(3))).max() > 1e-3


def test_pg_closed_form():
    # J = 1.1: T^p = -0.046 * 1.1**-2.02 = -0.046 * exp(-2.02 * ln 1.1)
    #        = -0.046 * exp(-2.02 * 0.0953102) = -0.046 * exp(-0.1925266) = -0.046 * 0.824872
    #        = -0.0379441 MPa (isotropic)
    Fe = np.diag([1.1, 1.0, 1.0])
    np.testing.assert_allclose(pg_cauchy_point(Fe, ALPHA1, ALPHA2), -0.0379441 * np.eye(3), rtol=2e-6)
    # the same J from a sheared, rotated Fe gives the same pressure
    Fe2 = np.array([[1.0, 0.3, 0.0], [0.0, 1.1, 0.0], [0.2, 0.1, 1.0]])
    assert np.linalg.det(Fe2) == pytest.approx(1.1)
    np.testing.assert_allclose(pg_cauchy_point(Fe2, ALPHA1, ALPHA2), -0.046 * 1.1 ** -2.02 * np.eye(3),
                               rtol=1e-13)
    # J = 1: the day-0 swelling pressure -alpha1
    assert pg_cauchy_point(np.eye(3), ALPHA1, ALPHA2)[0, 0] == -0.046


def _energy_stress_fd(W, Fe, h=1e-6):
    """T = J^-1 dW/dFe Fe^T with dW/dFe by central differences."""
    dW = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Fp, Fm = Fe.copy(), Fe.copy()
            Fp[i, j] += h
            Fm[i, j] -= h
            dW[i, j] = (W(Fp) - W(Fm)) / (2 * h)
    return dW @ Fe.T / np.linalg.det(Fe)


def test_stress_from_energy(rng):
    n_checked = 0
    for _ in range(12):
        Fe = HC0 @ (np.eye(3) + 0.12 * rng.standard_normal((3, 3)))
        if np.linalg.det(Fe) < 0.3:
            continue
        Tc = col_cauchy_point(Fe, MU, DIRS, MODS)
        Tc_W = _energy_stress_fd(lambda X: ref.col_energy_np(X, MU, DIRS, MODS), Fe)
        assert np.abs(Tc - Tc_W).max() < 1e-7 * np.abs(Tc).max()
        Tp = pg_cauchy_point(Fe, ALPHA1, ALPHA2)
        Tp_W = _energy_stress_fd(lambda X: ref.pg_energy_np(X, ALPHA1, ALPHA2), Fe)
        assert np.abs(Tp - Tp_W).max() < 1e-7 * np.abs(Tp).max()
        n_checked += 1
    assert n_checked >= 8


def test_fiber_table_geometry():
    d, m = fiber_table(1.0, 2.0, 3.0, 4.0, 45.0, 35.0, 35.0)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_array_equal(m, [1, 2, 3, 4, 4, 4, 4, 4, 4])
    np.testing.assert_array_equal(d[:3], np.eye(3))
    c35, s35 = np.cos(np.radians(35)), np.sin(np.radians(35))
    np.testing.assert_allclose(d[3], [np.sqrt(0.5), np.sqrt(0.5), 0], atol=1e-15)   # E+12
    np.testing.assert_allclose(d[4], [np.sqrt(0.5), -np.sqrt(0.5), 0], atol=1e-15)  # E-12
    np.testing.assert_allclose(d[5], [c35, 0, s35], atol=1e-15)                     # E+13
    np.testing.assert_allclose(d[6], [c35, 0, -s35], atol=1e-15)                    # E-13
    np.testing.assert_allclose(d[7], [0, c35, s35], atol=1e-15)                     # E+23
    np.testing.assert_allclose(d[8], [0, c35, -s35], atol=1e-15)                    # E-23
