"""Plain NumPy twins of the constitutive kernels, written from the paper's equations, not from the
numba code.

* Stresses are computed literally from Eqs. (A2)-(A6): structural tensors M_a = a (x) a,
  T^c = J^-1 mu (B - I) + J^-1 F_e {sum k_a (lambda_a^2 - 1)^2 H(lambda_a - 1) M_a} F_e^T.
* P = J T F^-T from those Cauchy stresses (no closed-form PK1).
* The tangent A = dP/dF is obtained by complex-step differentiation of that P (exact to round-off,
  independent of the hand-derived tangent). All functions accept complex input for this reason;
  the Heaviside switch is evaluated on the real part.
* Eigenvalues by np.linalg.eigvalsh; permeability from the formulas in e (Eq. 6 and exponential).
"""

import numpy as np

I3 = np.eye(3)


def structural_tensors(fib_dir):
    """M_a = a (x) a, (n, 3, 3)."""
    d = np.asarray(fib_dir)
    return np.einsum("ai,aj->aij", d, d)


def pg_cauchy_np(Fe, alpha1, alpha2):
    """Eq. (A2): T^p = -alpha1 (J_e^p)^-alpha2 I; Fe (..., 3, 3)."""
    J = np.linalg.det(Fe)
    return (-alpha1 * J ** (-alpha2))[..., None, None] * I3


def col_cauchy_np(Fe, mu, fib_dir, fib_mod):
    """Eqs. (A3)-(A6) for Fe (..., 3, 3)."""
    J = np.linalg.det(Fe)
    B = Fe @ np.swapaxes(Fe, -1, -2)
    T_iso = mu * (B - I3) / J[..., None, None]
    C = np.swapaxes(Fe, -1, -2) @ Fe
    M = structural_tensors(fib_dir)                              # (n, 3, 3)
    lam2 = np.einsum("...ij,aij->...a", C, M)                    # lambda_a^2 = a . C a = C : M_a
    active = (np.real(lam2) > 1.0).astype(float)                 # H(lambda_a - 1)
    inner = np.einsum("a,...a,aij->...ij", np.asarray(fib_mod), active * (lam2 - 1.0) ** 2, M)
    T_ani = Fe @ inner @ np.swapaxes(Fe, -1, -2) / J[..., None, None]
    return T_iso + T_ani


def _per_point(H, F):
    """Broadcast per-element H (nel, 3, 3) against F (nel, nqp, 3, 3)."""
    return np.broadcast_to(H[:, None], F.shape)


def solid_cauchy_np(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod):
    """T^s = T^p(F Hp) + T^c(F Hc), F (nel, nqp, 3, 3), H (nel, 3, 3)."""
    return (pg_cauchy_np(F @ _per_point(Hp, F), alpha1, alpha2)
            + col_cauchy_np(F @ _per_point(Hc, F), mu, fib_dir, fib_mod))


def solid_pk1_np(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod):
    """P = J T^s F^-T (first Piola-Kirchhoff relative to the FE reference)."""
    T = solid_cauchy_np(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod)
    J = np.linalg.det(F)
    return J[..., None, None] * T @ np.swapaxes(np.linalg.inv(F), -1, -2)


def solid_pk1_tangent_np(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, h=1e-30):
    """(P, A) with A[..., i, J, k, L] = dP_iJ/dF_kL by complex step: Im P(F + i h E_kL) / h."""
    F = np.asarray(F, dtype=float)
    P = solid_pk1_np(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod)
    A = np.empty(F.shape[:-2] + (3, 3, 3, 3))
    for k in range(3):
        for L in range(3):
            Fc = F.astype(complex)
            Fc[..., k, L] += 1j * h
            A[..., k, L] = np.imag(solid_pk1_np(Fc, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod)) / h
    return P, A


def col_energy_np(Fe, mu, fib_dir, fib_mod):
    """W^c = mu/2 (I1 - 3) - mu ln J + sum_a (k_a/6) (I4_a - 1)^3 H(I4_a - 1), per unit kappa_0^c volume."""
    Fe = np.asarray(Fe)
    C = Fe.T @ Fe
    J = np.linalg.det(Fe)
    I4 = np.einsum("ai,ij,aj->a", fib_dir, C, fib_dir)
    fib = np.sum(np.asarray(fib_mod) / 6.0 * np.where(I4 > 1.0, (I4 - 1.0) ** 3, 0.0))
    return 0.5 * mu * (np.trace(C) - 3.0) - mu * np.log(J) + fib


def pg_energy_np(Fe, alpha1, alpha2):
    """W^p(J) with dW/dJ = -alpha1 J^-alpha2: W = -alpha1 J^(1 - alpha2)/(1 - alpha2) (alpha2 != 1)."""
    J = np.linalg.det(np.asarray(Fe))
    return -alpha1 * J ** (1.0 - alpha2) / (1.0 - alpha2)


def principal_stresses_np(T):
    return np.linalg.eigvalsh(0.5 * (T + np.swapaxes(T, -1, -2)))


def tresca_np(T, half=False):
    w = principal_stresses_np(T)
    return (0.5 if half else 1.0) * (w[..., -1] - w[..., 0])


def permeability_np(J, phi_s_ref, law, k0, M, e0):
    """k (nel, nqp) from e = J/phi_s_ref - 1; NaN where e <= 0 (pore collapse)."""
    J = np.asarray(J, dtype=float)
    e = J / np.asarray(phi_s_ref, dtype=float)[:, None] - 1.0
    if law == 0:      # exponential (Lai-Mow type)
        k = k0 * np.exp(M * (e - e0) / (1.0 + e0))
    elif law == 1:    # Eq. (6) as printed
        k = k0 * (e / e0) ** 2 * np.exp(M / 2.0 * (((1.0 + e) / (1.0 + e0)) ** 2 - 1.0))
    else:
        raise ValueError(law)
    return np.where(e > 0.0, k, np.nan)
