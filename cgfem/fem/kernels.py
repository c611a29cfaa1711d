"""numba element kernels of the total-Lagrangian u-p mixture (equal-order trilinear u and p).

Residual, per element (dofs ordered node-major: 4a + c, c = 0..2 displacement, 3 pressure):

    R_u[a,i] = sum_q (P_iJ - p J F^-1_Ji) dN_a,J dV
    R_p[a]   = sum_q [ -c_m (J - J_n) N_a - s dN_a,I K_IJ dp/dX_J ] dV      (+ supply-face flux term)

with P the solid-matrix first Piola-Kirchhoff stress (from the constitutive kernels), K = J k C^-1 the
referential permeability, c_m = 1 and s = dt for a backward-Euler step, c_m = 0 and s = 1 for the
steady state. The tangent is the exact derivative (docs/theory.md, "Biphasic formulation").
Node rotations Q (local -> global columns) turn the displacement dofs of rim nodes into (radial,
tangential, axial) components so that the chamber wall is a plain dof constraint.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _inv3(F, out):
    a, b, c = F[0, 0], F[0, 1], F[0, 2]
    d, e, f = F[1, 0], F[1, 1], F[1, 2]
    g, h, i = F[2, 0], F[2, 1], F[2, 2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    inv = 1.0 / det
    out[0, 0] = (e * i - f * h) * inv
    out[0, 1] = (c * h - b * i) * inv
    out[0, 2] = (b * f - c * e) * inv
    out[1, 0] = (f * g - d * i) * inv
    out[1, 1] = (a * i - c * g) * inv
    out[1, 2] = (c * d - a * f) * inv
    out[2, 0] = (d * h - e * g) * inv
    out[2, 1] = (b * g - a * h) * inv
    out[2, 2] = (a * e - b * d) * inv
    return det


@njit(cache=True, parallel=True)
def deformation_gradient(dN, ue, F):
    """F = I + sum_a u_a (x) dN_a at every quadrature point; dN (nel,nqp,8,3), ue (nel,8,3)."""
    nel, nqp = dN.shape[0], dN.shape[1]
    for e in prange(nel):
        for q in range(nqp):
            for i in range(3):
                for J in range(3):
                    s = 1.0 if i == J else 0.0
                    for a in range(8):
                        s += ue[e, a, i] * dN[e, q, a, J]
                    F[e, q, i, J] = s


@njit(cache=True)
def _rotate_element(Ke, Re, Q):
    """In place: rows/cols of node a's displacement block -> local components (Q_a^T ... Q_b)."""
    n = Re.shape[0] // 4
    tmp = np.empty(3)
    for a in range(n):
        for c in range(Ke.shape[1]):
            for i in range(3):
                s = 0.0
                for j in range(3):
                    s += Q[a, j, i] * Ke[4 * a + j, c]
                tmp[i] = s
            for i in range(3):
                Ke[4 * a + i, c] = tmp[i]
        for i in range(3):
            s = 0.0
            for j in range(3):
                s += Q[a, j, i] * Re[4 * a + j]
            tmp[i] = s
        for i in range(3):
            Re[4 * a + i] = tmp[i]
    for b in range(n):
        for r in range(Ke.shape[0]):
            for k in range(3):
                s = 0.0
                for j in range(3):
                    s += Ke[r, 4 * b + j] * Q[b, j, k]
                tmp[k] = s
            for k in range(3):
                Ke[r, 4 * b + k] = tmp[k]


@njit(cache=True, parallel=True)
def biphasic_elements(dN, Nq, dV, F, P, A, pe, k, dkdJ, Jn, c_mass, s_darcy, Qrot, rotated,
                      with_tangent, Ke, Re):
    """Element residuals Re (nel,32) and tangents Ke (nel,32,32) of the u-p mixture.

    dN (nel,nqp,8,3) reference shape gradients, Nq (nqp,8) shape values, dV (nel,nqp) weights x detJ,
    F, P (nel,nqp,3,3), A (nel,nqp,3,3,3,3) = dP/dF, pe (nel,8) nodal pressure, k, dkdJ (nel,nqp)
    permeability mm^2/(MPa s) and its J-derivative, Jn (nel,nqp) J of the previous step,
    Qrot (nel,8,3,3) node rotations, rotated (nel,) bool.
    """
    nel, nqp = dN.shape[0], dN.shape[1]
    for e in prange(nel):
        Fi = np.empty((3, 3))
        At = np.empty((3, 3, 3, 3))
        Kr = np.empty((3, 3))
        G = np.empty(3)
        gx = np.empty(3)
        Figx = np.empty(3)
        gxa = np.empty((8, 3))
        Figxa = np.empty((8, 3))
        B = np.empty((3, 3, 3))
        ke = Ke[e]
        re = Re[e]
        ke[:, :] = 0.0
        re[:] = 0.0
        for q in range(nqp):
            w = dV[e, q]
            Fq = F[e, q]
            J = _inv3(Fq, Fi)
            p = 0.0
            for a in range(8):
                p += Nq[q, a] * pe[e, a]
            for I in range(3):
                s = 0.0
                for a in range(8):
                    s += pe[e, a] * dN[e, q, a, I]
                G[I] = s
            for i in range(3):
                s = 0.0
                for I in range(3):
                    s += Fi[I, i] * G[I]
                gx[i] = s
            for L in range(3):
                s = 0.0
                for i in range(3):
                    s += Fi[L, i] * gx[i]
                Figx[L] = s
            kq = k[e, q]
            for I in range(3):
                for Jj in range(3):
                    s = 0.0
                    for i in range(3):
                        s += Fi[I, i] * Fi[Jj, i]
                    Kr[I, Jj] = J * kq * s
            # ---- residual ----
            for a in range(8):
                for i in range(3):
                    s = 0.0
                    for Jj in range(3):
                        s += (P[e, q, i, Jj] - p * J * Fi[Jj, i]) * dN[e, q, a, Jj]
                    re[4 * a + i] += s * w
                flux = 0.0
                for I in range(3):
                    for Jj in range(3):
                        flux += dN[e, q, a, I] * Kr[I, Jj] * G[Jj]
                re[4 * a + 3] += (-c_mass * (J - Jn[e, q]) * Nq[q, a] - s_darcy * flux) * w
            if not with_tangent:
                continue
            # ---- effective solid tangent including the pressure term ----
            for i in range(3):
                for Jj in range(3):
                    for kk in range(3):
                        for L in range(3):
                            At[i, Jj, kk, L] = A[e, q, i, Jj, kk, L] - p * J * (
                                Fi[L, kk] * Fi[Jj, i] - Fi[L, i] * Fi[Jj, kk])
            for a in range(8):
                for kk in range(3):
                    s1 = 0.0
                    for I in range(3):
                        s1 += Fi[I, kk] * dN[e, q, a, I]
                    gxa[a, kk] = s1
                for L in range(3):
                    s1 = 0.0
                    for i in range(3):
                        s1 += Fi[L, i] * gxa[a, i]
                    Figxa[a, L] = s1
            kJ = J * (kq + J * dkdJ[e, q])
            for a in range(8):
                # B[i,k,L] = sum_J dN_a,J At[i,J,k,L]
                for i in range(3):
                    for kk in range(3):
                        for L in range(3):
                            s = 0.0
                            for Jj in range(3):
                                s += dN[e, q, a, Jj] * At[i, Jj, kk, L]
                            B[i, kk, L] = s
                gg = 0.0
                for i in range(3):
                    gg += gxa[a, i] * gx[i]
                for b in range(8):
                    for i in range(3):
                        for kk in range(3):
                            s = 0.0
                            for L in range(3):
                                s += B[i, kk, L] * dN[e, q, b, L]
                            ke[4 * a + i, 4 * b + kk] += s * w
                    for i in range(3):
                        s = 0.0
                        for Jj in range(3):
                            s += Fi[Jj, i] * dN[e, q, a, Jj]
                        ke[4 * a + i, 4 * b + 3] += -J * s * Nq[q, b] * w
                    s = 0.0
                    for I in range(3):
                        for Jj in range(3):
                            s += dN[e, q, a, I] * Kr[I, Jj] * dN[e, q, b, Jj]
                    ke[4 * a + 3, 4 * b + 3] += -s_darcy * s * w
                    for kk in range(3):
                        dmass = 0.0
                        ddarcy = 0.0
                        for L in range(3):
                            dJ = J * Fi[L, kk]
                            dmass += dJ * dN[e, q, b, L]
                            ddarcy += (kJ * Fi[L, kk] * gg
                                       - J * kq * (gxa[a, kk] * Figx[L] + gx[kk] * Figxa[a, L])
                                       ) * dN[e, q, b, L]
                        ke[4 * a + 3, 4 * b + kk] += (-c_mass * dmass * Nq[q, a]
                                                      - s_darcy * ddarcy) * w
        if rotated[e]:
            _rotate_element(ke, re, Qrot[e])


@njit(cache=True, parallel=True)
def supply_flux_facets(dN2, N2, dA, ue, velocity_scaled, current_area, Qrot, rotated, Kf, Rf):
    """Prescribed inflow on the (planar, axially held) supply face, per current or reference area.

    Contributes + s v a N_a dA0 to R_p, a = det(I_2 + grad_s u) the current/reference area ratio.
    dN2 (nf,nqp,4,2) in-plane reference gradients, N2 (nqp,4), dA (nf,nqp), ue (nf,4,3).
    Kf (nf,16,16), Rf (nf,16) are pseudo-element blocks in the element dof order.
    """
    nf, nqp = dN2.shape[0], dN2.shape[1]
    for f in prange(nf):
        kf = Kf[f]
        rf = Rf[f]
        kf[:, :] = 0.0
        rf[:] = 0.0
        for q in range(nqp):
            g00 = 0.0
            g01 = 0.0
            g10 = 0.0
            g11 = 0.0
            for a in range(4):
                g00 += ue[f, a, 0] * dN2[f, q, a, 0]
                g01 += ue[f, a, 0] * dN2[f, q, a, 1]
                g10 += ue[f, a, 1] * dN2[f, q, a, 0]
                g11 += ue[f, a, 1] * dN2[f, q, a, 1]
            if current_area:
                area = (1.0 + g00) * (1.0 + g11) - g01 * g10
            else:
                area = 1.0
            w = dA[f, q] * velocity_scaled
            for a in range(4):
                rf[4 * a + 3] += area * N2[q, a] * w
                if current_area:
                    for b in range(4):
                        # d area / d u_b: components x (0) and y (1)
                        dx = (1.0 + g11) * dN2[f, q, b, 0] - g10 * dN2[f, q, b, 1]
                        dy = (1.0 + g00) * dN2[f, q, b, 1] - g01 * dN2[f, q, b, 0]
                        kf[4 * a + 3, 4 * b + 0] += N2[q, a] * dx * w
                        kf[4 * a + 3, 4 * b + 1] += N2[q, a] * dy * w
        if rotated[f]:
            _rotate_element(kf, rf, Qrot[f])


@njit(cache=True)
def scatter(blocks, pos, data):
    """data[pos[e,i,j]] += blocks[e,i,j] for pos >= 0 (fixed CSR pattern)."""
    ne, n = blocks.shape[0], blocks.shape[1]
    for e in range(ne):
        for i in range(n):
            for j in range(n):
                t = pos[e, i, j]
                if t >= 0:
                    data[t] += blocks[e, i, j]


@njit(cache=True)
def scatter_vector(blocks, edofs, out):
    ne, n = blocks.shape[0], blocks.shape[1]
    for e in range(ne):
        for i in range(n):
            out[edofs[e, i]] += blocks[e, i]
