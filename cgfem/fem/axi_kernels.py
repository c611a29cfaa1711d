"""numba kernels of the axisymmetric meridian (bilinear u_r, u_z and p): kinematics, the gradient
operator of the shared u-p weak form (`cgfem.fem.weakform`) and the supply-face area.

The orthonormal cylindrical frame (e_r, e_theta, e_z) of each reference point. For a torsion-free
axisymmetric motion u = u_r(R, Z) e_r + u_z(R, Z) e_z the deformation gradient is

    F = [[1 + u_r,R, 0, u_r,Z], [0, 1 + u_r / R, 0], [u_z,R, 0, 1 + u_z,Z]]

(the hoop stretch r / R), a full 3x3 tensor, so the constitutive kernels are the 3D ones. The virtual
deformation gradient of node a's dof c is e_c (x) Grad N_a with Grad N_a = (dN_a/dR, 0, dN_a/dZ),
plus N_a / R in the theta-theta slot for c = r: the weak form's gradient operator with the hoop
term h_a = N_a / R. The referential pressure gradient is (dp/dR, 0, dp/dZ). Volumes carry the
weight 2 pi R (the whole disk).

Element dofs are node-major, 3 per node: (u_r, u_z, p) -> 3 a + {0, 1, 2}.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from cgfem.fem import weakform as wf

NEN = 4          # nodes per quadrilateral
#: tensor components moved by the displacement dofs of a node: (r, z) of (r, theta, z); the hoop
#: term belongs to the first
COMPONENTS = (0, 2)
#: the weak form's element loops (stored, fused stress) for this operator: 4 nodes, hoop term
#: h_a = N_a / R; serial: a meridian mesh has a few hundred elements
UP_ELEMENTS = wf.element_kernels(NEN, COMPONENTS, parallel=False)


@njit(cache=True, parallel=True)
def axi_deformation_gradient(dN, Nq, Rq, ue, F):
    """F (nel,nqp,3,3) in the cylindrical frame; dN (nel,nqp,4,3) with components (R, theta = 0, Z),
    Nq (nqp,4), Rq (nel,nqp) radius of each point, ue (nel,4,3) nodal (u_r, u_theta, u_z)."""
    nel, nqp = dN.shape[0], dN.shape[1]
    for e in prange(nel):
        for q in range(nqp):
            urR = 0.0
            urZ = 0.0
            uzR = 0.0
            uzZ = 0.0
            ur = 0.0
            for a in range(NEN):
                urR += ue[e, a, 0] * dN[e, q, a, 0]
                urZ += ue[e, a, 0] * dN[e, q, a, 2]
                uzR += ue[e, a, 2] * dN[e, q, a, 0]
                uzZ += ue[e, a, 2] * dN[e, q, a, 2]
                ur += ue[e, a, 0] * Nq[q, a]
            for i in range(3):
                for J in range(3):
                    F[e, q, i, J] = 0.0
            F[e, q, 0, 0] = 1.0 + urR
            F[e, q, 0, 2] = urZ
            F[e, q, 1, 1] = 1.0 + ur / Rq[e, q]
            F[e, q, 2, 0] = uzR
            F[e, q, 2, 2] = 1.0 + uzZ


def hoop_operator(Nq, Rq):
    """h_a = N_a / R (nel, nqp, 4) at the quadrature points: the hoop slot of the virtual
    deformation gradient of u_r."""
    return np.ascontiguousarray(Nq[None, :, :] / Rq[:, :, None])


def axi_elements(dN, Nq, Rq, dV, F, P, A, pe, k, dkdJ, Jn, c_mass, s_darcy, with_tangent, Ke, Re,
                 material=None, status=None):
    """Element residuals Re (nel,12) and tangents Ke (nel,12,12) of the axisymmetric u-p mixture:
    the shared weak form with the meridian's gradient operator (Rq (nel,nqp) point radii). The
    solid stress from P, A (nel,nqp,...) of the constitutive kernels, or (material = (Hp, Hc,
    alpha1, alpha2, mu, fib_dir, fib_mod)) evaluated per point as `weakform.element_matrices`."""
    wf.element_matrices(UP_ELEMENTS, dN, hoop_operator(Nq, Rq), Nq, dV, F, P, A, pe, k, dkdJ, Jn,
                        c_mass, s_darcy, with_tangent, Ke, Re, material=material, status=status)


@njit(cache=True)
def meridian_area_ratio(dNR, N2, Rf, ue, area, darea):
    """Current/reference area ratio a = (1 + u_r/R)(1 + u_r,R) of the supply-face edges (Z = H) at
    each point, area (nf, nqp), and da/du_bc into darea (nf, nqp, 2, 2) (c = r; z gives 0).
    dNR (nf,nqp,2) d/dR of the edge shape functions, N2 (nqp,2), Rf (nf,nqp) radii, ue (nf,2,3)
    nodal (u_r, u_theta, u_z)."""
    nf, nqp = dNR.shape[0], dNR.shape[1]
    for f in range(nf):
        for q in range(nqp):
            ur = 0.0
            urR = 0.0
            for a in range(2):
                ur += ue[f, a, 0] * N2[q, a]
                urR += ue[f, a, 0] * dNR[f, q, a]
            R = Rf[f, q]
            hoop = 1.0 + ur / R
            radial = 1.0 + urR
            area[f, q] = hoop * radial
            for b in range(2):
                darea[f, q, b, 0] = N2[q, b] / R * radial + hoop * dNR[f, q, b]
                darea[f, q, b, 1] = 0.0


def axi_supply_face(dNR, N2, Rf, dA, ue, velocity_scaled, current_area, Kf, Rfv):
    """Prescribed inflow on the supply face, per current or reference area: + s v a N_a dA0 in R_p,
    dA0 = 2 pi R dR (dA (nf,nqp) weights). Kf (nf,6,6), Rfv (nf,6) in the element dof order
    (u_r, u_z, p) per node."""
    area = np.empty(dA.shape)
    darea = np.empty(dA.shape + (2, 2))
    meridian_area_ratio(dNR, N2, Rf, ue, area, darea)
    wf.inflow_faces(N2, dA, area, darea, float(velocity_scaled), bool(current_area), *wf.NO_ROTATION,
                    Kf, Rfv)
