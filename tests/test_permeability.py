"""Permeability laws: exponential (paper default) and Holmes-Mow Eq. (6) as printed."""


import numpy as np
import pytest

from cgfem.constitutive.permeability import (
    LAW_CODES,
    LAW_EXPONENTIAL,
    LAW_HOLMES_MOW,
    permeability,
    permeability_scalar,
)


from reference import kernels_np as ref  # noqa: E402  (tests/ is on pytest's pythonpath)

PHI_S0 = 1.0 - 0.886            # Table 2: solid = 1 - water
E0 = (1.0 - PHI_S0) / PHI_S0    # 7.772
K0 = 2.46e-15 * 1e12            # 2.46e-3 mm^2/(MPa s)
M = 8.88
LAWS = [LAW_EXPONENTIAL, LAW_HOLMES_MOW]


def run(J, phi, law):
    J = np.ascontiguousarray(J, dtype=float)
    k = np.empty_like(J)
    dk = np.empty_like(J)
    st = np.empty(J.shape, dtype=np.int8)
    permeability(J, np.ascontiguousarray(phi, dtype=float), law, K0, M, E0, k, dk, st)
    return k, dk, st


def test_law_codes():
    assert LAW_CODES == {"exponential": 0, "holmes_mow": 1}


@pytest.mark.parametrize("law", LAWS)
def test_k0_at_reference_void_ratio(law):
    # day 0, J = 1: e = 1/phi_s0 - 1 = e0 exactly
    k, dk = permeability_scalar(1.0, PHI_S0, law, K0, M, E0)
    assert k == pytest.approx(K0, rel=1e-14)
    # after growth (phi_s_ref = 0.13) the void ratio e0 is reached at J = phi_s_ref (1 + e0)
    k, _ = permeability_scalar(0.13 * (1 + E0), 0.13, law, K0, M, E0)
    assert k == pytest.approx(K0, rel=1e-14)


@pytest.mark.parametrize("law", LAWS)
def test_kernel_matches_twin_and_scalar(law):
    rng = np.random.default_rng(3)
    phi = rng.uniform(0.1, 0.16, 20)
    J = rng.uniform(0.4, 1.3, (20, 8))
    k, dk, st = run(J, phi, law)
    assert not st.any()
    k_ref = ref.permeability_np(J, phi, law, K0, M, E0)
    np.testing.assert_allclose(k, k_ref, rtol=1e-13)
    for e in range(3):
        for q in range(8):
            assert (k[e, q], dk[e, q]) == permeability_scalar(J[e, q], phi[e], law, K0, M, E0)


@pytest.mark.parametrize("law", LAWS)
def test_dkdJ_matches_central_differences(law):
    rng = np.random.default_rng(4)
    phi = rng.uniform(0.1, 0.16, 10)
    J = rng.uniform(0.4, 1.3, (10, 4))
    h = 1e-6
    k, dk, _ = run(J, phi, law)
    kp, _, _ = run(J + h, phi, law)
    km, _, _ = run(J - h, phi, law)
    np.testing.assert_allclose(dk, (kp - km) / (2 * h), rtol=1e-7)


def test_holmes_mow_reproduces_printed_formula():
    # Eq. (6): k = k0 (e/e0)^2 exp(M/2 [((1+e)/(1+e0))^2 - 1]) with e = J/phi_s_ref - 1
    for J, phi in [(0.58, PHI_S0), (0.8, 0.12), (1.2, 0.13)]:
        e = J / phi - 1
        printed = K0 * (e / E0) ** 2 * np.exp(M / 2 * (((1 + e) / (1 + E0)) ** 2 - 1))
        k, _ = permeability_scalar(J, phi, LAW_HOLMES_MOW, K0, M, E0)
        assert k == pytest.approx(printed, rel=1e-14)
    # at day 0 this is FEBio's Holmes-Mow form k0 ((J - phi0)/(1 - phi0))^2 exp(M (J^2 - 1)/2)
    J = 0.75
    febio = K0 * ((J - PHI_S0) / (1 - PHI_S0)) ** 2 * np.exp(M * (J * J - 1) / 2)
    assert permeability_scalar(J, PHI_S0, LAW_HOLMES_MOW, K0, M, E0)[0] == pytest.approx(febio, rel=1e-13)


def test_exponential_log_slope():
    # k = k0 exp(M (e - e0)/(1 + e0)), de/dJ = 1/phi_s_ref  =>  d ln k/dJ = M / (phi_s_ref (1 + e0)),
    # which is exactly M at day 0 (phi_s0 (1 + e0) = 1): the Lai-Mow law k0 exp(M (J - 1)).
    for J, phi in [(0.6, PHI_S0), (1.0, PHI_S0), (0.9, 0.125), (1.1, 0.14)]:
        k, dk = permeability_scalar(J, phi, LAW_EXPONENTIAL, K0, M, E0)
        assert dk / k == pytest.approx(M / (phi * (1 + E0)), rel=1e-14)
    for J in (0.6, 0.9, 1.1):
        k, dk = permeability_scalar(J, PHI_S0, LAW_EXPONENTIAL, K0, M, E0)
        assert dk / k == pytest.approx(M, rel=1e-13)
        assert k == pytest.approx(K0 * np.exp(M * (J - 1)), rel=1e-13)


@pytest.mark.parametrize("law", LAWS)
def test_pore_collapse_status(law):
    phi = np.array([0.114, 0.2])
    J = np.array([[0.114, 0.1, 0.5], [0.2, 0.25, -0.1]])
    k, dk, st = run(J, phi, law)
    assert st.tolist() == [[1, 1, 0], [1, 0, 1]]
    assert (k[st == 1] == 0).all() and (dk[st == 1] == 0).all()
    assert (k[st == 0] > 0).all()
    assert permeability_scalar(0.05, 0.114, law, K0, M, E0) == (0.0, 0.0)
