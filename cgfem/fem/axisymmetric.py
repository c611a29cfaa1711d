"""The axisymmetric specimen: the meridian plane (r, z), bilinear quadrilaterals, the whole disk.

The fast path behind the same `DiscreteModel` interface as the 3D quarter disk (`cgfem.fem.model`):
the protocol, post-processing and I/O code call the same named operations and never see which
discretisation runs. scikit-fem builds the mesh (`MeshQuad`) and the bases (`ElementQuad1`, 2x2
Gauss points and the element centroid); the element matrices are numba kernels
(`cgfem.fem.axi_kernels`) scattered into the fixed sparse pattern of each boundary-condition set.

Dofs: the state vector keeps 4 slots per node (u_r, u_theta, u_z, p) like the 3D model (where they
are (u_x, u_y, u_z, p)); u_theta is constrained everywhere (no torsion), so the linear systems hold
only (u_r, u_z, p). Geometric constraints: u_r = 0 on the axis (always) and at the chamber wall
(`rim_radial`). Volumes carry 2 pi R: masses, forces and areas are those of the whole disk
(`specimen_scale` = 1).

Collagen fibres: the nine families (Eqs. A5-A6) have fixed azimuths in the specimen, which an
axisymmetric model cannot hold. `fiber_frame: radial` puts E1 along e_r and E2 along e_theta at every
point; `azimuthal_average` replaces the families by their average over the azimuth of the frame
(`azimuthal_average_params`), a transversely isotropic material. In radially confined steps both
give exactly the 3D answers (docs/theory.md, "The axisymmetric model").
"""

from __future__ import annotations

import numpy as np

from cgfem.fem import axi_kernels as ak
from cgfem.fem.model import NDOF_NODE, Bases, NodalModel
from cgfem.mesh import SpecimenMesh

#: active slots of the state vector per node in the element dof order (u_r, u_z, p)
ACTIVE = np.array([0, 2, 3])


def _skfem_axi_bases(mesh: SpecimenMesh):
    """Quadrature data of the meridian mesh: 2x2 Gauss and the centroid, weights 2 pi R detJ."""
    from skfem import Basis, ElementQuad1

    m = mesh.to_skfem()
    b = Basis(m, ElementQuad1(), intorder=3)
    bc = Basis(m, ElementQuad1(), quadrature=(np.full((2, 1), 0.5), np.array([1.0])))

    def grads(basis):
        g = np.stack([basis.basis[a][0].grad for a in range(4)], axis=0)   # (4, 2, nel, nqp)
        g = g.transpose(2, 3, 0, 1)                                           # (nel, nqp, 4, 2)
        out = np.zeros(g.shape[:3] + (3,))
        out[..., 0], out[..., 2] = g[..., 0], g[..., 1]                      # (R, theta, Z)
        return np.ascontiguousarray(out)

    def values(basis):
        return np.ascontiguousarray(np.stack([np.asarray(basis.basis[a][0])[0] for a in range(4)],
                                             axis=1))

    Rq = np.ascontiguousarray(np.asarray(b.global_coordinates())[0])
    Rc = np.ascontiguousarray(np.asarray(bc.global_coordinates())[0])
    dV = np.ascontiguousarray(2.0 * np.pi * Rq * b.dx)
    return Bases(grads(b), values(b), dV, grads(bc), values(bc), dV.sum(axis=1)), Rq, Rc


def _edge_quadrature(r: np.ndarray, edges: np.ndarray):
    """2-point Gauss on the supply-face edges: d/dR of the shape functions (nf,2,2), values (2,2),
    radii (nf,2) and weights 2 pi R dR (nf,2)."""
    g = 0.5 / np.sqrt(3.0)
    xi = np.array([0.5 - g, 0.5 + g])
    N = np.stack([1.0 - xi, xi], axis=1)                     # (nqp, 2)
    r0, r1 = r[edges[:, 0]], r[edges[:, 1]]
    L = r1 - r0                                              # (nf,)
    dNR = np.empty((edges.shape[0], 2, 2))
    dNR[:, :, 0] = (-1.0 / L)[:, None]
    dNR[:, :, 1] = (1.0 / L)[:, None]
    Rf = r0[:, None] * N[None, :, 0] + r1[:, None] * N[None, :, 1]
    dA = 2.0 * np.pi * Rf * 0.5 * L[:, None]
    return np.ascontiguousarray(dNR), np.ascontiguousarray(N), np.ascontiguousarray(Rf), \
        np.ascontiguousarray(dA)


class AxisymmetricModel(NodalModel):
    """The whole disk as its meridian plane; same named operations as the 3D quarter disk.

    `fiber_frame`, `azimuth_samples`: the config's mesh.fiber_frame and mesh.azimuth_samples (the
    material of the free release, `unconfined_params`)."""

    kind = "axisymmetric"
    specimen_scale = 1.0

    def __init__(self, mesh: SpecimenMesh, linear_solver: str = "auto", *,
                 fiber_frame: str = "radial", azimuth_samples: int = 12):
        if mesh.cell_type != "quad":
            raise ValueError("the axisymmetric model needs a meridian mesh of quads (cgfem.mesh.meridian)")
        if fiber_frame not in ("radial", "azimuthal_average"):
            raise ValueError(f"fiber_frame must be radial or azimuthal_average, not {fiber_frame!r}")
        self.mesh = mesh
        self._check_node_planes()
        self.fiber_frame, self.azimuth_samples = fiber_frame, int(azimuth_samples)
        self.linear_solver = linear_solver
        self.tE = mesh.t_skfem.T.copy()                       # (nel, 4)
        self.bases, self.Rq, self.Rc = _skfem_axi_bases(mesh)
        self.nnodes, self.nel = mesh.nnodes, mesh.nel
        self.ndof = NDOF_NODE * self.nnodes
        self.edofs = (NDOF_NODE * self.tE[:, :, None] + ACTIVE[None, None, :]).reshape(self.nel, 12)
        sup = mesh.nodes("supply")
        r = mesh.p[0]
        order = sup[np.argsort(r[sup])]
        self.fquads = np.ascontiguousarray(np.stack([order[:-1], order[1:]], axis=1))   # edges
        self.fdofs = (NDOF_NODE * self.fquads[:, :, None] + ACTIVE[None, None, :]).reshape(-1, 6)
        self.fdNR, self.fN, self.fR, self.fdA = _edge_quadrature(r, self.fquads)
        self._allocate_workspace(12, 6)

    # ---------------------------------------------------------------- constraints and scales
    def _geometric_constraints(self, mask: np.ndarray, rim_radial: bool) -> None:
        """u_theta everywhere (torsion-free), u_r on the axis; u_r at the chamber wall if asked."""
        mask[1::NDOF_NODE] = True
        mask[self.dof(self.mesh.nodes("axis"), 0)] = True
        if rim_radial:
            mask[self.dof(self.mesh.nodes("outer"), 0)] = True

    def nodal_area(self) -> float:
        """Mean supply-face area per node (the scale of nodal forces in convergence tests)."""
        return self.face_area("supply") / self.mesh.nodes("supply").size

    def local_to_global(self, dx_local: np.ndarray) -> np.ndarray:
        """No node rotations: the dofs are the state's (u_r, u_theta, u_z, p) components."""
        return dx_local

    # ---------------------------------------------------------------- kinematics and kernels
    def deformation(self, x: np.ndarray, centroid: bool = False) -> np.ndarray:
        """F (nel, nqp, 3, 3) in the cylindrical frame (or (nel, 1, 3, 3) at the centroids)."""
        u, _ = self.split(x)
        ue = np.ascontiguousarray(u[self.tE])
        b = self.bases
        dN, Nq, R = (b.dNc, b.Nc, self.Rc) if centroid else (b.dN, b.Nq, self.Rq)
        F = np.empty(dN.shape[:2] + (3, 3))
        ak.axi_deformation_gradient(dN, Nq, R, ue, F)
        return F

    fused_kernel = False      # the solid stress and tangent come from the constitutive kernels

    def compute_F(self, u: np.ndarray, F: np.ndarray) -> np.ndarray:
        b = self.bases
        ak.axi_deformation_gradient(b.dN, b.Nq, self.Rq, np.ascontiguousarray(u[self.tE]), F)
        # F = [[F_rr, 0, F_rz], [0, F_tt, 0], [F_zr, 0, F_zz]] (torsion-free): det in closed form
        return F[..., 1, 1] * (F[..., 0, 0] * F[..., 2, 2] - F[..., 0, 2] * F[..., 2, 0])

    def element_matrices(self, F, P, A, p, k, dk, Jn, c_mass, s_darcy, with_tangent, *,
                         fused=False, gs=None, params=None, status=None):
        b = self.bases
        material = ((gs.Hp, gs.Hc, params.alpha1, params.alpha2, params.mu, params.fib_dir,
                     params.fib_mod) if fused else None)
        ak.axi_elements(b.dN, b.Nq, self.Rq, b.dV, F, P, A, np.ascontiguousarray(p[self.tE]), k, dk,
                        Jn, c_mass, s_darcy, with_tangent, self._Ke, self._Re, material=material,
                        status=status)

    def face_matrices(self, u, velocity_scaled: float, current_area: bool) -> None:
        uf = np.ascontiguousarray(u[self.fquads])
        ak.axi_supply_face(self.fdNR, self.fN, self.fR, self.fdA, uf, velocity_scaled,
                           current_area, self._Kf, self._Rf)

    def unconfined_params(self, params):
        """In every radially confined step (u_r = 0: precompression, permeation, growth,
        re-equilibration, transfer, CC) each in-plane direction is stretched alike, so the fibre
        frame's azimuth does not matter and the nine families (E1 = e_r) give the exact answer
        at a ninth of the cost; only the free release sees the azimuthal average."""
        if self.fiber_frame == "azimuthal_average":
            return azimuthal_average_params(params, self.azimuth_samples)
        return params


def azimuthal_average_params(params, n_samples: int):
    """Material constants with each collagen fibre family replaced by `n_samples` copies rotated
    about the disk axis by psi_j = j pi / n_samples (j = 0 .. n-1), each carrying 1/n of the
    modulus: the azimuthal average of the fibre stress (a sum over families, Eq. A5) for a fibre
    frame of unknown azimuth. Families are lines (a and -a are the same family), so [0, pi) covers
    every orientation; n >= 2 makes the in-plane response of the 1-2 families isotropic."""
    from dataclasses import replace

    psi = np.pi * np.arange(n_samples) / n_samples
    c, s = np.cos(psi), np.sin(psi)
    d = params.fib_dir
    dirs = np.empty((n_samples, d.shape[0], 3))
    dirs[:, :, 0] = c[:, None] * d[None, :, 0] - s[:, None] * d[None, :, 1]
    dirs[:, :, 1] = s[:, None] * d[None, :, 0] + c[:, None] * d[None, :, 1]
    dirs[:, :, 2] = d[None, :, 2]
    mods = np.tile(params.fib_mod / n_samples, n_samples)
    return replace(params, fib_dir=dirs.reshape(-1, 3), fib_mod=mods)
