"""The discretisation interface (`DiscreteModel`) and the 3D quarter disk (`SpecimenModel`).

`DiscreteModel` declares every operation that code outside `cgfem.fem` (protocol, post-processing,
I/O, the solver) asks of a discretised specimen; `docs/DEV_CONTRACT.md` is its contract.
`NodalModel` is the shared implementation of the two discretisations in the package (nodal
elements on an extruded mesh, 4 state slots per node); `cgfem.fem.build_model` picks one.

Everything is total Lagrangian on the day-0 mesh, so shape gradients, weights, the element dof
table and, per constraint set, the sparse pattern are computed once. Dofs of the quarter disk are
node-major, 4 per node: (u_x, u_y, u_z, p), with (u_x, u_y) replaced by (u_r, u_t) at nodes on the
outer cylinder (node rotations), so the frictionless chamber wall is u_r = 0.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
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


@dataclass(eq=False)
class DofMap:
    """Free dofs of one constraint set and the fixed CSR pattern of the free-free block.

    Compared and hashed by identity: the solver layer keys its per-constraint-set objects (the
    linear solver and its factorization, `cgfem.solver.linear.solver_for`) by the DofMap."""

    name: str
    constrained: np.ndarray  # (ndof,) bool
    free: np.ndarray         # (nfree,) indices
    indptr: np.ndarray
    indices: np.ndarray
    pos_e: np.ndarray        # (nel, nde, nde) position in data or -1
    pos_f: np.ndarray        # (nf, ndf, ndf)
    #: counters the Newton iteration keeps per constraint set (run.json "dofmaps")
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

    def released_by(self, other: "DofMap") -> np.ndarray:
        """(ndof,) bool: the dofs constrained here that `other` leaves free."""
        return self.constrained & ~other.constrained


@dataclass(frozen=True)
class ColumnLayout:
    """What the confined-column reduction (cgfem/protocol/predictor.py) needs of a discretisation:
    its node planes and element layers through the thickness."""

    node_layer: np.ndarray   # (nnodes,) node plane 0 (drain) .. n_thickness (supply)
    layer: np.ndarray        # (nel,) element layer 0 (drain side) .. n_thickness - 1
    Z: np.ndarray            # (nnodes,) reference axial coordinate, mm
    n_thickness: int
    height_mm: float         # reference height of the specimen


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


class DiscreteModel(ABC):
    """What code outside `cgfem.fem` may ask of a discretised specimen (docs/DEV_CONTRACT.md).

    A new discretisation subclasses this (or `NodalModel`, which implements the state layout,
    the constraint sets, faces and centroid interpolation for nodal elements on an extruded mesh)
    and implements every abstract method; `cgfem.fem.build_model` is where it is chosen. Units:
    mm, s, MPa (forces N, flows mm^3/s). The state vector x has `ndof` entries; its displacement
    components are (u_1, u_2, u_3) with u_3 axial, and its pore pressures are read and written
    through `split` / `pressure` / `set_pressure` only.
    """

    # data every discretisation sets (tests/test_architecture.py checks them on both models)
    kind: str                  # the config's mesh.kind
    specimen_scale: float      # full-specimen masses, wet weights, forces = scale x model values
    linear_solver: str         # solver.linear of the config, for the solver layer
    mesh: SpecimenMesh         # geometry: p (3, nnodes) mm, nodes(name), layer, node_layer, ...
    nnodes: int
    nel: int
    ndof: int
    fused_kernel: bool         # element_matrices evaluates the solid stress itself (fused=True)
    edofs: np.ndarray          # (nel, nde) state index of each element dof
    fdofs: np.ndarray          # (nf, ndf) state index of each supply-face dof

    # ------------------------------------------------------------------ state
    @abstractmethod
    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Views of x: displacement (nnodes, 3) mm (u_3 axial) and pore pressure (nnodes,) MPa."""

    @abstractmethod
    def pressure(self, x: np.ndarray) -> np.ndarray:
        """(nnodes,) view of the pore pressure in x, MPa."""

    @abstractmethod
    def set_pressure(self, x: np.ndarray, value: float, nodes=None) -> None:
        """In place: pore pressure (MPa) of `nodes` (all when None) set to `value`."""

    @abstractmethod
    def local_to_global(self, dx_local: np.ndarray) -> np.ndarray:
        """A full increment (ndof,) in the dof components of the linear systems turned into the
        components of the state vector (node rotations); may return its argument."""

    # ------------------------------------------------------------------ constraint sets
    @abstractmethod
    def bc_spec(self, name: str) -> dict:
        """The constraint keywords of a named boundary-condition set (BC_SETS); KeyError if unknown."""

    @abstractmethod
    def bc(self, name: str) -> DofMap:
        """The DofMap of a named boundary-condition set (built once, then cached)."""

    @abstractmethod
    def dofmap(self, name: str, **constraints) -> DofMap:
        """The DofMap of an ad-hoc constraint set (keywords of `constraint_mask`), cached by name."""

    @abstractmethod
    def constraint_mask(self, *, p_fixed: str, supply_uz: bool = True, rim_radial: bool = True,
                        drain_uz: bool = True, pin_axial_node: int | None = None) -> np.ndarray:
        """(ndof,) bool: the constrained dofs of a constraint set."""

    @property
    @abstractmethod
    def dofmaps(self) -> dict:
        """The DofMaps built so far, by name (for statistics)."""

    @abstractmethod
    def released_dofs(self, dm_from: DofMap, dm_to: DofMap) -> np.ndarray:
        """(ndof,) bool: the dofs `dm_from` constrains and `dm_to` frees (their reactions become
        dead loads when the constraints are removed)."""

    # ------------------------------------------------------------------ faces and reactions
    @abstractmethod
    def axial_force(self, R_full: np.ndarray, face: str) -> float:
        """Sum of the axial nodal residuals (reaction force, N) over a named face of the model."""

    @abstractmethod
    def fluid_flow(self, R_full: np.ndarray, face: str) -> float:
        """Sum of the pressure-equation residuals (nodal fluid flow, mm^3/s) over a named face."""

    @abstractmethod
    def face_area(self, face: str = "supply") -> float:
        """Reference area of the supply face of the model, mm^2."""

    @abstractmethod
    def face_load(self, traction_z: float) -> np.ndarray:
        """(ndof,) consistent nodal forces (N) of a uniform axial dead traction (MPa) on the supply face."""

    @abstractmethod
    def axis_drain_node(self) -> int:
        """The drain-face node on the disk axis (carries the rigid-body u_3 constraint of a free disk)."""

    @abstractmethod
    def nodal_area(self) -> float:
        """Mean supply-face area per node, mm^2 (the scale of nodal forces in convergence tests)."""

    # ------------------------------------------------------------------ node planes and columns
    @property
    @abstractmethod
    def node_layer(self) -> np.ndarray:
        """(nnodes,) node plane of each node: 0 = drain face ... mesh.n_thickness = supply face."""

    @property
    @abstractmethod
    def node_column(self) -> np.ndarray:
        """(nnodes,) node column of each node: one node per plane, fixed in-plane reference position."""

    @abstractmethod
    def plane_nodes(self, plane: int) -> np.ndarray:
        """(ncolumns,) node of each column on a node plane (0 = drain ... n_thickness = supply)."""

    @abstractmethod
    def column_weights(self) -> np.ndarray:
        """(ncolumns,) area weight (mm^2) of each node column: the lumped supply-face nodal areas."""

    @abstractmethod
    def column_layout(self) -> ColumnLayout | None:
        """The node planes and layers of the confined-column reduction, or None without one."""

    # ------------------------------------------------------------------ fields
    @abstractmethod
    def deformation(self, x: np.ndarray, centroid: bool = False) -> np.ndarray:
        """F (nel, nqp, 3, 3) at the quadrature points, or (nel, 1, 3, 3) at the element centroids,
        in the frame of the displacement components."""

    @abstractmethod
    def element_volumes(self, x: np.ndarray | None = None) -> np.ndarray:
        """(nel,) element volumes, mm^3: reference (x None) or current (sum_q det F dV)."""

    @abstractmethod
    def centroid_values(self, nodal: np.ndarray) -> np.ndarray:
        """(nel,) a nodal field (nnodes,) interpolated to the element centroids."""

    @abstractmethod
    def centroid_gradient(self, nodal: np.ndarray, F: np.ndarray | None = None) -> np.ndarray:
        """(nel, 3) gradient of a nodal field at the centroids: the reference gradient Grad_X,
        or with F (nel, 3, 3) the current gradient F^-T Grad_X (per mm)."""

    @abstractmethod
    def centroid_positions(self, x: np.ndarray) -> np.ndarray:
        """(nel, 3) current centroid positions (mm) of the elements in state x."""

    @abstractmethod
    def unconfined_params(self, params):
        """The material constants of states without radial confinement (the free release): `params`
        itself, or the discretisation's substitute (the axisymmetric azimuthal average)."""

    @abstractmethod
    def vtu_cells(self) -> tuple[str, np.ndarray]:
        """(meshio cell type, (ncells, nvertices) connectivity in VTK order) of the mesh."""

    # ------------------------------------------------------------------ kernel hooks (Assembler)
    @abstractmethod
    def compute_F(self, u: np.ndarray, F: np.ndarray) -> np.ndarray:
        """F at the quadrature points into F (nel, nqp, 3, 3); returns J = det F (nel, nqp)."""

    @abstractmethod
    def element_matrices(self, F, P, A, p, k, dk, Jn, c_mass, s_darcy, with_tangent, *,
                         fused=False, gs=None, params=None, status=None) -> None:
        """Element residuals (nel, nde) and tangents (nel, nde, nde) of the u-p mixture into the
        model's block buffers `_Re`, `_Ke`."""

    @abstractmethod
    def face_matrices(self, u, velocity_scaled: float, current_area: bool) -> None:
        """Prescribed inflow on the supply face into the buffers `_Rf` (nf, ndf), `_Kf` (nf, ndf, ndf)."""


class NodalModel(DiscreteModel):
    """Nodal elements on an extruded mesh, NDOF_NODE = 4 state slots per node (u_1, u_2, u_3, p).

    Shared by `SpecimenModel` (the 3D quarter disk) and `cgfem.fem.axisymmetric.AxisymmetricModel`
    (the meridian plane, u_theta always constrained, so it never reaches the linear system).
    Subclasses set the mesh, the quadrature `bases` and connectivity `tE`, the element and
    supply-face dof tables `edofs` / `fdofs`, the supply-face tables `fquads`, `fN`, `fdA`, and
    implement the kinematics, the element kernels and `_geometric_constraints`.
    """

    kind = "abstract"
    specimen_scale = 1.0

    def _check_node_planes(self) -> None:
        """The mesh is extruded: every node is on one (node plane, column), every column has one
        node per plane, and the nodes of a column share their in-plane reference coordinates."""
        m = self.mesh
        nl, nc = np.asarray(m.node_layer), np.asarray(m.node_column)
        nplanes, ncol = m.n_thickness + 1, m.ncolumns
        ok = (nl.shape == nc.shape == (m.nnodes,) and nl.min() == 0 and nl.max() == m.n_thickness
              and nc.min() == 0 and nplanes * ncol == m.nnodes
              and np.unique(nl * ncol + nc).size == m.nnodes)
        if ok:
            base = m.plane_nodes(0)
            ok = bool(np.allclose(m.p[:2], m.p[:2, base[nc]]))
        if not ok:
            raise ValueError("the discretisation needs an extruded mesh: one node per node plane "
                             "and column, the nodes of a column at the same in-plane position "
                             "(mesh.node_layer, mesh.node_column)")

    def _allocate_workspace(self, element_dofs: int, face_dofs: int) -> None:
        """Per-point F, P, A and per-element / per-supply-face matrix and vector buffers, reused by
        every assembly (`bases`, `fquads` set; `element_dofs`, `face_dofs`: dofs of one element
        and one supply face in the element kernels); and the empty cache of constraint sets."""
        self._dofmaps = {}
        nel, nqp = self.bases.dV.shape
        self._F = np.empty((nel, nqp, 3, 3))
        self._P = np.empty((nel, nqp, 3, 3))
        self._A = np.empty((nel, nqp, 3, 3, 3, 3))
        self._Ke = np.empty((nel, element_dofs, element_dofs))
        self._Re = np.empty((nel, element_dofs))
        nf = self.fquads.shape[0]
        self._Kf = np.empty((nf, face_dofs, face_dofs))
        self._Rf = np.empty((nf, face_dofs))

    # ---------------------------------------------------------------- named boundary conditions
    def bc_spec(self, name: str) -> dict:
        if name not in BC_SETS:
            raise KeyError(f"unknown boundary-condition set {name!r}; known: {sorted(BC_SETS)}")
        spec = dict(BC_SETS[name])
        if spec.pop("pin_axis_drain", False):
            spec["pin_axial_node"] = self.axis_drain_node()
        return spec

    def bc(self, name: str) -> DofMap:
        return self.dofmap(name, **self.bc_spec(name))

    @property
    def dofmaps(self) -> dict:
        return self._dofmaps

    def released_dofs(self, dm_from: DofMap, dm_to: DofMap) -> np.ndarray:
        return dm_from.released_by(dm_to)

    def axis_drain_node(self) -> int:
        return self.mesh.axis_drain_node()

    # ---------------------------------------------------------------- dofs and state
    def dof(self, nodes, comp: int) -> np.ndarray:
        return NDOF_NODE * np.asarray(nodes) + comp

    def split(self, x: np.ndarray):
        X = x.reshape(self.nnodes, NDOF_NODE)
        return X[:, :3], X[:, 3]

    def pressure(self, x: np.ndarray) -> np.ndarray:
        return x.reshape(self.nnodes, NDOF_NODE)[:, 3]

    def set_pressure(self, x: np.ndarray, value: float, nodes=None) -> None:
        p = self.pressure(x)
        if nodes is None:
            p[:] = value
        else:
            p[np.asarray(nodes)] = value

    def axial_force(self, R_full: np.ndarray, face: str) -> float:
        return float(R_full[self.dof(self.mesh.nodes(face), 2)].sum())

    def fluid_flow(self, R_full: np.ndarray, face: str) -> float:
        return float(R_full[self.dof(self.mesh.nodes(face), 3)].sum())

    def face_area(self, face: str = "supply") -> float:
        if face != "supply":
            raise KeyError("face areas are kept for the supply face only")
        return float(self.fdA.sum())

    def face_load(self, traction_z: float) -> np.ndarray:
        f = np.zeros(self.ndof)
        nodal = np.einsum("fq,qa->fa", self.fdA, self.fN) * traction_z
        np.add.at(f, NDOF_NODE * self.fquads + 2, nodal)
        return f

    # ---------------------------------------------------------------- node planes and columns
    @property
    def node_layer(self) -> np.ndarray:
        return self.mesh.node_layer

    @property
    def node_column(self) -> np.ndarray:
        return self.mesh.node_column

    def plane_nodes(self, plane: int) -> np.ndarray:
        return self.mesh.plane_nodes(plane)

    def column_weights(self) -> np.ndarray:
        w = np.zeros(self.nnodes)
        np.add.at(w, self.fquads, np.einsum("fq,qa->fa", self.fdA, self.fN))
        return w[self.plane_nodes(self.mesh.n_thickness)]

    def column_layout(self) -> ColumnLayout:
        m = self.mesh
        return ColumnLayout(m.node_layer, m.layer, m.p[2], m.n_thickness, m.height_mm)

    # ---------------------------------------------------------------- constraint sets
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

    @abstractmethod
    def _geometric_constraints(self, mask: np.ndarray, rim_radial: bool) -> None:
        """In place: the dofs held by the model's geometry (symmetry planes, axis; the chamber
        wall when `rim_radial`)."""

    def dofmap(self, name: str, **constraints) -> DofMap:
        if name in self._dofmaps:
            return self._dofmaps[name]
        constrained = self.constraint_mask(**constraints)
        gidx = np.full(self.ndof, -1, dtype=np.int64)
        free = np.flatnonzero(~constrained)
        gidx[free] = np.arange(free.size)
        nfree = free.size
        # sorted unique (row, column) pairs of the element blocks and every entry's position
        indptr, indices, pos_e, pos_f = sparsity.csr_pattern(
            self.tE.astype(np.int64), self.fquads.astype(np.int64), self.edofs.astype(np.int64),
            self.fdofs.astype(np.int64), gidx, self.nnodes, NDOF_NODE, nfree)
        dm = DofMap(name, constrained, free, indptr, indices, pos_e, pos_f)
        self._dofmaps[name] = dm
        return dm

    # ---------------------------------------------------------------- fields
    def element_volumes(self, x: np.ndarray | None = None) -> np.ndarray:
        if x is None:
            return self.bases.vol
        return np.einsum("eq,eq->e", np.linalg.det(self.deformation(x)), self.bases.dV)

    def centroid_values(self, nodal: np.ndarray) -> np.ndarray:
        return nodal[self.tE] @ self.bases.Nc[0]

    def centroid_gradient(self, nodal: np.ndarray, F: np.ndarray | None = None) -> np.ndarray:
        G = np.einsum("ea,eaI->eI", nodal[self.tE], self.bases.dNc[:, 0])
        if F is None:
            return G
        return np.einsum("eIi,eI->ei", np.linalg.inv(F), G)          # F^-T Grad_X

    def centroid_positions(self, x: np.ndarray) -> np.ndarray:
        u, _ = self.split(x)
        return (self.mesh.p[:, self.tE] + u[self.tE].transpose(2, 0, 1)).mean(axis=2).T

    def unconfined_params(self, params):
        return params

    def vtu_cells(self) -> tuple[str, np.ndarray]:
        return self.mesh.cell_type, np.ascontiguousarray(self.mesh.t_vtk.T)


class SpecimenModel(NodalModel):
    """The 3D quarter disk: trilinear hexahedra, two symmetry planes, node rotations at the rim."""

    kind = "quarter_disk"
    specimen_scale = 4.0      # a quarter disk with two symmetry planes

    def __init__(self, mesh: SpecimenMesh, linear_solver: str = "auto"):
        self.mesh = mesh
        self._check_node_planes()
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
        self._allocate_workspace(32, 16)

    # ---------------------------------------------------------------- constraints and scales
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
