"""The u-p weak form of the mixture, written once for every discretisation (numba).

Total Lagrangian on the day-0 mesh (docs/theory.md, "Biphasic formulation"). With B_m = dF/du_m the
virtual deformation gradient of displacement dof m, per element:

    R_u[m] = sum_q (P - p J F^-T) : B_m dV
    R_p[a] = sum_q [ -c_m (J - J_n) N_a - s Grad N_a . K Grad p ] dV,    K = J k(J) C^-1

P the solid-matrix first Piola-Kirchhoff stress (constitutive kernels), c_m = 1 and s = dt for a
backward-Euler step, c_m = 0 and s = 1 for the steady state; the tangent is the exact derivative,
geometric terms of F^-1 included. The supply face adds + s v a N_a dA0 to R_p (prescribed inflow,
a the current/reference area ratio, or 1 per reference area).

Gradient operator. A discretisation supplies, at each quadrature point, the reference gradients
Grad N_a (nen, 3) of its shape functions, the tensor components `comps` its displacement dofs move
along, and optionally a hoop term h_a (nen,):

    B[a, c] = e_c (x) Grad N_a  +  h_a delta_c0 e_1 (x) e_1

* 3D (`cgfem.fem.kernels`): comps (x, y, z), no hoop term;
* axisymmetric meridian (`cgfem.fem.axi_kernels`): comps (r, z) of the cylindrical frame
  (e_r, e_theta, e_z), Grad N_a = (dN_a/dR, 0, dN_a/dZ) and h_a = N_a / R, the hoop stretch u_r / R
  in the theta-theta slot: the 2D gradient padded to 3x3 as FElupe's axisymmetric field does
  (felupe.readthedocs.io, "Axisymmetric Problems").

Everything else (stress, pressure coupling, Darcy flow with k(J) and dk/dJ, storage, the tangent) is
the same code for both. Element dofs are node-major, len(comps) + 1 per node: (u_c..., p). The solid
block K_uu is major-symmetric (a Hessian of the stored energy minus the pressure term, which keeps
that symmetry), so it is computed for node pairs b >= a and mirrored; the u-p blocks are written with
the spatial shape gradients g_a = F^-T Grad N_a; with_tangent=False computes the residual only.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# numba's cache of this module does not see edits of the constitutive kernels it calls: run
# `make clean-numba` after changing them
from cgfem.constitutive.kernels import element_setup, inv3, pk1_point, pk1_workspace

#: elements per parallel task of the element kernels (scratch arrays are allocated once per task)
CHUNK = 32


@njit(cache=True)
def up_workspace(nen, nc):
    """Scratch arrays of `up_point` for nen nodes with nc displacement components each:
    (Fi, At, G, gx, gxa, fb, D, gg, Bt), see `up_point`."""
    return (np.empty((3, 3)), np.empty((3, 3, 3, 3)), np.empty(3), np.empty(3), np.empty((nen, 3)),
            np.empty((nen, nc)), np.empty((nen, nen)), np.empty(nen), np.empty((nc, 3, 3)))


@njit(cache=True, inline="always")
def up_point(nen, comps, e, q, dN, hoop, Nq, dV, F, P, A, pe, k, dkdJ, Jn, c_mass, s_darcy,
             with_tangent, ke, re, Fi, At, G, gx, gxa, fb, D, gg, Bt):
    """Add the contribution of quadrature point q of element e to its residual re and (with_tangent)
    tangent ke (element dof order).

    Gradient operator: nen nodes, comps a tuple of the tensor components moved by the nc
    displacement dofs of a node, dN (nel, nqp, nen, 3) Grad N_a, hoop (nel, nqp, nen) h_a of the
    first component, or None. Nq (nqp, nen), dV (nel, nqp), F (nel, nqp, 3, 3), pe (nel, nen),
    k, dkdJ, Jn (nel, nqp) are indexed here (no views per point); P (3, 3) and A (3, 3, 3, 3) =
    dP/dF (read only if with_tangent) are this point's. Scratch arrays (`up_workspace`): Fi = F^-1,
    At = A - d(p J F^-T)/dF, G = Grad p, gx = F^-T G, gxa[a] = F^-T Grad N_a, fb[a, c] = F^-T :
    B[a, c] (= dJ/du_ac / J), D[a, b] = gxa[a].gxa[b], gg[a] = gxa[a].gx, Bt[c] = B[a, c] : At.

    Inlined (numba's inline='always') into the element kernels of `element_kernels`, whose constant
    nen and comps then fix the loop trip counts: called per point instead, with some thirty array
    arguments, it cost 20 % (with tangent) to 60 % (residual only) of the 3D kernel's time, and
    with nen and comps known only at run time 10-15 %. hoop None compiles the hoop terms out.
    """
    nc = len(comps)
    ndn = nc + 1
    w = dV[e, q]
    J = inv3(F[e, q], Fi)
    p = 0.0
    for a in range(nen):
        p += Nq[q, a] * pe[e, a]
    for I in range(3):
        s = 0.0
        for a in range(nen):
            s += pe[e, a] * dN[e, q, a, I]
        G[I] = s
    for i in range(3):
        gx[i] = Fi[0, i] * G[0] + Fi[1, i] * G[1] + Fi[2, i] * G[2]
    for a in range(nen):
        for i in range(3):
            gxa[a, i] = Fi[0, i] * dN[e, q, a, 0] + Fi[1, i] * dN[e, q, a, 1] + Fi[2, i] * dN[e, q, a, 2]
        gg[a] = gxa[a, 0] * gx[0] + gxa[a, 1] * gx[1] + gxa[a, 2] * gx[2]
    kq = k[e, q]
    pJ = p * J
    Jk = J * kq
    # ---- residual ----
    for a in range(nen):
        for ci in range(nc):
            c = comps[ci]
            s = P[c, 0] * dN[e, q, a, 0] + P[c, 1] * dN[e, q, a, 1] + P[c, 2] * dN[e, q, a, 2]
            f = gxa[a, c]
            if hoop is not None:
                if ci == 0:
                    s += hoop[e, q, a] * P[1, 1]
                    f += hoop[e, q, a] * Fi[1, 1]
            fb[a, ci] = f
            re[ndn * a + ci] += (s - pJ * f) * w
        re[ndn * a + nc] += (-c_mass * (J - Jn[e, q]) * Nq[q, a] - s_darcy * Jk * gg[a]) * w
    if not with_tangent:
        return
    # ---- effective solid tangent including the pressure term ----
    for i in range(3):
        for Jj in range(3):
            for kk in range(3):
                for L in range(3):
                    At[i, Jj, kk, L] = A[i, Jj, kk, L] - pJ * (
                        Fi[L, kk] * Fi[Jj, i] - Fi[L, i] * Fi[Jj, kk])
    for a in range(nen):
        for b in range(a, nen):
            d = gxa[a, 0] * gxa[b, 0] + gxa[a, 1] * gxa[b, 1] + gxa[a, 2] * gxa[b, 2]
            D[a, b] = d
            D[b, a] = d
    kJ = J * (kq + J * dkdJ[e, q])
    Fx1 = Fi[1, 0] * gx[0] + Fi[1, 1] * gx[1] + Fi[1, 2] * gx[2]        # (F^-1 gx)_1, hoop terms
    for a in range(nen):
        for ci in range(nc):
            c = comps[ci]
            for kk in range(3):
                for L in range(3):
                    Bt[ci, kk, L] = (dN[e, q, a, 0] * At[c, 0, kk, L] + dN[e, q, a, 1] * At[c, 1, kk, L]
                                     + dN[e, q, a, 2] * At[c, 2, kk, L])
        if hoop is not None:
            for kk in range(3):
                for L in range(3):
                    Bt[0, kk, L] += hoop[e, q, a] * At[1, 1, kk, L]
        for b in range(a, nen):                       # K_uu = B[a,c] : At : B[b,d], mirrored
            for ci in range(nc):
                for di in range(nc):
                    d = comps[di]
                    t = Bt[ci, d, 0] * dN[e, q, b, 0] + Bt[ci, d, 1] * dN[e, q, b, 1] + Bt[ci, d, 2] * dN[e, q, b, 2]
                    if hoop is not None:
                        if di == 0:
                            t += hoop[e, q, b] * Bt[ci, 1, 1]
                    t *= w
                    ke[ndn * a + ci, ndn * b + di] += t
                    if b != a:
                        ke[ndn * b + di, ndn * a + ci] += t
        Fa1 = Fi[1, 0] * gxa[a, 0] + Fi[1, 1] * gxa[a, 1] + Fi[1, 2] * gxa[a, 2]
        for b in range(nen):
            for ci in range(nc):
                ke[ndn * a + ci, ndn * b + nc] += -J * fb[a, ci] * Nq[q, b] * w
            ke[ndn * a + nc, ndn * b + nc] += -s_darcy * Jk * D[a, b] * w
            gb = gx[0] * gxa[b, 0] + gx[1] * gxa[b, 1] + gx[2] * gxa[b, 2]
            for di in range(nc):
                d = comps[di]
                dmass = J * fb[b, di]
                t = gxa[a, d] * gb + gx[d] * D[a, b]
                if hoop is not None:
                    if di == 0:
                        t += hoop[e, q, b] * (gxa[a, 1] * Fx1 + gx[1] * Fa1)
                ddarcy = kJ * fb[b, di] * gg[a] - Jk * t
                ke[ndn * a + nc, ndn * b + di] += (-c_mass * dmass * Nq[q, a] - s_darcy * ddarcy) * w


def element_kernels(nen, comps, parallel=True):
    """The element loop of the weak form compiled for one gradient-operator structure: nen nodes
    per element, displacement dofs along the tensor components `comps` (a tuple; a hoop term, if
    the discretisation has one, belongs to comps[0]). Returns (stored, fused): the solid stress read
    from P, A, or evaluated point by point. numba freezes the closure variables (nen, comps, the
    stress path) as constants of each kernel (its on-disk cache is keyed by them too), so the point
    loops have fixed trip counts and the stress path no branch. parallel=False: one thread (small
    meshes, where waking threads costs more than the arithmetic).

    kernel(dN, hoop, Nq, dV, F, P, A, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, pe, k, dkdJ,
    Jn, c_mass, s_darcy, Qrot, rotated, with_tangent, Ke, Re, status) writes the element residuals
    Re (nel, nd) and, if with_tangent, the tangents Ke (nel, nd, nd), nd = nen (nc + 1); Ke is not
    touched otherwise. dN (nel, nqp, nen, 3), hoop (nel, nqp, nen) or None, Nq (nqp, nen), dV
    (nel, nqp) weights x detJ, F (nel, nqp, 3, 3), pe (nel, nen), k, dkdJ, Jn (nel, nqp). Solid
    stress: stored, from P (nel, nqp, 3, 3) and A (nel, nqp, 3, 3, 3, 3) of the constitutive
    kernels; fused, from the growth state Hp, Hc (nel, 3, 3) and the material constants, writing
    status (nel, nqp) int8 as the constitutive kernels do (dP/dF then lives only in a work array of
    the current point). Node rotations: Qrot (nel, nen, 3, 3) local -> global frames of the
    elements with rotated[e] (3 displacement components per node); rotated (0,) for none.
    """
    return _element_kernel(nen, comps, False, parallel), _element_kernel(nen, comps, True, parallel)


def _element_kernel(nen, comps, fused, parallel):
    nc = len(comps)

    @njit(cache=True, parallel=parallel)
    def up_elements(dN, hoop, Nq, dV, F, P, A, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, pe, k,
                    dkdJ, Jn, c_mass, s_darcy, Qrot, rotated, with_tangent, Ke, Re, status):
        nel, nqp = dN.shape[0], dN.shape[1]
        any_rotated = rotated.shape[0] > 0
        for ch in prange((nel + CHUNK - 1) // CHUNK):
            Gm, bv, kb, _, S, Pw, Aw = pk1_workspace(fib_dir.shape[0])
            Fi, At, G, gx, gxa, fb, D, gg, Bt = up_workspace(nen, nc)
            for e in range(ch * CHUNK, min(nel, (ch + 1) * CHUNK)):
                pgc, mu_c = 0.0, 0.0
                if fused:
                    pgc, mu_c = element_setup(Hp[e], Hc[e], alpha1, alpha2, mu, fib_dir, fib_mod, Gm,
                                              bv, kb)
                ke, re = Ke[e], Re[e]
                if with_tangent:
                    ke[:, :] = 0.0
                re[:] = 0.0
                for q in range(nqp):
                    if fused:
                        status[e, q] = pk1_point(F[e, q], pgc, alpha2, mu_c, Gm, bv, kb, Pw, Aw,
                                                 with_tangent, Fi, S)
                        Pq, Aq = Pw, Aw
                    else:
                        Pq, Aq = P[e, q], A[e, q]
                    up_point(nen, comps, e, q, dN, hoop, Nq, dV, F, Pq, Aq, pe, k, dkdJ, Jn, c_mass,
                             s_darcy, with_tangent, ke, re, Fi, At, G, gx, gxa, fb, D, gg, Bt)
                if any_rotated and rotated[e]:
                    if with_tangent:
                        rotate_element(ke, re, Qrot[e])
                    else:
                        rotate_vector(re, Qrot[e])

    return up_elements


@njit(cache=True)
def inflow_point(N, area, darea, w, current_area, kf, rf):
    """Add + w a N_a to the pressure row of face node a (w = s v dA0, a = area) and, per current
    area, w N_a da/du_bc to its displacement columns; darea (nen, nc) = da/du_bc."""
    nen, nc = darea.shape[0], darea.shape[1]
    ndn = nc + 1
    for a in range(nen):
        rf[ndn * a + nc] += area * N[a] * w
        if current_area:
            for b in range(nen):
                for c in range(nc):
                    kf[ndn * a + nc, ndn * b + c] += N[a] * darea[b, c] * w


@njit(cache=True)
def inflow_faces(N2, dA, area, darea, velocity_scaled, current_area, Qrot, rotated, Kf, Rf):
    """Prescribed inflow on the supply face, per current (area ratio a = area (nf, nqp), da/du =
    darea (nf, nqp, nen, nc), from the discretisation) or reference area (a = 1).

    N2 (nqp, nen) face shape values, dA (nf, nqp) reference weights, velocity_scaled = s v. Kf
    (nf, nd, nd), Rf (nf, nd) are pseudo-element blocks in the element dof order; Qrot, rotated as
    in `element_kernels`. Serial, as the area kernels of the discretisations: a supply face has a
    few hundred facets, too little work to pay for waking threads."""
    nf, nqp = dA.shape[0], dA.shape[1]
    any_rotated = rotated.shape[0] > 0
    for f in range(nf):
        Kf[f, :, :] = 0.0
        Rf[f, :] = 0.0
        for q in range(nqp):
            a = area[f, q] if current_area else 1.0
            inflow_point(N2[q], a, darea[f, q], dA[f, q] * velocity_scaled, current_area, Kf[f], Rf[f])
        if any_rotated and rotated[f]:
            rotate_element(Kf[f], Rf[f], Qrot[f])


# ------------------------------------------------------------------------------ node frames
@njit(cache=True)
def rotate_element(Ke, Re, Q):
    """In place: rows/cols of node a's displacement block -> local components (Q_a^T ... Q_b);
    4 dofs per node (3 displacement components, p)."""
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
    rotate_vector(Re, Q)
    for b in range(n):
        for r in range(Ke.shape[0]):
            for k in range(3):
                s = 0.0
                for j in range(3):
                    s += Ke[r, 4 * b + j] * Q[b, j, k]
                tmp[k] = s
            for k in range(3):
                Ke[r, 4 * b + k] = tmp[k]


@njit(cache=True)
def rotate_vector(Re, Q):
    """In place: node a's displacement components of Re -> local (Q_a^T r_a)."""
    n = Re.shape[0] // 4
    tmp = np.empty(3)
    for a in range(n):
        for i in range(3):
            tmp[i] = Q[a, 0, i] * Re[4 * a] + Q[a, 1, i] * Re[4 * a + 1] + Q[a, 2, i] * Re[4 * a + 2]
        for i in range(3):
            Re[4 * a + i] = tmp[i]


# ------------------------------------------------------------------------------ Python entry
NO_ROTATION = (np.empty((0, 1, 3, 3)), np.empty(0, dtype=np.bool_))
_NO_H = np.empty((0, 3, 3))


def element_matrices(kernels, dN, hoop, Nq, dV, F, P, A, pe, k, dkdJ, Jn, c_mass, s_darcy,
                     with_tangent, Ke, Re, *, material=None, status=None, rotation=NO_ROTATION):
    """Call the stored or fused kernel of an `element_kernels` pair with the optional arguments
    filled: material = (Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod) selects the fused path
    (status written; P and A are not read), rotation = (Qrot, rotated) the node frames."""
    fused = material is not None
    if not fused:
        material = (_NO_H, _NO_H, 0.0, 0.0, 0.0, np.empty((0, 3)), np.empty(0))
        status = np.empty((0, 0), dtype=np.int8)
    Hp, Hc, a1, a2, mu, fib_dir, fib_mod = material
    kernels[fused](dN, hoop, Nq, dV, F, P, A, Hp, Hc, float(a1), float(a2), float(mu), fib_dir, fib_mod,
                   pe, k, dkdJ, Jn, float(c_mass), float(s_darcy), rotation[0], rotation[1],
                   bool(with_tangent), Ke, Re, status)
