"""The one place that knows which discretisation a config asks for.

`build_model(cfg.mesh, radius_mm=..., height_mm=..., linear_solver=cfg.solver.linear)`: the 3D
quarter disk of hexahedra (`mesh.kind: quarter_disk`, `cgfem.fem.model.SpecimenModel` on
`cgfem.mesh.quarter_disk`) or the axisymmetric meridian plane (`mesh.kind: axisymmetric`,
`cgfem.fem.axisymmetric.AxisymmetricModel` on `cgfem.mesh.meridian`, with the config's fibre frame
for the free release, `DiscreteModel.unconfined_params`). A new discretisation is added here and in
`cgfem.fem.sizes` (its size estimate); nothing outside `cgfem.fem` changes (docs/DEV_CONTRACT.md).
"""

from __future__ import annotations

from cgfem.fem.model import DiscreteModel, SpecimenModel
from cgfem.mesh import SpecimenMesh, meridian, quarter_disk

#: the mesh generator of each mesh.kind: (radius_mm, height_mm, n_thickness, n_radial) -> SpecimenMesh
MESHES = {"quarter_disk": quarter_disk, "axisymmetric": meridian}


def build_mesh(mesh_cfg, radius_mm: float, height_mm: float) -> SpecimenMesh:
    """The reference mesh of `mesh_cfg` (the config's `mesh` section) for a disk of that size."""
    if mesh_cfg.kind not in MESHES:
        raise ValueError(f"unknown mesh.kind {mesh_cfg.kind!r}; known: {sorted(MESHES)}")
    return MESHES[mesh_cfg.kind](radius_mm, height_mm, mesh_cfg.n_thickness, mesh_cfg.n_radial)


def build_model(mesh_cfg, *, radius_mm: float, height_mm: float, linear_solver: str = "auto",
                mesh: SpecimenMesh | None = None) -> DiscreteModel:
    """The discretised specimen of `mesh_cfg` (the config's `mesh` section).

    `mesh`: a mesh built elsewhere (e.g. a test's); its cells choose the model (quads: the
    axisymmetric meridian, hexahedra: the 3D quarter disk)."""
    if mesh is None:
        mesh = build_mesh(mesh_cfg, radius_mm, height_mm)
    if mesh.cell_type == "quad":
        from cgfem.fem.axisymmetric import AxisymmetricModel

        return AxisymmetricModel(mesh, linear_solver, fiber_frame=mesh_cfg.fiber_frame,
                                 azimuth_samples=mesh_cfg.azimuth_samples)
    return SpecimenModel(mesh, linear_solver)
