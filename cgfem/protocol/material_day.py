"""The day's material on the specimen: collagen remodeling applied to the specimen's assemblers.

Growth computes the material of a state with `day` increments
(:func:`cgfem.growth.laws.material_for_day`); this module gives it to the specimen (its
``params`` and both assemblers). The day-0 objects are kept on the specimen and put back unchanged
for a factor of 1, so remodeling r = 0 is the computation without remodeling exactly.
"""

from __future__ import annotations

from cgfem.growth.laws import collagen_factor, material_for_day

__all__ = ["apply_material_day"]


def apply_material_day(sp, gp, day: int) -> float:
    """Give `sp` (params, assembler, free_assembler) the material of the state with `day` growth
    increments (growth parameters `gp`); returns the collagen factor."""
    base = sp.__dict__.setdefault("_day0_material", (sp.params, sp.assembler.params,
                                                     sp.free_assembler.params))
    new = tuple(material_for_day(p, gp, day) for p in base)
    sp.params = new[0]
    sp.assembler.params = new[1]
    if sp.free_assembler is not sp.assembler:
        sp.free_assembler.params = new[2]
    return collagen_factor(gp, day)
