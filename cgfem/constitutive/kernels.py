"""Numba kernels of the solid-matrix stress (Appendix Eqs. A2-A6) at quadrature points.

Units MPa. Layout (docs/DEV_CONTRACT.md): F (nel, nqp, 3, 3) is the total deformation gradient
from the FE reference (the day-0 stress-free mesh); Hp, Hc (nel, 3, 3) are per-element tensors with
F_e^p = F Hp and F_e^c = F Hc (day 0: Hp = I, Hc = F0c). Every array is C-contiguous float64, status
arrays are int8 (0 ok, 1 det F <= 0; the outputs at such points are NaN). Hp and Hc must have
positive determinants.

Closed forms used (derivation in docs/theory.md, "Constitutive kernels"), with J = det F,
G = Hc Hc^T, b_a = Hc a, u_a = F b_a, I4_a = |u_a|^2 = lambda_a^2 (stretch of family a in F_e^c):

    P   = J T^s F^-T = c_p F^-T + (1/det Hc) [ mu (F G - F^-T) + sum_a k_a f_a u_a (x) b_a ]
    c_p = -alpha1 (det Hp)^-alpha2 J^(1 - alpha2),   f_a = (I4_a - 1)^2 H(I4_a - 1)
    A_iJkL = dP_iJ/dF_kL
           = c_p (1 - alpha2) Finv_Ji Finv_Lk + (mu/det Hc - c_p) Finv_Jk Finv_Li
             + delta_ik (1/det Hc) [ mu G_LJ + sum_a k_a f_a b_aL b_aJ ]
             + (1/det Hc) sum_a 4 k_a (I4_a - 1) H(I4_a - 1) u_ai b_aJ u_ak b_aL

The point functions are plain njit functions usable from other njit code (growth routine).
Note (numba documentation, "Cache invalidation"): numba's cache of a function in another module that calls
these is not invalidated when this file changes; run `make clean-numba` after editing it.
"""

import numpy as np
from numba import njit, prange

# ----------------------------------------------------------------------------- 3x3 helpers


@njit(cache=True)
def det3(a):
    """Determinant of a 3x3 array."""
    return (a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1])
            - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
            + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]))


@njit(cache=True)
def inv3(a, out):
    """Write a^-1 into out (3, 3) and return det a (out is garbage if det a == 0)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    if det == 0.0:
        return det
    r = 1.0 / det
    out[0, 0] = c00 * r
    out[1, 0] = c01 * r
    out[2, 0] = c02 * r
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * r
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * r
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * r
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * r
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * r
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * r
    return det


@njit(cache=True)
def matmul3(a, b, out):
    """out = a @ b for 3x3 arrays (out must not alias a or b)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@njit(cache=True, inline="always")
def fibre_image(F, v, a):
    """(u, |u|^2) with u = F v[a] (3-tuple): the image of fibre direction a and its squared
    stretch I4 (inlined: called per fibre family and point)."""
    u = (F[0, 0] * v[a, 0] + F[0, 1] * v[a, 1] + F[0, 2] * v[a, 2],
         F[1, 0] * v[a, 0] + F[1, 1] * v[a, 1] + F[1, 2] * v[a, 2],
         F[2, 0] * v[a, 0] + F[2, 1] * v[a, 1] + F[2, 2] * v[a, 2])
    return u, u[0] * u[0] + u[1] * u[1] + u[2] * u[2]


# ----------------------------------------------------------------------------- Cauchy stress


@njit(cache=True)
def pg_cauchy_into(Fe, alpha1, alpha2, out):
    """PG partial Cauchy stress, Eq. (A2): out = -alpha1 (det Fe)^-alpha2 I [MPa].

    Returns status 0, or 1 (out = NaN) if det Fe <= 0.
    """
    J = det3(Fe)
    if not J > 0.0:
        out[:, :] = np.nan
        return 1
    s = -alpha1 * J ** (-alpha2)
    for i in range(3):
        for j in range(3):
            out[i, j] = s if i == j else 0.0
    return 0


@njit(cache=True)
def col_cauchy_into(Fe, mu, fib_dir, fib_mod, out):
    """COL partial Cauchy stress, Eqs. (A3)-(A6), written into out [MPa].

    T^c = J_e^-1 { mu (B_e - I) + sum_a k_a (lambda_a^2 - 1)^2 H(lambda_a - 1) (Fe a) (x) (Fe a) },
    lambda_a^2 = a . C_e a. Returns status 0, or 1 (out = NaN) if det Fe <= 0.
    """
    J = det3(Fe)
    if not J > 0.0:
        out[:, :] = np.nan
        return 1
    for i in range(3):
        for j in range(i, 3):
            bij = Fe[i, 0] * Fe[j, 0] + Fe[i, 1] * Fe[j, 1] + Fe[i, 2] * Fe[j, 2]
            out[i, j] = mu * (bij - (1.0 if i == j else 0.0))
    for a in range(fib_dir.shape[0]):
        u, I4 = fibre_image(Fe, fib_dir, a)
        if I4 > 1.0:
            f = fib_mod[a] * (I4 - 1.0) * (I4 - 1.0)
            for i in range(3):
                for j in range(i, 3):
                    out[i, j] += f * u[i] * u[j]
    r = 1.0 / J
    for i in range(3):
        for j in range(i, 3):
            out[i, j] *= r
            out[j, i] = out[i, j]
    return 0


@njit(cache=True)
def pg_cauchy_point(Fe, alpha1, alpha2):
    """PG partial Cauchy stress (3, 3) for the elastic tensor Fe = F_e^p, Eq. (A2) [MPa]."""
    out = np.empty((3, 3))
    pg_cauchy_into(Fe, alpha1, alpha2, out)
    return out


@njit(cache=True)
def col_cauchy_point(Fe, mu, fib_dir, fib_mod):
    """COL partial Cauchy stress (3, 3) for the elastic tensor Fe = F_e^c, Eqs. (A3)-(A6) [MPa]."""
    out = np.empty((3, 3))
    col_cauchy_into(Fe, mu, fib_dir, fib_mod, out)
    return out


@njit(cache=True, parallel=True)
def solid_cauchy(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, T, status):
    """Total solid-matrix Cauchy stress T^s = T^p(F Hp) + T^c(F Hc) into T (nel, nqp, 3, 3) [MPa]."""
    nel, nqp = F.shape[0], F.shape[1]
    for e in prange(nel):
        Fe = np.empty((3, 3))
        Tc = np.empty((3, 3))
        for q in range(nqp):
            matmul3(F[e, q], Hp[e], Fe)
            s = pg_cauchy_into(Fe, alpha1, alpha2, T[e, q])
            matmul3(F[e, q], Hc[e], Fe)
            s2 = col_cauchy_into(Fe, mu, fib_dir, fib_mod, Tc)
            if s != 0 or s2 != 0 or not det3(F[e, q]) > 0.0:
                status[e, q] = 1
                T[e, q, :, :] = np.nan
            else:
                status[e, q] = 0
                for i in range(3):
                    for j in range(3):
                        T[e, q, i, j] += Tc[i, j]


# ----------------------------------------------------------------------------- PK1 and tangent


@njit(cache=True)
def element_setup(Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, G, b, kb):
    """Per-element constants for `pk1_point`.

    Writes G = Hc Hc^T, b[a] = Hc fib_dir[a], kb[a] = fib_mod[a]/det Hc; returns
    (pgc, mu_c) = (-alpha1 (det Hp)^-alpha2, mu/det Hc).
    """
    dHp = det3(Hp)
    dHc = det3(Hc)
    for i in range(3):
        for j in range(3):
            G[i, j] = Hc[i, 0] * Hc[j, 0] + Hc[i, 1] * Hc[j, 1] + Hc[i, 2] * Hc[j, 2]
    for a in range(fib_dir.shape[0]):
        for i in range(3):
            b[a, i] = Hc[i, 0] * fib_dir[a, 0] + Hc[i, 1] * fib_dir[a, 1] + Hc[i, 2] * fib_dir[a, 2]
        kb[a] = fib_mod[a] / dHc
    return -alpha1 * dHp ** (-alpha2), mu / dHc


@njit(cache=True)
def pk1_point(F, pgc, alpha2, mu_c, G, b, kb, P, A, want_A, Finv, S):
    """First Piola-Kirchhoff stress P (3, 3) and, if want_A, A (3, 3, 3, 3) = dP/dF at one point.

    Constants from `element_setup`; Finv (3, 3) and S (3, 3) are work arrays. Returns status
    (0 ok, 1 det F <= 0 with P, A = NaN). See the module docstring for the formulas.
    """
    J = inv3(F, Finv)
    if not J > 0.0:
        P[:, :] = np.nan
        if want_A:
            A[:, :, :, :] = np.nan
        return 1
    cp = pgc * J ** (1.0 - alpha2)
    for i in range(3):
        for j in range(3):
            fg = F[i, 0] * G[0, j] + F[i, 1] * G[1, j] + F[i, 2] * G[2, j]
            P[i, j] = (cp - mu_c) * Finv[j, i] + mu_c * fg
            S[i, j] = mu_c * G[i, j]
    if want_A:
        c1 = cp * (1.0 - alpha2)
        c2 = mu_c - cp
        for i in range(3):
            for j in range(3):
                fji = Finv[j, i]
                for k in range(3):
                    fjk = Finv[j, k]
                    for l in range(3):
                        A[i, j, k, l] = c1 * fji * Finv[l, k] + c2 * fjk * Finv[l, i]
    for a in range(b.shape[0]):
        b0, b1, b2 = b[a, 0], b[a, 1], b[a, 2]
        u0 = F[0, 0] * b0 + F[0, 1] * b1 + F[0, 2] * b2
        u1 = F[1, 0] * b0 + F[1, 1] * b1 + F[1, 2] * b2
        u2 = F[2, 0] * b0 + F[2, 1] * b1 + F[2, 2] * b2
        d = u0 * u0 + u1 * u1 + u2 * u2 - 1.0
        if d > 0.0:
            f = kb[a] * d * d
            P[0, 0] += f * u0 * b0
            P[0, 1] += f * u0 * b1
            P[0, 2] += f * u0 * b2
            P[1, 0] += f * u1 * b0
            P[1, 1] += f * u1 * b1
            P[1, 2] += f * u1 * b2
            P[2, 0] += f * u2 * b0
            P[2, 1] += f * u2 * b1
            P[2, 2] += f * u2 * b2
            if want_A:
                for i in range(3):
                    for j in range(3):
                        S[i, j] += f * b[a, i] * b[a, j]
                g = 4.0 * kb[a] * d
                for i in range(3):
                    ui = u0 if i == 0 else (u1 if i == 1 else u2)
                    for j in range(3):
                        w = g * ui * b[a, j]
                        A[i, j, 0, 0] += w * u0 * b0
                        A[i, j, 0, 1] += w * u0 * b1
                        A[i, j, 0, 2] += w * u0 * b2
                        A[i, j, 1, 0] += w * u1 * b0
                        A[i, j, 1, 1] += w * u1 * b1
                        A[i, j, 1, 2] += w * u1 * b2
                        A[i, j, 2, 0] += w * u2 * b0
                        A[i, j, 2, 1] += w * u2 * b1
                        A[i, j, 2, 2] += w * u2 * b2
    if want_A:
        # delta_ik [ mu G_LJ + sum_a k_a f_a b_aL b_aJ ] / det Hc   (S is symmetric)
        for i in range(3):
            for j in range(3):
                for l in range(3):
                    A[i, j, i, l] += S[l, j]
    return 0


@njit(cache=True)
def pk1_workspace(nf):
    """Scratch arrays of `element_setup` and `pk1_point` for nf fibre families:
    (G (3, 3), b (nf, 3), kb (nf,), Finv (3, 3), S (3, 3), P (3, 3), A (3, 3, 3, 3))."""
    return (np.empty((3, 3)), np.empty((nf, 3)), np.empty(nf), np.empty((3, 3)), np.empty((3, 3)),
            np.empty((3, 3)), np.empty((3, 3, 3, 3)))


#: elements per parallel task (scratch arrays are allocated once per task)
_CHUNK = 32


@njit(cache=True, parallel=True)
def _pk1_points(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, P, A, want_A, status):
    """P (and A if want_A) at every point into P[e, q], A[e, q]; status (nel, nqp)."""
    nel, nqp = F.shape[0], F.shape[1]
    for ch in prange((nel + _CHUNK - 1) // _CHUNK):
        G, b, kb, Finv, S, _, Aw = pk1_workspace(fib_dir.shape[0])
        for e in range(ch * _CHUNK, min(nel, (ch + 1) * _CHUNK)):
            pgc, mu_c = element_setup(Hp[e], Hc[e], alpha1, alpha2, mu, fib_dir, fib_mod, G, b, kb)
            for q in range(nqp):
                Aq = A[e, q] if want_A else Aw
                status[e, q] = pk1_point(F[e, q], pgc, alpha2, mu_c, G, b, kb, P[e, q], Aq, want_A,
                                         Finv, S)


@njit(cache=True)
def solid_pk1_tangent(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, P, A, status):
    """Solid-matrix PK1 stress P (nel, nqp, 3, 3) [MPa] relative to the FE reference and its exact
    tangent A[e, q, i, J, k, L] = dP_iJ/dF_kL (nel, nqp, 3, 3, 3, 3) [MPa]; status (nel, nqp) int8."""
    _pk1_points(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, P, A, True, status)


@njit(cache=True)
def solid_pk1(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, P, status):
    """Solid-matrix PK1 stress P (nel, nqp, 3, 3) [MPa] only (residual evaluation); status int8."""
    _pk1_points(F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, P, np.empty((0, 0, 3, 3, 3, 3)),
                False, status)


# ----------------------------------------------------------------------------- stress-free Newton


@njit(cache=True)
def _solve_dense(M, r, x):
    """x = M^-1 r by Gaussian elimination with partial pivoting (M, r are overwritten).

    Returns False if M is numerically singular."""
    n = r.shape[0]
    for c in range(n):
        p = c
        big = abs(M[c, c])
        for rr in range(c + 1, n):
            if abs(M[rr, c]) > big:
                big = abs(M[rr, c])
                p = rr
        if not big > 0.0:
            return False
        if p != c:
            for cc in range(n):
                t = M[c, cc]
                M[c, cc] = M[p, cc]
                M[p, cc] = t
            t = r[c]
            r[c] = r[p]
            r[p] = t
        for rr in range(c + 1, n):
            m = M[rr, c] / M[c, c]
            if m != 0.0:
                for cc in range(c, n):
                    M[rr, cc] -= m * M[c, cc]
                r[rr] -= m * r[c]
    for c in range(n - 1, -1, -1):
        s = r[c]
        for cc in range(c + 1, n):
            s -= M[c, cc] * x[cc]
        x[c] = s / M[c, c]
    return True


# Voigt-like ordering of the six symmetric unknowns / residual components.
_SYM_I = (0, 1, 2, 0, 0, 1)
_SYM_J = (0, 1, 2, 1, 2, 2)


@njit(cache=True)
def _sym_residual(U, pgc, alpha2, mu_c, G, b, kb, tp_fixed, P, A, want_A, Finv, S, Tm, r):
    """Cauchy stress Tm = J^-1 P U^T (the part that depends on U) and r = sym(Tm + tp_fixed I).

    Returns (status, max |r|)."""
    st = pk1_point(U, pgc, alpha2, mu_c, G, b, kb, P, A, want_A, Finv, S)
    if st != 0:
        return st, np.inf
    J = det3(U)
    for i in range(3):
        for j in range(3):
            Tm[i, j] = (P[i, 0] * U[j, 0] + P[i, 1] * U[j, 1] + P[i, 2] * U[j, 2]) / J
    rn = 0.0
    for m in range(6):
        i, j = _SYM_I[m], _SYM_J[m]
        r[m] = 0.5 * (Tm[i, j] + Tm[j, i]) + (tp_fixed if i == j else 0.0)
        if abs(r[m]) > rn:
            rn = abs(r[m])
    if not rn < np.inf:  # NaN or inf
        return 1, np.inf
    return 0, rn


@njit(cache=True)
def stress_free_newton(U0, Gp, Gc, pg_follows, alpha1, alpha2, mu, fib_dir, fib_mod, tol, max_iter):
    """Symmetric U such that the solid stress vanishes, by Newton with the exact tangent.

    pg_follows=True:  T^p(U Gp) + T^c(U Gc) = 0   (growth routine: U = delta F, Gx = dFg^-1 F0^x)
    pg_follows=False: T^p(Gp)   + T^c(U Gc) = 0   (PG held fixed; day-0 COL prestretch)
    Unknowns: the six components of symmetric U, starting from U0; residual: the six components of
    the Cauchy stress [MPa]; converged when max |T| <= tol. Backtracking halves the step until
    max |T| decreases. Returns (U (3, 3), iterations, converged).
    """
    G, b, kb, Finv, S, P, A = pk1_workspace(fib_dir.shape[0])
    Tm = np.empty((3, 3))
    r = np.empty(6)
    Jac = np.empty((6, 6))
    dx = np.empty(6)
    U = np.empty((3, 3))
    Ut = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            U[i, j] = 0.5 * (U0[i, j] + U0[j, i])
    pgc, mu_c = element_setup(Gp, Gc, alpha1, alpha2, mu, fib_dir, fib_mod, G, b, kb)
    tp_fixed = 0.0
    if not pg_follows:
        Jp = det3(Gp)
        if not Jp > 0.0:
            return U, 0, False
        tp_fixed = -alpha1 * Jp ** (-alpha2)
        pgc = 0.0
    st, rn = _sym_residual(U, pgc, alpha2, mu_c, G, b, kb, tp_fixed, P, A, True, Finv, S, Tm, r)
    if st != 0:
        return U, 0, False
    for it in range(max_iter + 1):
        if rn <= tol:
            return U, it, True
        if it == max_iter:
            break
        # Jacobian dT_ij/dU_kl = J^-1 (A_iMkl U_jM + P_il delta_jk) - Tm_ij Uinv_lk, contracted with
        # the symmetric unit perturbation E_n (ones at (k, l) and (l, k)).
        J = det3(U)
        for m in range(6):
            i, j = _SYM_I[m], _SYM_J[m]
            for n in range(6):
                k0, l0 = _SYM_I[n], _SYM_J[n]
                acc = 0.0
                for rep in range(2):
                    if rep == 1 and k0 == l0:
                        break
                    k = k0 if rep == 0 else l0
                    l = l0 if rep == 0 else k0
                    # dT_ij and dT_ji (residual uses the symmetric part)
                    dij = (A[i, 0, k, l] * U[j, 0] + A[i, 1, k, l] * U[j, 1] + A[i, 2, k, l] * U[j, 2]
                           + (P[i, l] if j == k else 0.0)) / J - Tm[i, j] * Finv[l, k]
                    dji = (A[j, 0, k, l] * U[i, 0] + A[j, 1, k, l] * U[i, 1] + A[j, 2, k, l] * U[i, 2]
                           + (P[j, l] if i == k else 0.0)) / J - Tm[j, i] * Finv[l, k]
                    acc += 0.5 * (dij + dji)
                Jac[m, n] = acc
        for m in range(6):
            dx[m] = -r[m]
        rhs = dx.copy()
        if not _solve_dense(Jac, rhs, dx):
            return U, it, False
        step = 1.0
        accepted = False
        for _ in range(40):
            for i in range(3):
                for j in range(3):
                    Ut[i, j] = U[i, j]
            for n in range(6):
                k, l = _SYM_I[n], _SYM_J[n]
                Ut[k, l] += step * dx[n]
                if k != l:
                    Ut[l, k] += step * dx[n]
            st, rn_t = _sym_residual(Ut, pgc, alpha2, mu_c, G, b, kb, tp_fixed, P, A, True, Finv, S, Tm, r)
            if st == 0 and rn_t < rn:
                accepted = True
                break
            step *= 0.5
        if not accepted:
            # restore the state at U (P, A, Tm, r were overwritten by the trials)
            _sym_residual(U, pgc, alpha2, mu_c, G, b, kb, tp_fixed, P, A, True, Finv, S, Tm, r)
            return U, it, rn <= tol
        for i in range(3):
            for j in range(3):
                U[i, j] = Ut[i, j]
        rn = rn_t
    return U, max_iter, False


@njit(cache=True)
def stress_free_stretch(Gp, Gc, alpha1, alpha2, mu, fib_dir, fib_mod, tol, max_iter):
    """Symmetric U with T^p(U Gp) + T^c(U Gc) = 0, Newton from U = I (growth routine, Eqs. 13-14:
    U = delta F, Gp = dFg^p^-1 F0^p, Gc = dFg^c^-1 F0^c). Returns (U, iterations, converged)."""
    return stress_free_newton(np.eye(3), Gp, Gc, True, alpha1, alpha2, mu, fib_dir, fib_mod, tol, max_iter)


@njit(cache=True)
def collagen_balance_stretch(Fep, Gc, alpha1, alpha2, mu, fib_dir, fib_mod, tol, max_iter):
    """Symmetric U with T^p(Fep) + T^c(U Gc) = 0 (PG elastic tensor held fixed), Newton from U = I.
    Day-0 COL prestretch: Fep = I, Gc = I, F0c = U. Returns (U, iterations, converged)."""
    return stress_free_newton(np.eye(3), Fep, Gc, False, alpha1, alpha2, mu, fib_dir, fib_mod, tol, max_iter)


# ----------------------------------------------------------------------------- principal stresses


@njit(cache=True)
def eigvalsh3(T, a, w):
    """Ascending eigenvalues of sym(T) into w (3,) by cyclic Jacobi rotations; a (3, 3) is work."""
    for i in range(3):
        for j in range(3):
            a[i, j] = 0.5 * (T[i, j] + T[j, i])
    scale = 0.0
    for i in range(3):
        for j in range(3):
            scale += a[i, j] * a[i, j]
    for sweep in range(60):
        off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
        if off <= 1e-36 * scale or off == 0.0:
            break
        for pq in range(3):
            p = 0 if pq < 2 else 1
            q = 1 if pq == 0 else 2
            apq = a[p, q]
            if apq == 0.0:
                continue
            theta = (a[q, q] - a[p, p]) / (2.0 * apq)
            if abs(theta) > 1e150:
                t = 0.5 / theta
            else:
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
            c = 1.0 / np.sqrt(t * t + 1.0)
            s = t * c
            rr = 3 - p - q
            arp = a[rr, p]
            arq = a[rr, q]
            a[rr, p] = c * arp - s * arq
            a[p, rr] = a[rr, p]
            a[rr, q] = s * arp + c * arq
            a[q, rr] = a[rr, q]
            a[p, p] -= t * apq
            a[q, q] += t * apq
            a[p, q] = 0.0
            a[q, p] = 0.0
    x0, x1, x2 = a[0, 0], a[1, 1], a[2, 2]
    if x0 > x1:
        x0, x1 = x1, x0
    if x1 > x2:
        x1, x2 = x2, x1
    if x0 > x1:
        x0, x1 = x1, x0
    w[0] = x0
    w[1] = x1
    w[2] = x2


@njit(cache=True, parallel=True)
def principal_stresses(T, out):
    """Principal values (nel, nqp, 3), ascending, of the symmetric tensors T (nel, nqp, 3, 3)."""
    nel, nqp = T.shape[0], T.shape[1]
    for e in prange(nel):
        a = np.empty((3, 3))
        for q in range(nqp):
            eigvalsh3(T[e, q], a, out[e, q])


@njit(cache=True, parallel=True)
def tresca(T, half, out):
    """Tresca stress (nel, nqp): sigma_max - sigma_min of T (nel, nqp, 3, 3), or half of it if half
    (the maximum shear stress). docs/theory.md §1 uses the full difference."""
    nel, nqp = T.shape[0], T.shape[1]
    fac = 0.5 if half else 1.0
    for e in prange(nel):
        a = np.empty((3, 3))
        w = np.empty(3)
        for q in range(nqp):
            eigvalsh3(T[e, q], a, w)
            out[e, q] = fac * (w[2] - w[0])
