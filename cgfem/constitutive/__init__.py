"""Solid-matrix constitutive law (Appendix A2-A6), permeability (Eq. 6 / exponential), prestretch.

Numba kernels live in `kernels` and `permeability`; `params` converts the config once.
"""

from .params import FIBER_NAMES, K0_SI_TO_CODE, MaterialParams, fiber_table, material_params_from_config
from .permeability import LAW_CODES, LAW_EXPONENTIAL, LAW_HOLMES_MOW, permeability, permeability_scalar
from .kernels import (
    col_cauchy_point,
    pg_cauchy_point,
    principal_stresses,
    solid_cauchy,
    solid_pk1,
    solid_pk1_tangent,
    tresca,
)
from .prestretch import collagen_balance_stretch, collagen_prestretch, stress_free_newton, stress_free_stretch

__all__ = [
    "FIBER_NAMES", "K0_SI_TO_CODE", "MaterialParams", "fiber_table", "material_params_from_config",
    "LAW_CODES", "LAW_EXPONENTIAL", "LAW_HOLMES_MOW", "permeability", "permeability_scalar",
    "col_cauchy_point", "pg_cauchy_point", "principal_stresses", "solid_cauchy", "solid_pk1",
    "solid_pk1_tangent", "tresca",
    "collagen_balance_stretch", "collagen_prestretch", "stress_free_newton", "stress_free_stretch",
]
