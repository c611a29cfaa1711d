"""Figs. 11-12: the released specimen's section, from ``vtu/released_day_NNN.vtu``.

The section is the plane y = min(y) of the file: the quarter disk's symmetry plane y = 0 (faces of
its hexahedra) or the axisymmetric meridian itself (its quadrilaterals); both are read by the same
code, which keeps every cell face with all four nodes on that plane.
``fig11_pg(released, out, ...)`` / ``fig12_col(released, out, ...)`` take a meshio Mesh or the path of the
VTU with cell data phi_pg_norm / phi_col_norm and point data displacement_mm.
"""

from __future__ import annotations

from pathlib import Path

from cgfem.errors import InputError
from cgfem.figures.style import figure, rc, save

__all__ = ["fig11_pg", "fig12_col", "load_mesh", "released_section"]


def load_mesh(released):
    if isinstance(released, (str, Path)):
        import meshio

        path = Path(released)
        if not path.is_file():
            raise InputError(f"{path}: not found")
        try:
            return meshio.read(path)
        except Exception as exc:  # meshio raises many types for a bad file
            raise InputError(f"{path}: unreadable VTU ({type(exc).__name__}: {exc})") from None
    return released


def released_section(released, field: str):
    """The cell faces on the plane y = min(y) of a released-specimen VTU: the quarter disk's symmetry
    plane y = 0 (faces of its hexahedra) or the axisymmetric meridian (its quadrilaterals, which lie in
    y = 0 themselves). A cell contributes the face of its four nodes on the plane.

    Returns (faces (nf, 4) node ids ordered around each face, values (nf,) of cell ``field`` of the cell
    owning each face, points (nn, 3) reference coordinates, displacement (nn, 3))."""
    import numpy as np

    mesh = load_mesh(released)
    if "displacement_mm" not in mesh.point_data:
        raise InputError("released VTU: missing point data displacement_mm")
    if field not in mesh.cell_data:
        raise InputError(f"released VTU: missing cell data {field}")
    blocks = [(i, b) for i, b in enumerate(mesh.cells) if b.type in ("hexahedron", "quad")]
    if not blocks:
        raise InputError("released VTU: no hexahedron or quad cells")
    pts = np.asarray(mesh.points, dtype=float)
    u = np.asarray(mesh.point_data["displacement_mm"], dtype=float).reshape(len(pts), -1)
    if u.shape[1] < 3:
        u = np.pad(u, ((0, 0), (0, 3 - u.shape[1])))
    extent = float(np.ptp(pts, axis=0).max()) or 1.0
    on = np.abs(pts[:, 1] - pts[:, 1].min()) <= 1e-7 * extent
    faces, values = [], []
    for i, b in blocks:
        cells = np.asarray(b.data)
        hit = on[cells]
        sel = hit.sum(axis=1) == 4
        faces.append(cells[sel][hit[sel]].reshape(-1, 4))
        values.append(np.asarray(mesh.cell_data[field][i]).reshape(len(cells), -1)[sel, 0])
    faces, values = np.concatenate(faces), np.concatenate(values)
    if not len(faces):
        raise InputError("released VTU: no cell faces on the y = 0 section plane")
    xz = pts[faces][:, :, [0, 2]]
    c = xz.mean(axis=1, keepdims=True)
    order = np.argsort(np.arctan2(xz[:, :, 1] - c[:, :, 1], xz[:, :, 0] - c[:, :, 0]), axis=1)
    return np.take_along_axis(faces, order, axis=1), values, pts, u


def _section_coordinates(pts, u, scale: float, scale_part: str):
    """Plotted (x, z) of the nodes: X + scale u ("displacement"), or the best uniform stretch of the
    section plus ``scale`` times the rest ("nonuniform": true overall size, curvature exaggerated)."""
    import numpy as np

    X = pts[:, [0, 2]]
    x = X + u[:, [0, 2]]
    if scale_part == "displacement":
        return X + scale * u[:, [0, 2]]
    if scale_part != "nonuniform":
        raise InputError(f"scale_part: expected displacement or nonuniform, got {scale_part}")
    lam_r = float(X[:, 0] @ x[:, 0]) / max(float(X[:, 0] @ X[:, 0]), 1e-300)  # x = lam_r X (axis fixed)
    A = np.column_stack([X[:, 1], np.ones(len(X))])
    (lam_z, z0), *_ = np.linalg.lstsq(A, x[:, 1], rcond=None)
    uniform = np.column_stack([lam_r * X[:, 0], lam_z * X[:, 1] + z0])
    return uniform + scale * (x - uniform)


def _fig_released(name, released, out, field, label, title, scale, scale_part, z_stretch, mirror):
    import matplotlib
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize

    faces, values, pts, u = released_section(released, field)
    xy = _section_coordinates(pts, u, scale, scale_part)
    verts = xy[faces]
    X0 = pts[faces][:, :, [0, 2]]
    if mirror:
        verts = np.concatenate([verts, verts * np.array([-1.0, 1.0])])
        X0 = np.concatenate([X0, X0 * np.array([-1.0, 1.0])])
        values = np.concatenate([values, values])
    vmin, vmax = float(np.nanmin(values)), float(np.nanmax(values))
    if vmax - vmin < 1e-9 * max(abs(vmax), 1.0):
        vmin, vmax = vmin - 0.005, vmax + 0.005
    what = {"displacement": f"displacement \u00d7 {scale:g}",
            "nonuniform": f"non-uniform part of the displacement \u00d7 {scale:g}"}[scale_part]
    with rc():
        fig = figure(name)
        ax = fig.subplots()
        coll = PolyCollection(verts, array=values, cmap=matplotlib.colormaps["viridis"],
                              norm=Normalize(vmin, vmax), edgecolors="0.25", linewidths=0.15)
        ax.add_collection(coll)
        # outline of the day-0 section
        x_lo, x_hi = X0[:, :, 0].min(), X0[:, :, 0].max()
        z_lo, z_hi = X0[:, :, 1].min(), X0[:, :, 1].max()
        ax.plot([x_lo, x_hi, x_hi, x_lo, x_lo], [z_lo, z_lo, z_hi, z_hi, z_lo], color="0.4", linestyle="--",
                linewidth=0.9)
        ax.autoscale_view()
        ax.margins(x=0.02, y=0.12)
        if z_stretch is None:  # fill the axes: drawn height/width about 0.3, rounded down to a nice factor
            allz = np.concatenate([verts[:, :, 1].ravel(), [z_lo, z_hi]])
            allx = np.concatenate([verts[:, :, 0].ravel(), [x_lo, x_hi]])
            want = 0.3 * float(np.ptp(allx)) / max(float(np.ptp(allz)), 1e-12)
            nice = [f for f in (1, 1.5, 2, 2.5, 3, 4, 5, 6, 8, 10, 15, 20) if f <= want]
            z_stretch = nice[-1] if nice else 1.0
        ax.set_aspect(z_stretch)
        ax.set_xlabel("radial position x (mm), section y = 0" + (", mirrored about the axis" if mirror else ""))
        ax.set_ylabel("z (mm)" + (f"  [drawn \u00d7{z_stretch:g}]" if z_stretch != 1 else ""))
        ax.set_title(f"{title}\ndeformation: {what}" + (f"; z axis stretched \u00d7{z_stretch:g}"
                                                       if z_stretch != 1 else "") + "; dashed: day-0 specimen")
        fig.colorbar(coll, ax=ax, label=label, shrink=0.9, pad=0.01)
        return save(fig, out)


def fig11_pg(released, out, day: int | None = None, scale: float = 5.0, scale_part: str = "nonuniform",
             z_stretch: float | None = None, mirror: bool = True) -> Path:
    """Released specimen, PG volume fraction normalised by day 0 (cell data phi_pg_norm) on the y = 0 section."""
    title = "Released specimen" + (f", day {day}" if day is not None else "") + ": PG volume fraction / day 0"
    return _fig_released("fig11_pg", released, out, "phi_pg_norm", "\u03c6$_{PG}$ / \u03c6$_{PG}$(day 0)  (-)",
                         title, scale, scale_part, z_stretch, mirror)


def fig12_col(released, out, day: int | None = None, scale: float = 5.0, scale_part: str = "nonuniform",
              z_stretch: float | None = None, mirror: bool = True) -> Path:
    """Released specimen, COL volume fraction normalised by day 0 (cell data phi_col_norm) on the y = 0 section."""
    title = "Released specimen" + (f", day {day}" if day is not None else "") + ": COL volume fraction / day 0"
    return _fig_released("fig12_col", released, out, "phi_col_norm",
                         "\u03c6$_{COL}$ / \u03c6$_{COL}$(day 0)  (-)", title, scale, scale_part, z_stretch, mirror)
