"""Sizes of a discretisation before it is built: element, node, dof and nonzero counts, the
per-element array layout and the measured memory constants of each `mesh.kind`.

Pure Python (no numpy, scipy or numba), so that ``cgfem validate`` stays instant; used by
`cgfem.resources` (the memory estimate and the refusal of a run that does not fit). The counts are
exact formulas of the two discretisations (tests/test_hardening.py builds the models and compares):

* ``quarter_disk`` (`cgfem.mesh.quarter_disk`): O-grid section of n^2 + 2 n m quads extruded into
  n_thickness layers, 4 dof slots per node, 32 x 32 element blocks, 8 quadrature points;
* ``axisymmetric`` (`cgfem.mesh.meridian`): (n_radial + 1)(n_thickness + 1) nodes, 3 active slots
  of 4, 12 x 12 element blocks, 4 quadrature points.

The factor fill nnz(L + U) = a * nfree^b follows power laws in the number of free dofs fitted to
PARDISO and SuperLU factorizations of the real patterns (quarter disk 210 ... 19 500 elements,
meridian 60 ... 48 000 elements); the memory of the loaded libraries was measured per kind
(the doctest of `cgfem.resources` runs `counts`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

__all__ = ["KINDS", "ElementLayout", "SizeModel", "counts", "size_model"]


@dataclass(frozen=True)
class ElementLayout:
    """Per-element sizes of a discretisation."""

    nqp: int                 # quadrature points per element
    nodes_per_element: int
    dofs_per_element: int    # rows of an element block
    active_slots: int        # dof slots per node that reach the linear systems (of 4)


def _split_radial(n_radial: int) -> tuple[int, int]:
    m = max(1, int(round(n_radial * 5 / 26)))    # as cgfem.mesh.split_radial
    return n_radial - m, m


def _quarter_disk(n_radial: int, L: int):
    n, m = _split_radial(n_radial)
    quads = n * n + 2 * n * m
    section = (n + 1) ** 2 + m * (2 * n + 1)
    edges = section + quads - 1                     # Euler: V - E + F = 1
    nodes, elements = section * (L + 1), quads * L
    pairs = (section + 2 * edges + 4 * quads) * (3 * L + 1)
    constrained = 3 * section + (2 * (n + m + 1) + (2 * n + 1)) * (L + 1)
    return nodes, elements, pairs, constrained


def _axisymmetric(n_radial: int, L: int):
    nr = n_radial
    nodes, elements = (nr + 1) * (L + 1), nr * L
    pairs = (3 * nr + 1) * (3 * L + 1)              # node pairs sharing an element, incl. self
    constrained = 2 * (L + 1) + 3 * (nr + 1)        # u_r axis and rim; drain, supply u_z; drain p
    return nodes, elements, pairs, constrained


@dataclass(frozen=True)
class SizeModel:
    """Layout and measured memory constants of one mesh.kind."""

    layout: ElementLayout
    #: (n_radial, n_thickness) -> (nodes, elements, node pairs sharing an element, constrained
    #: dofs of the permeation set)
    mesh_counts: Callable[[int, int], tuple[int, int, int, int]]
    #: interpreter + numpy/scipy/numba/llvmlite/MKL/pandas/skfem/meshio loaded, JIT code (bytes)
    base_bytes: float
    #: factor fill nnz(L + U) = a * nfree^b by linear solver, fitted on the real patterns
    fill: dict


KINDS = {
    "quarter_disk": SizeModel(
        ElementLayout(8, 8, 32, 4), _quarter_disk, 305e6,
        {"pardiso": (20.1, 1.40),       # 1000 ... 32990 free dofs: within 13 %
         "superlu": (27.0, 1.41)}),     # over by up to 70 % on the smallest mesh
    # the axisymmetric path loads both kernel families and a second (azimuthal average) assembler
    "axisymmetric": SizeModel(
        ElementLayout(4, 4, 12, 3), _axisymmetric, 375e6,
        {"pardiso": (31.2, 1.171),      # 9000 ... 144000 free dofs: within 2 %
         "superlu": (6.5, 1.33)}),      # within 4 %
}


def size_model(kind: str) -> SizeModel:
    """The SizeModel of a mesh.kind; KeyError naming the known kinds otherwise."""
    if kind not in KINDS:
        raise KeyError(f"no size model for mesh.kind {kind!r}; known: {sorted(KINDS)}")
    return KINDS[kind]


def counts(kind: str, n_radial: int, n_thickness: int) -> dict:
    """Exact element and node counts, and the dofs and nonzeros of the permeation system."""
    sm = size_model(kind)
    nodes, elements, pairs, constrained = sm.mesh_counts(n_radial, n_thickness)
    slots = sm.layout.active_slots
    ndof = slots * nodes
    nfree = max(ndof - constrained, 1)
    # constrained dofs sit on the boundary, where nodes have fewer neighbours: (nfree/ndof)^1.5
    # matches the nonzeros of the real patterns within 5 %
    nnz = int(slots * slots * pairs * (nfree / ndof) ** 1.5) if pairs < 10**300 else pairs
    return {"elements": elements, "nodes": nodes, "dofs": 4 * nodes, "free_dofs": nfree, "nonzeros": nnz}
