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


# ----------------------------------------------------------------------------- u-p element form
def virtual_gradients_3d_np(dN):
    """Dense virtual deformation gradients B (nel, nqp, 3 nen, 3, 3) of the 3D displacement dofs
    (node-major, component c = x, y, z): a unit displacement of node a along e_c gives
    dF = e_c (x) Grad N_a."""
    nel, nqp, nen, _ = dN.shape
    B = np.zeros((nel, nqp, nen, 3, 3, 3))
    for c in range(3):
        B[:, :, :, c, c, :] = dN
    return B.reshape(nel, nqp, 3 * nen, 3, 3)


def virtual_gradients_axi_np(dN, Nq, Rq):
    """Dense virtual deformation gradients (nel, nqp, 2 nen, 3, 3) of the axisymmetric dofs
    (u_r, u_z) per node in the cylindrical frame (r, theta, z): grad u of u = N_a e_r is
    [[dN_a/dR, 0, dN_a/dZ], [0, N_a / R, 0], [0, 0, 0]] (the hoop stretch r / R), of u = N_a e_z
    [[0, 0, 0], [0, 0, 0], [dN_a/dR, 0, dN_a/dZ]]. dN (nel, nqp, nen, 3) in (R, theta, Z)."""
    nel, nqp, nen, _ = dN.shape
    B = np.zeros((nel, nqp, nen, 2, 3, 3))
    B[:, :, :, 0, 0, 0] = dN[..., 0]
    B[:, :, :, 0, 0, 2] = dN[..., 2]
    B[:, :, :, 0, 1, 1] = Nq[None, :, :] / Rq[:, :, None]
    B[:, :, :, 1, 2, 0] = dN[..., 0]
    B[:, :, :, 1, 2, 2] = dN[..., 2]
    return B.reshape(nel, nqp, 2 * nen, 3, 3)


def _inv_T(F):
    return np.swapaxes(np.linalg.inv(F), -1, -2)


def _complex_step(fun, F, h=1e-30):
    """d fun / dF (..., out..., 3, 3) by complex step, fun analytic in F."""
    cols = []
    for k in range(3):
        for L in range(3):
            Fc = F.astype(complex)
            Fc[..., k, L] += 1j * h
            cols.append(np.imag(fun(Fc)) / h)
    d = np.stack(cols, axis=-1)
    return d.reshape(d.shape[:-1] + (3, 3))


def up_element_np(B, dN, Nq, dV, F, P, A, pe, k, dk, Jn, c_mass, s_darcy):
    """Blocks of the u-p element residual and tangent, literally from the weak form
    (docs/theory.md, "Biphasic formulation"):

        R_u[m] = sum_q (P - p J F^-T) : B_m dV
        R_p[a] = sum_q [ -c_m (J - J_n) N_a - s Grad N_a . J k(J) C^-1 Grad p ] dV

    with the displacement dofs entering only through F (dF/du_m = B_m) and the pressure through p
    and Grad p. The solid part dP/dF = A is given; the derivatives of the pressure and Darcy terms
    by F are taken by complex step, k(J) linearised as k + dk (J - J_q). Returns
    (R_u (nel, nu), R_p (nel, nen), K_uu, K_up, K_pu, K_pp)."""
    J = np.linalg.det(F)
    p = np.einsum("qa,ea->eq", Nq, pe)
    G = np.einsum("eqaI,ea->eqI", dN, pe)

    def pressure_stress(Fc):
        return -(p * np.linalg.det(Fc))[..., None, None] * _inv_T(Fc)

    def flow(Fc):                      # pressure-row integrand (nel, nqp, nen) per unit weight
        Jc = np.linalg.det(Fc)
        kc = k + dk * (Jc - J)
        Fi = np.linalg.inv(Fc)
        K = (Jc * kc)[..., None, None] * (Fi @ np.swapaxes(Fi, -1, -2))
        flux = np.einsum("eqaI,eqIJ,eqJ->eqa", dN, K, G)
        return -c_mass * (Jc - Jn)[..., None] * Nq[None] - s_darcy * flux

    R_u = np.einsum("eqiJ,eqmiJ,eq->em", P + pressure_stress(F), B, dV)
    R_p = np.einsum("eqa,eq->ea", flow(F), dV)
    At = A + _complex_step(pressure_stress, F)
    K_uu = np.einsum("eqmiJ,eqiJkL,eqnkL,eq->emn", B, At, B, dV, optimize=True)
    dJ = J[..., None, None] * _inv_T(F)                     # d J / d F
    K_up = -np.einsum("eqiJ,eqmiJ,qb,eq->emb", dJ, B, Nq, dV, optimize=True)
    K_pu = np.einsum("eqakL,eqnkL,eq->ean", _complex_step(flow, F), B, dV, optimize=True)
    Fi = np.linalg.inv(F)
    Kr = (J * k)[..., None, None] * (Fi @ np.swapaxes(Fi, -1, -2))
    K_pp = -s_darcy * np.einsum("eqaI,eqIJ,eqbJ,eq->eab", dN, Kr, dN, dV, optimize=True)
    return R_u, R_p, K_uu, K_up, K_pu, K_pp
