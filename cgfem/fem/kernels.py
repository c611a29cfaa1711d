"""numba kernels of the 3D quarter disk (trilinear hexahedra, equal-order u and p): kinematics, the
gradient operator of the shared u-p weak form (`cgfem.fem.weakform`) and the supply-face area.

Element dofs are node-major: 4a + c, c = 0..2 displacement (x, y, z), 3 pressure. The virtual
deformation gradient of dof (a, c) is e_c (x) Grad N_a (no hoop term). Node rotations Q (local ->
global columns) turn the displacement dofs of rim nodes into (radial, tangential, axial) components
so that the chamber wall is a plain dof constraint.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from cgfem.constitutive.kernels import det3
from cgfem.fem import weakform as wf

#: tensor components moved by the displacement dofs of a node: (x, y, z)
COMPONENTS = (0, 1, 2)
#: the weak form's element loops (stored, fused stress) for this operator: 8 nodes, no hoop term
UP_ELEMENTS = wf.element_kernels(8, COMPONENTS)


_NO_P, _NO_A = np.empty((1, 1, 3, 3)), np.empty((1, 1, 3, 3, 3, 3))    # unread on the fused path


@njit(cache=True, parallel=True)
def deformation_gradient_det(dN, ue, F, J):
    """F = I + sum_a u_a (x) dN_a at every quadrature point and J = det F (nel, nqp); dN
    (nel,nqp,8,3), ue (nel,8,3)."""
    nel, nqp = dN.shape[0], dN.shape[1]
    for e in prange(nel):
        for q in range(nqp):
            for i in range(3):
                for Jj in range(3):
                    s = 1.0 if i == Jj else 0.0
                    for a in range(8):
                        s += ue[e, a, i] * dN[e, q, a, Jj]
                    F[e, q, i, Jj] = s
            J[e, q] = det3(F[e, q])


def deformation_gradient(dN, ue, F):
    """`deformation_gradient_det` without J."""
    deformation_gradient_det(dN, ue, F, np.empty(F.shape[:2]))


def biphasic_elements(dN, Nq, dV, F, P, A, pe, k, dkdJ, Jn, c_mass, s_darcy, Qrot, rotated,
                      with_tangent, Ke, Re):
    """Element residuals Re (nel,32) and tangents Ke (nel,32,32) of the u-p mixture from the solid
    stress P (nel,nqp,3,3) and tangent A (nel,nqp,3,3,3,3) = dP/dF of the constitutive kernels.

    dN (nel,nqp,8,3) reference shape gradients, Nq (nqp,8) shape values, dV (nel,nqp) weights x detJ,
    pe (nel,8) nodal pressure, k, dkdJ (nel,nqp) permeability mm^2/(MPa s) and its J-derivative,
    Jn (nel,nqp) J of the previous step, Qrot (nel,8,3,3) node rotations, rotated (nel,) bool.
    """
    wf.element_matrices(UP_ELEMENTS, dN, None, Nq, dV, F, P, A, pe, k, dkdJ, Jn, c_mass,
                        s_darcy, with_tangent, Ke, Re, rotation=(Qrot, rotated))


def biphasic_fused(dN, Nq, dV, F, Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod, pe, k, dkdJ, Jn,
                   c_mass, s_darcy, Qrot, rotated, with_tangent, Ke, Re, status):
    """`biphasic_elements` with the solid stress and tangent evaluated point by point inside (dP/dF
    only in a work array of the current point, never stored for all points); with_tangent=False
    computes the residual only (nothing written to Ke). status (nel, nqp) int8 as in the
    constitutive kernels."""
    wf.element_matrices(UP_ELEMENTS, dN, None, Nq, dV, F, _NO_P, _NO_A, pe, k, dkdJ, Jn,
                        c_mass, s_darcy, with_tangent, Ke, Re, rotation=(Qrot, rotated),
                        material=(Hp, Hc, alpha1, alpha2, mu, fib_dir, fib_mod), status=status)


@njit(cache=True)
def planar_area_ratio(dN2, ue, area, darea):
    """Current/reference area ratio a = det(I_2 + grad_s u) of planar z-faces at each face point,
    area (nf, nqp), and da/du_bc into darea (nf, nqp, 4, 3) (components x, y; z gives 0).
    dN2 (nf,nqp,4,2) in-plane reference gradients, ue (nf,4,3)."""
    nf, nqp = dN2.shape[0], dN2.shape[1]
    for f in range(nf):
        g = np.empty((2, 2))                 # in-plane displacement gradient du_i/dX_j
        for q in range(nqp):
            for i in range(2):
                for j in range(2):
                    s = 0.0
                    for a in range(4):
                        s += ue[f, a, i] * dN2[f, q, a, j]
                    g[i, j] = s
            area[f, q] = (1.0 + g[0, 0]) * (1.0 + g[1, 1]) - g[0, 1] * g[1, 0]
            for b in range(4):
                darea[f, q, b, 0] = (1.0 + g[1, 1]) * dN2[f, q, b, 0] - g[1, 0] * dN2[f, q, b, 1]
                darea[f, q, b, 1] = (1.0 + g[0, 0]) * dN2[f, q, b, 1] - g[0, 1] * dN2[f, q, b, 0]
                darea[f, q, b, 2] = 0.0


def supply_flux_facets(dN2, N2, dA, ue, velocity_scaled, current_area, Qrot, rotated, Kf, Rf):
    """Prescribed inflow on the (planar, axially held) supply face, per current or reference area:
    + s v a N_a dA0 in R_p, a = det(I_2 + grad_s u). dN2 (nf,nqp,4,2), N2 (nqp,4), dA (nf,nqp),
    ue (nf,4,3); Kf (nf,16,16), Rf (nf,16) pseudo-element blocks in the element dof order."""
    area = np.empty(dA.shape)
    darea = np.empty(dA.shape + (4, 3))
    planar_area_ratio(dN2, ue, area, darea)
    wf.inflow_faces(N2, dA, area, darea, float(velocity_scaled), bool(current_area), Qrot, rotated,
                    Kf, Rf)
