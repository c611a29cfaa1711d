"""Quarter-disk hexahedral mesh of the explant (paper Fig. 4) with named faces and layer ids.

The cross-section is an O-grid: an n x n core block bounded by a bulged square, surrounded by a ring
of m elements out to the radius R, so a layer has n^2 + 2 n m quadrilaterals (n = 21, m = 5 gives the
paper's 651 per layer, 7812 hexahedra with 12 layers). `n_radial = n + m` counts the elements along
a radius. Coordinates in mm; z = 0 is the drain face, z = H the supply face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# skfem orders hexahedron vertices differently from VTK: vtk[k] = skfem[HEX_MAPPING[k]].
HEX_MAPPING = np.array([0, 3, 6, 2, 1, 5, 7, 4])
VTK_TO_SKFEM = np.array([int(np.where(HEX_MAPPING == i)[0][0]) for i in range(8)])


@dataclass(frozen=True)
class SpecimenMesh:
    """Arrays of the specimen mesh.

    p : (3, nnodes) reference coordinates, mm
    t_vtk : (8, nel) hexahedra in VTK vertex order (bottom face counter-clockwise, then top)
    layer : (nel,) layer index, 0 at the drain ... n_thickness - 1 at the supply
    node_layer : (nnodes,) node plane index 0 .. n_thickness
    node_column : (nnodes,) node column index 0 .. ncolumns - 1: the nodes of one column share
        their in-plane coordinates, one node per plane (the mesh is extruded)
    radius_mm, height_mm, n_thickness
    """

    p: np.ndarray
    t_vtk: np.ndarray
    layer: np.ndarray
    node_layer: np.ndarray
    node_column: np.ndarray
    radius_mm: float
    height_mm: float
    n_thickness: int
    cell_type: str = "hexahedron"   # meshio name of the cells in t_vtk

    @property
    def nnodes(self) -> int:
        return self.p.shape[1]

    @property
    def nel(self) -> int:
        return self.t_vtk.shape[1]

    @property
    def ncolumns(self) -> int:
        return int(self.node_column.max()) + 1

    def plane_nodes(self, plane: int) -> np.ndarray:
        """(ncolumns,) node of each column on node plane `plane` (0 = drain ... n_thickness = supply)."""
        on = np.flatnonzero(self.node_layer == plane)
        out = np.empty(self.ncolumns, dtype=np.int64)
        out[self.node_column[on]] = on
        return out

    @property
    def t_skfem(self) -> np.ndarray:
        if self.cell_type == "quad":      # skfem and VTK both order quads counter-clockwise
            return np.ascontiguousarray(self.t_vtk)
        return np.ascontiguousarray(self.t_vtk[VTK_TO_SKFEM])

    def to_skfem(self):
        """The scikit-fem mesh: MeshHex of the quarter disk, or MeshQuad of the meridian (r, z)."""
        if self.cell_type == "quad":
            from skfem import MeshQuad

            return MeshQuad(np.ascontiguousarray(self.p[[0, 2]]), self.t_skfem)
        from skfem import MeshHex

        return MeshHex(self.p, self.t_skfem)

    # --- named node sets -------------------------------------------------------------------
    def radial_distance(self) -> np.ndarray:
        return np.hypot(self.p[0], self.p[1])

    def nodes(self, name: str) -> np.ndarray:
        """Node indices of a named face: supply, drain, outer, sym_x (x = 0), sym_y (y = 0),
        axis (r = 0)."""
        tol = 1e-9 * max(self.radius_mm, 1.0)
        if name == "supply":
            mask = self.node_layer == self.n_thickness
        elif name == "drain":
            mask = self.node_layer == 0
        elif name == "outer":
            mask = self.radial_distance() > self.radius_mm * (1.0 - 1e-9)
        elif name == "sym_x":
            mask = np.abs(self.p[0]) < tol
        elif name == "sym_y":
            mask = np.abs(self.p[1]) < tol
        elif name == "axis":
            mask = self.radial_distance() < tol
        else:
            raise KeyError(f"unknown face {name!r}")
        return np.flatnonzero(mask)

    def axis_drain_node(self) -> int:
        """The drain-face node on the disk axis (x = y = 0)."""
        drain = self.nodes("drain")
        r = np.hypot(self.p[0, drain], self.p[1, drain])
        i = int(np.argmin(r))
        if r[i] > 1e-9 * self.radius_mm:
            raise ValueError("no drain-face node on the disk axis")
        return int(drain[i])

    def face_quads(self, name: str) -> np.ndarray:
        """(nfaces, 4) node indices of the supply or drain face quads, counter-clockwise seen from +z."""
        if name == "supply":
            quads = self.t_vtk[4:8, self.layer == self.n_thickness - 1]
        elif name == "drain":
            quads = self.t_vtk[0:4, self.layer == 0]
        else:
            raise KeyError(f"face quads only for supply/drain, not {name!r}")
        return np.ascontiguousarray(quads.T)


def _core_boundary(n: int, R: float, s_frac: float, c_frac: float, bulge: float) -> np.ndarray:
    """(2n+1, 2) curve from (s, 0) via the corner (c, c) to (0, s), bulged toward the circle."""
    s, c = s_frac * R, c_frac * R
    k = np.arange(2 * n + 1)
    w = np.minimum(k, n) / n
    v = np.maximum(k - n, 0) / n
    pts = np.empty((2 * n + 1, 2))
    lower = k <= n
    pts[lower, 0] = s + (c - s) * w[lower]
    pts[lower, 1] = c * w[lower]
    pts[~lower, 0] = c * (1.0 - v[~lower])
    pts[~lower, 1] = c + (s - c) * v[~lower]
    theta = 0.5 * np.pi * k / (2 * n)
    rho = np.linalg.norm(pts, axis=1)
    circ = rho[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return (1.0 - bulge) * pts + bulge * circ


def _coons(bottom, top, left, right) -> np.ndarray:
    """Transfinite (Coons) interpolation of four boundary curves; returns (nx+1, ny+1, 2)."""
    nx, ny = bottom.shape[0] - 1, left.shape[0] - 1
    a = np.linspace(0.0, 1.0, nx + 1)[:, None, None]
    b = np.linspace(0.0, 1.0, ny + 1)[None, :, None]
    ruled = (1 - b) * bottom[:, None] + b * top[:, None] + (1 - a) * left[None] + a * right[None]
    corners = ((1 - a) * (1 - b) * bottom[0] + a * (1 - b) * bottom[-1]
               + (1 - a) * b * top[0] + a * b * top[-1])
    return ruled - corners


def quarter_disk_section(n: int, m: int, R: float, s_frac=0.75, c_frac=0.60, bulge=0.2):
    """2D O-grid of the quarter disk: points (npts, 2) and counter-clockwise quads (nq, 4)."""
    curve = _core_boundary(n, R, s_frac, c_frac, bulge)
    s = s_frac * R
    line = np.linspace(0.0, s, n + 1)
    zero = np.zeros(n + 1)
    grid = _coons(
        bottom=np.stack([line, zero], 1),          # y = 0 edge, i = 0..n
        top=curve[n:][::-1],                        # j = n edge: (0, s) ... corner
        left=np.stack([zero, line], 1),             # x = 0 edge, j = 0..n
        right=curve[: n + 1],                       # i = n edge: (s, 0) ... corner
    )
    core_id = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = [[core_id[i, j], core_id[i + 1, j], core_id[i + 1, j + 1], core_id[i, j + 1]]
             for i in range(n) for j in range(n)]
    ring = np.empty((2 * n + 1, m + 1), dtype=np.int64)
    ring[: n + 1, 0] = core_id[n, :]
    ring[n + 1:, 0] = core_id[n - 1::-1, n]
    theta = 0.5 * np.pi * np.arange(2 * n + 1) / (2 * n)
    circle = R * np.stack([np.cos(theta), np.sin(theta)], 1)
    pts = [grid.reshape(-1, 2)]
    next_id = (n + 1) ** 2
    for r in range(1, m + 1):
        w = r / m
        layer_pts = (1.0 - w) * curve + w * circle
        if r == m:
            layer_pts = circle
        pts.append(layer_pts)
        ring[:, r] = next_id + np.arange(2 * n + 1)
        next_id += 2 * n + 1
    quads += [[ring[k, r], ring[k, r + 1], ring[k + 1, r + 1], ring[k + 1, r]]
              for k in range(2 * n) for r in range(m)]
    P = np.vstack(pts)
    Q = np.asarray(quads, dtype=np.int64)
    a, b, d = P[Q[:, 0]], P[Q[:, 1]], P[Q[:, 3]]
    clockwise = (b[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (d[:, 0] - a[:, 0]) < 0
    Q[clockwise] = Q[clockwise][:, ::-1]
    return P, Q


def split_radial(n_radial: int) -> tuple[int, int]:
    """Core and ring element counts for `n_radial` elements along a radius (26 -> 21 + 5)."""
    if n_radial < 2:
        raise ValueError("n_radial must be at least 2")
    m = max(1, int(round(n_radial * 5 / 26)))
    return n_radial - m, m


def quarter_disk(radius_mm: float = 1.6, height_mm: float = 0.29, n_thickness: int = 12,
                 n_radial: int = 26) -> SpecimenMesh:
    """Extrude the O-grid section into `n_thickness` equal layers."""
    n, m = split_radial(n_radial)
    P2, Q = quarter_disk_section(n, m, radius_mm)
    nn = P2.shape[0]
    z = np.linspace(0.0, height_mm, n_thickness + 1)
    p = np.vstack([np.tile(P2.T, (1, n_thickness + 1)), np.repeat(z, nn)[None, :]])
    t = np.vstack([np.hstack([Q + L * nn, Q + (L + 1) * nn]) for L in range(n_thickness)]).T
    layer = np.repeat(np.arange(n_thickness), Q.shape[0])
    node_layer = np.repeat(np.arange(n_thickness + 1), nn)
    node_column = np.tile(np.arange(nn), n_thickness + 1)
    return SpecimenMesh(np.ascontiguousarray(p), np.ascontiguousarray(t), layer, node_layer,
                        node_column, float(radius_mm), float(height_mm), int(n_thickness))


def scaled_jacobian(mesh: SpecimenMesh) -> np.ndarray:
    """Per-element minimum over the 8 corners of det[e1 e2 e3] / (|e1||e2||e3|) (1 = a box)."""
    X = mesh.p[:, mesh.t_vtk]  # (3, 8, nel)
    # corner k: edges to its three neighbours, ordered right-handed for VTK hexahedra
    nbrs = [(1, 3, 4), (2, 0, 5), (3, 1, 6), (0, 2, 7), (7, 5, 0), (4, 6, 1), (5, 7, 2), (6, 4, 3)]
    out = np.full(mesh.nel, np.inf)
    for k, (i, j, l) in enumerate(nbrs):
        e1, e2, e3 = (X[:, i] - X[:, k]), (X[:, j] - X[:, k]), (X[:, l] - X[:, k])
        det = np.einsum("ie,ie->e", np.cross(e1, e2, axis=0), e3)
        norm = np.linalg.norm(e1, axis=0) * np.linalg.norm(e2, axis=0) * np.linalg.norm(e3, axis=0)
        out = np.minimum(out, det / norm)
    return out


def meridian(radius_mm: float = 1.6, height_mm: float = 0.29, n_thickness: int = 12,
             n_radial: int = 26) -> SpecimenMesh:
    """The meridian half-plane (r, z) of the disk for the axisymmetric model: `n_radial` equal
    element columns from the axis to the radius, `n_thickness` equal layers.

    Points are stored as 3D coordinates (r, 0, z), i.e. the section at azimuth 0, so that current
    positions, heights, the rim radius and the ParaView file read as in the quarter disk. Node =
    plane * (n_radial + 1) + column; quads counter-clockwise in (r, z), layer-major.
    """
    if n_radial < 2:
        raise ValueError("n_radial must be at least 2")
    nn = n_radial + 1
    r = np.linspace(0.0, radius_mm, nn)
    z = np.linspace(0.0, height_mm, n_thickness + 1)
    p = np.vstack([np.tile(r, n_thickness + 1), np.zeros(nn * (n_thickness + 1)),
                   np.repeat(z, nn)])
    i = np.arange(n_radial)
    quads = [np.stack([L * nn + i, L * nn + i + 1, (L + 1) * nn + i + 1, (L + 1) * nn + i])
             for L in range(n_thickness)]
    t = np.hstack(quads)
    layer = np.repeat(np.arange(n_thickness), n_radial)
    node_layer = np.repeat(np.arange(n_thickness + 1), nn)
    node_column = np.tile(np.arange(nn), n_thickness + 1)
    return SpecimenMesh(np.ascontiguousarray(p), np.ascontiguousarray(t), layer, node_layer,
                        node_column, float(radius_mm), float(height_mm), int(n_thickness), "quad")
