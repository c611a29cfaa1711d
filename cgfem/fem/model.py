"""The discretised specimen: bases, dof numbering, node rotations, constraint sets and assembly.

Everything is total Lagrangian on the day-0 mesh, so shape gradients, weights, the element dof
table and, per constraint set, the sparse pattern and the solver's symbolic analysis are computed
once. Dofs are node-major, 4 per node: (u_x, u_y, u_z, p), with (u_x, u_y) replaced by (u_r, u_t)
at nodes on the outer cylinder (node rotations), so the frictionless chamber wall is u_r = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cgfem.fem import kernels as fk
from cgfem.fem import sparsity
from cgfem.mesh import SpecimenMesh

NDOF_NODE = 4


@dataclass
class Bases:
    """Quadrature data on the reference mesh (8-point Gauss, and the element centroid)."""

    dN: np.ndarray      # (nel, nqp, 8, 3) reference shape gradients
    Nq: np.ndarray      # (nqp, 8) shape values
    dV: np.ndarray      # (nel, nqp) quadrature weight x det(dX/dxi), mm^3
    dNc: np.ndarray     # (nel, 1, 8, 3) gradients at the centroid
    Nc: np.ndarray      # (1, 8)
    vol: np.ndarray     # (nel,) reference element volume, mm^3


def _skfem_bases(mesh: SpecimenMesh) -> Bases:
    from skfem import Basis, ElementHex1

    m = mesh.to_skfem()
    # intorder=3 gives 2x2x2 Gauss points (the skfem default for Hex1 would be 64 points)
    b = Basis(m, ElementHex1(), intorder=3)
    bc = Basis(m, ElementHex1(), quadrature=(np.full((3, 1), 0.5), np.array([1.0])))

    def grads(basis):
        g = np.stack([basis.basis[a][0].grad for a in range(8)], axis=0)  # (8, 3, nel, nqp)
        return np.ascontiguousarray(g.transpose(2, 3, 0, 1))

    def values(basis):
        return np.ascontiguousarray(np.stack([np.asarray(basis.basis[a][0])[0] for a in range(8)], axis=1))

    dV = np.ascontiguousarray(b.dx)
    return Bases(grads(b), values(b), dV, grads(bc), values(bc), dV.sum(axis=1))


def _face_quadrature(p: np.ndarray, quads: np.ndarray):
    """2x2 Gauss on planar z-faces: in-plane gradients (nf,4,4,2), values (4,4), weights (nf,4)."""
    g = 0.5 / np.sqrt(3.0)
    pts = np.array([[0.5 - g, 0.5 - g], [0.5 + g, 0.5 - g], [0.5 + g, 0.5 + g], [0.5 - g, 0.5 + g]])
    xi, eta = pts[:, 0], pts[:, 1]
    N = np.stack([(1 - xi) * (1 - eta), xi * (1 - eta), xi * eta, (1 - xi) * eta], axis=1)  # (4q, 4a)
    dxi = np.stack([-(1 - eta), (1 - eta), eta, -eta], axis=1)
    deta = np.stack([-(1 - xi), -xi, xi, (1 - xi)], axis=1)
    X = p[0][quads], p[1][quads]  # (nf, 4) each
    nf = quads.shape[0]
    dN2 = np.empty((nf, 4, 4, 2))
    dA = np.empty((nf, 4))
    for q in range(4):
        jac = np.empty((nf, 2, 2))
        for c in range(2):
            jac[:, c, 0] = X[c] @ dxi[q]
            jac[:, c, 1] = X[c] @ deta[q]
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        inv = np.empty_like(jac)
        inv[:, 0, 0], inv[:, 1, 1] = jac[:, 1, 1] / det, jac[:, 0, 0] / det
        inv[:, 0, 1], inv[:, 1, 0] = -jac[:, 0, 1] / det, -jac[:, 1, 0] / det
        loc = np.stack([dxi[q], deta[q]], axis=1)  # (4a, 2)
        dN2[:, q] = np.einsum("ar,frc->fac", loc, inv)
        dA[:, q] = det * 0.25
    return np.ascontiguousarray(dN2), np.ascontiguousarray(N), np.ascontiguousarray(dA)


def node_rotations(mesh: SpecimenMesh) -> tuple[np.ndarray, np.ndarray]:
    """(nnodes,3,3) local->global bases (columns e_r, e_t, e_z on the rim, identity elsewhere)."""
    Q = np.tile(np.eye(3), (mesh.nnodes, 1, 1))
    rim = mesh.nodes("outer")
    th = np.arctan2(mesh.p[1, rim], mesh.p[0, rim])
    c, s = np.cos(th), np.sin(th)
    Q[rim, 0, 0], Q[rim, 1, 0] = c, s
    Q[rim, 0, 1], Q[rim, 1, 1] = -s, c
    rotated = np.zeros(mesh.nnodes, dtype=bool)
    rotated[rim] = True
    return Q, rotated


@dataclass
class DofMap:
    """Free dofs of one constraint set and the fixed CSR pattern of the free-free block."""

    name: str
    constrained: np.ndarray  # (ndof,) bool
    free: np.ndarray         # (nfree,) indices
    indptr: np.ndarray
    indices: np.ndarray
    pos_e: np.ndarray        # (nel,32,32) position in data or -1
    pos_f: np.ndarray        # (nf,16,16)
    solver: object = None
    stats: dict = field(default_factory=lambda: {"factorizations": 0, "solves": 0})

    @property
    def nfree(self) -> int:
        return self.free.size

    @property
    def nnz(self) -> int:
        return self.indices.size

    @property
    def is_pressure(self) -> np.ndarray:
        """(nfree,) bool: which free dofs are pore pressures (the rest are displacements)."""
        return (self.free % NDOF_NODE) == 3


#: Named boundary-condition sets of the protocol (paper Fig. 4 and Sec. 2.6). Every model builds
#: them from its own geometry: p_fixed = which pressures are 0 (or prescribed), supply_uz = platen
#: holds the supply face axially, rim_radial = chamber wall holds the radius, drain_uz = porous
#: drain platen holds the drain face, pin_axis_drain = only the drain node on the axis is held
#: axially (the rigid-body constraint of a free disk).
BC_SETS = {
    "bioreactor_drained": dict(p_fixed="all"),
    "permeation": dict(p_fixed="drain"),
    "pressure_control": dict(p_fixed="drain+supply"),
    "cc_transfer": dict(p_fixed="all", supply_uz=False),
    "free_swelling": dict(p_fixed="all", supply_uz=False, rim_radial=False, drain_uz=False,
                          pin_axis_drain=True),
}


class DiscreteModel:
    """What the protocol, post-processing and I/O code may ask of a discretised specimen.

    Subclasses (`SpecimenModel`, the 3D quarter disk; `cgfem.fem.axisymmetric.AxisymmetricModel`,
    the meridian plane) set the mesh, the quadrature `bases`, the element and supply-face dof
    tables `edofs` / `fdofs` and implement the kinematics and element kernels. The state vector has
    NDOF_NODE = 4 slots per node, (u_1, u_2, u_3, p) with u_3 axial: global (x, y, z) components in
    3D, (r, theta, z) in the axisymmetric model (whose u_theta is always constrained, so it never
    reaches the linear system). Protocol code uses only the named operations below.
    """

    kind = "abstract"
    specimen_scale = 1.0      # full-specimen masses, wet weights and forces = scale x model values

    # ---------------------------------------------------------------- named boundary conditions
    def bc_spec(self, name: str) -> dict:
        """The constraint keywords of a named boundary-condition set (BC_SETS)."""
        if name not in BC_SETS:
            raise KeyError(f"unknown boundary-condition set {name!r}; known: {sorted(BC_SETS)}")
        spec = dict(BC_SETS[name])
        if spec.pop("pin_axis_drain", False):
            spec["pin_axial_node"] = self.axis_drain_node()
        return spec

    def bc(self, name: str) -> "DofMap":
        """The DofMap (free dofs, fixed sparse pattern, solver) of a named boundary-condition set."""
        return self.dofmap(name, **self.bc_spec(name))

    @property
    def dofmaps(self) -> dict:
        """The DofMaps built so far, by name (for statistics)."""
        return self._dofmaps

    def axis_drain_node(self) -> int:
        """The drain-face node on the disk axis: carries the rigid-body u_z constraint."""
        return self.mesh.axis_drain_node()

    # ---------------------------------------------------------------- dofs and state
    def dof(self, nodes, comp: int) -> np.ndarray:
        return NDOF_NODE * np.asarray(nodes) + comp

    def split(self, x: np.ndarray):
        """Views (nnodes,3) displacement and (nnodes,) pressure of a state vector x."""
        X = x.reshape(self.nnodes, NDOF_NODE)
        return X[:, :3], X[:, 3]

    def pressure(self, x: np.ndarray) -> np.ndarray:
        """(nnodes,) view of the pore pressure in x."""
        return x.reshape(self.nnodes, NDOF_NODE)[:, 3]

    def set_pressure(self, x: np.ndarray, value: float, nodes=None) -> None:
        """In place: pore pressure of `nodes` (all when None) set to `value`."""
        p = self.pressure(x)
        if nodes is None:
            p[:] = value
        else:
            p[np.asarray(nodes)] = value

    def axial_force(self, R_full: np.ndarray, face: str) -> float:
        """Sum of the axial nodal residuals (reaction forces, N) over a named face."""
        return float(R_full[self.dof(self.mesh.nodes(face), 2)].sum())

    def fluid_flow(self, R_full: np.ndarray, face: str) -> float:
        """Sum of the pressure-equation residuals (nodal fluid flow, mm^3/s) over a named face."""
        return float(R_full[self.dof(self.mesh.nodes(face), 3)].sum())

    def face_area(self, face: str = "supply") -> float:
        """Reference area of the supply face of the model, mm^2."""
        if face != "supply":
            raise KeyError("face areas are kept for the supply face only")
        return float(self.fdA.sum())

    def column_weights(self) -> np.ndarray:
        """Area weight of each node column (lumped supply-face nodal areas), for face means."""
        nn = self.nnodes // (self.mesh.n_thickness + 1)
        w = np.zeros(self.nnodes)
        np.add.at(w, self.fquads, np.einsum("fq,qa->fa", self.fdA, self.fN))
        return w[-nn:]

    def constraint_mask(self, *, p_fixed: str, supply_uz: bool = True, rim_radial: bool = True,
                        drain_uz: bool = True, pin_axial_node: int | None = None) -> np.ndarray:
        """Constrained dofs: the model's geometric constraints (symmetry, axis, chamber wall when
        `rim_radial`); p = 0 on 'all' nodes (drained), 'drain', 'supply', 'drain+supply'
        (pressure control) or 'none'; optional axial platen (supply u_z) and drain u_z;
        `pin_axial_node`: fix u_z of that one node (the rigid-body axial constraint of a free disk)."""
        m = self.mesh
        mask = np.zeros(self.ndof, dtype=bool)
        self._geometric_constraints(mask, rim_radial)
        if drain_uz:
            mask[self.dof(m.nodes("drain"), 2)] = True
        if supply_uz:
            mask[self.dof(m.nodes("supply"), 2)] = True
        if pin_axial_node is not None:
            mask[self.dof(int(pin_axial_node), 2)] = True
        if p_fixed == "all":
            mask[3::4] = True
        elif p_fixed in ("drain", "supply"):
            mask[self.dof(m.nodes(p_fixed), 3)] = True
        elif p_fixed == "drain+supply":          # pressure-controlled permeation
            mask[self.dof(m.nodes("drain"), 3)] = True
            mask[self.dof(m.nodes("supply"), 3)] = True
        elif p_fixed != "none":
            raise ValueError(f"p_fixed must be all, drain, supply or none, not {p_fixed!r}")
        return mask

    def dofmap(self, name: str, **constraints) -> "DofMap":
        """The DofMap of a constraint set, built (pattern + solver analysis) on first use."""
        if name in self._dofmaps:
            return self._dofmaps[name]
        from cgfem.solver.linear import make_linear_solver

        constrained = self.constraint_mask(**constraints)
        gidx = np.full(self.ndof, -1, dtype=np.int64)
        free = np.flatnonzero(~constrained)
        gidx[free] = np.arange(free.size)
        nfree = free.size
        # sorted unique (row, column) pairs of the element blocks and every entry's position
        indptr, indices, pos_e, pos_f = sparsity.csr_pattern(
            self.tE.astype(np.int64), self.fquads.astype(np.int64), self.edofs.astype(np.int64),
            self.fdofs.astype(np.int64), gidx, self.nnodes, NDOF_NODE, nfree)
        dm = DofMap(name, constrained, free, indptr, indices, pos_e, pos_f,
                    make_linear_solver(self.linear_solver))
        self._dofmaps[name] = dm
        return dm

    def vtu_cells(self) -> tuple[str, np.ndarray]:
        """(meshio cell type, (ncells, nvertices) connectivity in VTK order) of the mesh."""
        return self.mesh.cell_type, np.ascontiguousarray(self.mesh.t_vtk.T)


class SpecimenModel(DiscreteModel):
    """The 3D quarter disk: trilinear hexahedra, two symmetry planes, node rotations at the rim."""

    kind = "quarter_disk"
    specimen_scale = 4.0      # a quarter disk with two symmetry planes

    def __init__(self, mesh: SpecimenMesh, linear_solver: str = "auto"):
        self.mesh = mesh
        self.linear_solver = linear_solver
        self.tE = mesh.t_skfem.T.copy()                       # (nel, 8) in skfem local order
        self.bases = _skfem_bases(mesh)
        self.nnodes, self.nel = mesh.nnodes, mesh.nel
        self.ndof = NDOF_NODE * self.nnodes
        self.edofs = (NDOF_NODE * self.tE[:, :, None] + np.arange(4)[None, None, :]).reshape(self.nel, 32)
        self.Qnode, self.rot_node = node_rotations(mesh)
        self.Qel = np.ascontiguousarray(self.Qnode[self.tE])
        self.rot_el = self.rot_node[self.tE].any(axis=1)
        self.fquads = mesh.face_quads("supply")
        self.fdofs = (NDOF_NODE * self.fquads[:, :, None] + np.arange(4)[None, None, :]).reshape(-1, 16)
        self.fdN, self.fN, self.fdA = _face_quadrature(mesh.p, self.fquads)
        self.Qf = np.ascontiguousarray(self.Qnode[self.fquads])
        self.rot_f = self.rot_node[self.fquads].any(axis=1)
        self._dofmaps: dict[str, DofMap] = {}
        nel, nqp = self.bases.dV.shape
        self._F = np.empty((nel, nqp, 3, 3))
        self._P = np.empty((nel, nqp, 3, 3))
        self._A = np.empty((nel, nqp, 3, 3, 3, 3))
        self._Ke = np.empty((nel, 32, 32))
        self._Re = np.empty((nel, 32))
        nf = self.fquads.shape[0]
        self._Kf = np.empty((nf, 16, 16))
        self._Rf = np.empty((nf, 16))

    # ---------------------------------------------------------------- dof helpers
    def face_load(self, traction_z: float) -> np.ndarray:
        """Consistent nodal forces (full dof vector) of a uniform axial traction (MPa) on the supply
        face, per reference area (a dead load)."""
        f = np.zeros(self.ndof)
        nodal = np.einsum("fq,qa->fa", self.fdA, self.fN) * traction_z
        np.add.at(f, NDOF_NODE * self.fquads + 2, nodal)
        return f

    def _geometric_constraints(self, mask: np.ndarray, rim_radial: bool) -> None:
        """Symmetry planes always; the chamber wall (u_r = 0 at the rim) when `rim_radial`.

        Rim nodes are always rotated (dofs u_r, u_t), so on a symmetry plane their normal
        displacement is u_t whether or not the chamber wall (u_r = 0) is imposed."""
        m = self.mesh
        rim = set(np.flatnonzero(self.rot_node).tolist())
        for name, comp in (("sym_x", 0), ("sym_y", 1)):
            nodes = m.nodes(name)
            plain = np.array([n for n in nodes if n not in rim], dtype=np.int64)
            on_rim = np.array([n for n in nodes if n in rim], dtype=np.int64)
            mask[self.dof(plain, comp)] = True
            mask[self.dof(on_rim, 1)] = True   # normal of a symmetry plane = +-e_t at the rim
        if rim_radial:
            mask[self.dof(m.nodes("outer"), 0)] = True

    def nodal_area(self) -> float:
        """Mean supply-face area per node (the scale of nodal forces in convergence tests)."""
        return np.pi * self.mesh.radius_mm ** 2 / 4.0 / self.mesh.nodes("supply").size

    def local_to_global(self, dx_local: np.ndarray) -> np.ndarray:
        """Rotate the displacement part of a dof vector from node-local to global components."""
        D = dx_local.reshape(self.nnodes, NDOF_NODE).copy()
        r = self.rot_node
        D[r, :3] = np.einsum("nij,nj->ni", self.Qnode[r], D[r, :3])
        return D.ravel()

    def deformation(self, x: np.ndarray, centroid: bool = False) -> np.ndarray:
        """F (nel, nqp, 3, 3) at the quadrature points (or (nel, 1, 3, 3) at the centroids)."""
        u, _ = self.split(x)
        ue = np.ascontiguousarray(u[self.tE])
        dN = self.bases.dNc if centroid else self.bases.dN
        F = np.empty(dN.shape[:2] + (3, 3))
        fk.deformation_gradient(dN, ue, F)
        return F

    # ---------------------------------------------------------------- kernels (Assembler)
    fused_kernel = True       # biphasic_fused: the solid tangent per point inside the element kernel

    def compute_F(self, u: np.ndarray, F: np.ndarray) -> np.ndarray:
        """F at the quadrature points into F (nel, nqp, 3, 3); returns J = det F (nel, nqp)."""
        J = np.empty(self.bases.dV.shape)
        fk.deformation_gradient_det(self.bases.dN, np.ascontiguousarray(u[self.tE]), F, J)
        return J

    def element_matrices(self, F, P, A, p, k, dk, Jn, c_mass, s_darcy, with_tangent, *,
                         fused=False, gs=None, params=None, status=None):
        """Element residuals and tangents of the u-p mixture into self._Re, self._Ke: from the
        stress P and tangent A at the points, or (`fused`) with the solid stress and tangent
        evaluated point by point inside the kernel from the growth state `gs` and `params`."""
        b = self.bases
        pe = np.ascontiguousarray(p[self.tE])
        if fused:
            prm = params
            fk.biphasic_fused(b.dN, b.Nq, b.dV, F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu,
                              prm.fib_dir, prm.fib_mod, pe, k, dk, Jn, c_mass, s_darcy, self.Qel,
                              self.rot_el, with_tangent, self._Ke, self._Re, status)
        else:
            fk.biphasic_elements(b.dN, b.Nq, b.dV, F, P, A, pe, k, dk, Jn, c_mass, s_darcy,
                                 self.Qel, self.rot_el, with_tangent, self._Ke, self._Re)

    def face_matrices(self, u, velocity_scaled: float, current_area: bool) -> None:
        """Prescribed inflow on the supply face into self._Rf, self._Kf."""
        uf = np.ascontiguousarray(u[self.fquads])
        fk.supply_flux_facets(self.fdN, self.fN, self.fdA, uf, velocity_scaled, current_area,
                              self.Qf, self.rot_f, self._Kf, self._Rf)
