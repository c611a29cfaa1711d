"""Finite-element layer: the discretisations behind one interface (docs/DEV_CONTRACT.md).

Code outside `cgfem.fem` uses `build_model` (the factory), the interface `DiscreteModel`, and
`cgfem.fem.assembly.Assembler`; `cgfem.fem.sizes` (no numpy) estimates the sizes of a
discretisation before anything is built. Names are loaded on first use, so that importing
`cgfem.fem.sizes` stays light (`cgfem validate`).
"""

from __future__ import annotations

__all__ = ["ColumnLayout", "DiscreteModel", "DofMap", "build_model"]

_LAZY = {"build_model": "cgfem.fem.factory", "DiscreteModel": "cgfem.fem.model",
         "DofMap": "cgfem.fem.model", "ColumnLayout": "cgfem.fem.model"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
