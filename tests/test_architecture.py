"""The house rules of the code (docs/DEV_CONTRACT.md), checked on the syntax trees of the package.

* `cgfem.fem` (with the mesh generators of `cgfem.mesh`) owns the discretisation: code outside it imports no concrete model class and no
  module of a particular discretisation, reads no element internals (`.tE`, `.bases`) and never
  branches on the kind of mesh; it uses the factory `cgfem.fem.build_model` and the interface
  `cgfem.fem.model.DiscreteModel` only.
* `cgfem.fem` and `cgfem.mesh` import neither the solver layer nor the protocol (the solver attaches its own
  objects to a constraint set, `cgfem.solver.linear.solver_for`).
* Protocol, post-processing and I/O code never index dofs or reach into a model's internals.
* Both discretisations implement the whole interface.
"""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import numpy as np
import pytest
from support import small_config

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cgfem", "cgfem_cli")
#: modules of one discretisation or of the model internals (the factory and the interface are open)
CONCRETE_MODULES = ("cgfem.fem.axisymmetric", "cgfem.fem.kernels", "cgfem.fem.axi_kernels")
CONCRETE_NAMES = {"SpecimenModel", "AxisymmetricModel", "NodalModel", "azimuthal_average_params",
                  "node_rotations", "Bases"}
#: the config schema validates mesh.kind itself (which options go with which kind)
KIND_EXEMPT = {"cgfem/config/schema.py"}


#: the discretisation: the fem package and the mesh generators its models are built on
DISCRETISATION = ("cgfem/fem/", "cgfem/mesh.py")


def _sources(discretisation=False):
    """(path, syntax tree) of the modules outside the discretisation (or of the discretisation)."""
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            rel = f.relative_to(ROOT).as_posix()
            if rel.startswith(DISCRETISATION) != discretisation:
                continue
            yield rel, ast.parse(f.read_text(), filename=rel)


def _imports(tree):
    """(module, imported name or None, line) of every import, function-level ones included."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, None, node.lineno
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for a in node.names:
                yield node.module, a.name, node.lineno


def _dotted(node) -> str:
    """'a.b.c' of a Name/Attribute chain ('' for anything else)."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return ""


def _is_kind(node, aliases=frozenset()) -> bool:
    """An expression naming the kind of a mesh or model: `<...>mesh.kind`, `<...>model.kind`,
    `<...>.cell_type`, `<...>.mesh_kind`, or a variable assigned from one of these."""
    name = _dotted(node)
    if not name:
        return False
    parts = name.split(".")
    return (name in aliases or parts[-1] in ("cell_type", "mesh_kind")
            or (parts[-1] == "kind" and len(parts) >= 2 and parts[-2] in ("mesh", "model", "m")))


def _kind_aliases(tree) -> set:
    """Names assigned from a kind expression (`kind = cfg.mesh.kind`, `kind, s = cfg.mesh.kind, 1`)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign):
            for target in node.targets:
                pairs = [(target, node.value)]
                if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple):
                    pairs = list(zip(target.elts, node.value.elts))
                out |= {t.id for t, v in pairs if isinstance(t, ast.Name) and _is_kind(v)}
    return out


def _kind_branches(tree):
    aliases = frozenset(_kind_aliases(tree))
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            if any(_is_kind(x, aliases) for x in [node.left, *node.comparators]):
                yield node.lineno
        elif isinstance(node, ast.Subscript) and _is_kind(node.slice, aliases):
            # a table indexed by the kind (dispatch by kind outside fem)
            yield node.lineno
        elif isinstance(node, ast.Match) and _is_kind(node.subject, aliases):
            yield node.lineno


def test_rules_catch_what_they_forbid():
    """The detectors themselves on small offending snippets (a rule that sees nothing is no rule)."""
    bad = ast.parse("from cgfem.fem.model import SpecimenModel\n"
                    "import cgfem.fem.axisymmetric\n"
                    "if cfg.mesh.kind == 'axisymmetric': pass\n"
                    "ok = sp.model.kind != 'x'\n"
                    "q = mesh.cell_type == 'quad'\n"
                    "t = TABLE[cfg.mesh.kind]\n"
                    "v = m.bases.dV\n"
                    "e = model.tE\n"
                    "k, s = cfg.mesh.kind, 1\n"
                    "if k in ('a', 'b'): pass\n")
    assert [n for _, n, _ in _imports(bad)] == ["SpecimenModel", None]
    assert sorted(_kind_branches(bad)) == [3, 4, 5, 6, 10]
    attrs = [n.attr for n in ast.walk(bad) if isinstance(n, ast.Attribute) and n.attr in ("tE", "bases")]
    assert sorted(attrs) == ["bases", "tE"]
    fine = ast.parse("if trigger.kind == 'tresca': pass\nif self.kind == 'normal': pass\n"
                     "s = f'{cfg.mesh.kind}'\nfrom cgfem.fem import build_model, DiscreteModel\n")
    assert list(_kind_branches(fine)) == []
    assert all(n not in CONCRETE_NAMES for _, n, _ in _imports(fine))


def test_code_outside_fem_uses_only_the_factory_and_the_interface():
    offenders = []
    for rel, tree in _sources():
        for module, name, line in _imports(tree):
            if module in CONCRETE_MODULES or module.startswith(tuple(m + "." for m in CONCRETE_MODULES)):
                offenders.append(f"{rel}:{line}: imports {module}")
            elif module.startswith("cgfem.fem") and name in CONCRETE_NAMES:
                offenders.append(f"{rel}:{line}: imports {module}.{name}")
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr in ("tE", "bases"):
                offenders.append(f"{rel}:{node.lineno}: reads .{node.attr}")
        if rel not in KIND_EXEMPT:
            offenders += [f"{rel}:{line}: branches on the mesh kind" for line in _kind_branches(tree)]
    assert not offenders, offenders


def test_fem_imports_neither_solver_nor_protocol():
    offenders, seen = [], []
    for rel, tree in _sources(discretisation=True):
        seen.append(rel)
        for module, _, line in _imports(tree):
            if module.split(".")[:2] in (["cgfem", "solver"], ["cgfem", "protocol"]):
                offenders.append(f"{rel}:{line}: imports {module}")
    assert {"cgfem/fem/model.py", "cgfem/fem/factory.py", "cgfem/mesh.py"} <= set(seen)
    assert not offenders, offenders


def test_protocol_code_uses_only_the_model_interface():
    """Protocol, post-processing and I/O code never index dofs or reach into a model's internals,
    so it runs unchanged on either discretisation."""
    root = ROOT / "cgfem"
    banned = [r"\b(x\w*|warm\w*|state\.x)\.reshape\(-1,\s*4\)", r"\b4\s*\*\s*\w+\s*\+\s*[0-3]\b", r"%\s*4\b", r"\._dofmaps",
              r"\.fdA\b", r"FULL_DISK", r"face_quads\(", r"\bdm\w*\.(constrained|solver)\b"]
    offenders = []
    for folder in ("protocol", "post", "io"):
        for f in sorted((root / folder).glob("*.py")):
            for i, line in enumerate(f.read_text().splitlines(), 1):
                code = line.split("#")[0]
                if any(re.search(b, code) for b in banned):
                    offenders.append(f"{f.name}:{i}: {line.strip()}")
    assert not offenders, offenders


# ------------------------------------------------------------------ the interface is complete
def _models():
    from cgfem.protocol.specimen import build_model

    return [build_model(small_config(n_thickness=3, n_radial=3)),
            build_model(small_config(kind="axisymmetric", n_thickness=3, n_radial=3))]


@pytest.fixture(scope="module")
def models():
    return _models()


def test_both_models_implement_the_whole_interface(models):
    from cgfem.fem import DiscreteModel
    from cgfem.fem.model import NodalModel

    declared = sorted(DiscreteModel.__abstractmethods__)
    assert len(declared) > 30                        # every operation used outside fem
    # what a discretisation on NodalModel adds: geometry constraints, kinematics, kernels
    assert NodalModel.__abstractmethods__ == {"_geometric_constraints", "nodal_area", "local_to_global",
                                              "deformation", "compute_F", "element_matrices",
                                              "face_matrices"}
    kinds = set()
    for m in models:
        cls = type(m)
        assert isinstance(m, DiscreteModel) and not inspect.isabstract(cls), cls.__abstractmethods__
        for name in declared:
            member = getattr(cls, name)
            assert not getattr(member, "__isabstractmethod__", False), (cls.__name__, name)
        for name in DiscreteModel.__annotations__:          # the declared data
            assert hasattr(m, name), (cls.__name__, name)
        kinds.add(m.kind)
    assert kinds == {"quarter_disk", "axisymmetric"}


def test_interface_shapes(models):
    """Shapes of every declared field operation on both models, on a small displaced state."""
    rng = np.random.default_rng(0)
    for m in models:
        x = np.zeros(m.ndof)
        u, p = m.split(x)
        assert u.shape == (m.nnodes, 3) and p.shape == (m.nnodes,) and np.shares_memory(u, x)
        u[:, 2] = -0.01 * m.mesh.p[2]
        m.set_pressure(x, 0.0)
        m.set_pressure(x, 0.2, m.mesh.nodes("supply"))
        assert np.array_equal(m.pressure(x), p) and p.max() == 0.2
        p[:] = rng.standard_normal(m.nnodes)
        nqp = m.deformation(x).shape[1]
        assert m.deformation(x).shape == (m.nel, nqp, 3, 3)
        assert m.deformation(x, centroid=True).shape == (m.nel, 1, 3, 3)
        V0, V = m.element_volumes(), m.element_volumes(x)
        assert V0.shape == V.shape == (m.nel,)
        assert V.sum() == pytest.approx(0.99 * V0.sum(), rel=1e-12)       # 1 % axial strain
        F = m.deformation(x, centroid=True)[:, 0]
        assert m.centroid_values(p).shape == (m.nel,)
        g0, g = m.centroid_gradient(p), m.centroid_gradient(p, F)
        assert g0.shape == g.shape == (m.nel, 3)
        np.testing.assert_allclose(g[:, 2], g0[:, 2] / 0.99, rtol=1e-12)   # F = diag(1, 1, 0.99)
        c = m.centroid_positions(x)
        assert c.shape == (m.nel, 3) and np.all(np.diff(np.bincount(m.mesh.layer, c[:, 2])) > 0)
        # node planes and columns: one node per (plane, column), at one in-plane position
        n = m.mesh.n_thickness
        table = np.stack([m.plane_nodes(i) for i in range(n + 1)])
        assert np.array_equal(np.sort(table.ravel()), np.arange(m.nnodes))
        assert np.array_equal(m.node_layer[table], np.repeat(np.arange(n + 1)[:, None], table.shape[1], 1))
        assert np.array_equal(m.node_column[table], np.tile(np.arange(table.shape[1]), (n + 1, 1)))
        assert m.column_weights().shape == (table.shape[1],)
        assert m.column_weights().sum() == pytest.approx(m.face_area("supply"), rel=1e-12)
        lay = m.column_layout()
        assert lay is not None and lay.n_thickness == n and lay.Z.shape == (m.nnodes,)
        # constraint sets and the dofs a release frees
        dm_b, dm_f = m.bc("bioreactor_drained"), m.bc("free_swelling")
        freed = m.released_dofs(dm_b, dm_f)
        assert freed.shape == (m.ndof,) and freed.any()
        assert np.array_equal(freed, dm_b.constrained & ~dm_f.constrained)
        assert not m.released_dofs(dm_f, dm_b).any()            # the free disk is held less
        cell, conn = m.vtu_cells()
        assert conn.shape[0] == m.nel and cell in ("hexahedron", "quad")
        f = m.face_load(-0.1)
        assert f.shape == (m.ndof,)


def test_a_mesh_that_is_not_extruded_is_refused():
    """The node-column layout is checked when a model is built (callers rely on it)."""
    from dataclasses import replace

    from cgfem.fem import build_model
    from cgfem.mesh import meridian, quarter_disk

    cfg = small_config(n_thickness=3, n_radial=3)
    for mesh in (quarter_disk(1.6, 0.29, 3, 3), meridian(1.6, 0.29, 3, 3)):
        col = mesh.node_column.copy()
        top = mesh.node_layer == 3
        col[top] = np.roll(col[top], 1)        # columns no longer at one in-plane position
        with pytest.raises(ValueError, match="extruded mesh"):
            build_model(cfg.mesh, radius_mm=1.6, height_mm=0.29, mesh=replace(mesh, node_column=col))
        # a different but consistent numbering of the columns is fine
        perm = np.random.default_rng(1).permutation(mesh.ncolumns)
        m = build_model(cfg.mesh, radius_mm=1.6, height_mm=0.29,
                        mesh=replace(mesh, node_column=perm[mesh.node_column]))
        assert np.array_equal(m.plane_nodes(0)[perm], build_model(cfg.mesh, radius_mm=1.6, height_mm=0.29,
                                                                   mesh=mesh).plane_nodes(0))


def test_sizes_module_loads_no_numerics():
    """`cgfem.fem.sizes` (the size estimate `cgfem validate` prints) imports no numpy."""
    import subprocess
    import sys

    code = ("import sys, cgfem.fem.sizes as s, cgfem.resources\n"
            "s.counts('quarter_disk', 26, 12)\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'numba', 'skfem') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         check=True).stdout
    assert out.strip() == "[]"
