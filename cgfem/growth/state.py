"""Per-element growth state: stress-free maps, constituent tensors, masses; one increment.

Masses in mg per element: GAG (the PG constituent, "PG measured as GAG"), COL and Others (inert,
constant). The solid volume follows from the true densities (Table 2); the solid volume per
reference volume `phi_s_ref` sets the void ratio e = J / phi_s_ref - 1 and so the permeability.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from cgfem.constitutive import kernels as ck
from cgfem.errors import NumericalError
from cgfem.growth.element_growth import constituent_maps, grow_elements
from cgfem.growth.laws import element_rates
from cgfem.growth.params import Densities, GrowthParams
from cgfem.state import GrowthState

__all__ = ["Densities", "GrowthReport", "SpecimenGrowth", "grow", "growth_increments"]


@dataclass
class SpecimenGrowth:
    """All per-element growth arrays (nel leading dimension); plain arrays for checkpoints."""

    U: np.ndarray          # (nel,3,3) FE reference -> stress-free configuration
    F0p: np.ndarray        # (nel,3,3) PG elastic tensor at the stress-free configuration
    F0c: np.ndarray        # (nel,3,3) COL elastic tensor at the stress-free configuration
    m_gag: np.ndarray      # (nel,) mg
    m_col: np.ndarray
    m_other: np.ndarray
    V0: np.ndarray         # (nel,) reference element volume, mm^3
    Jg_pg: np.ndarray      # cumulative growth volume ratio of each constituent
    Jg_col: np.ndarray
    stimulated_days: np.ndarray  # (nel,) how many increments used the stimulated rates

    @classmethod
    def day0(cls, gp: GrowthParams, V0: np.ndarray, F0c: np.ndarray) -> "SpecimenGrowth":
        """The day-0 state: U = F0p = I, F0c = the collagen prestretch, masses phi rho^T V0 (Table 2)."""
        nel = V0.size
        eye = np.tile(np.eye(3), (nel, 1, 1))
        return cls(eye.copy(), eye.copy(), np.tile(np.asarray(F0c, float), (nel, 1, 1)),
                   gp.day0_density("gag") * V0, gp.day0_density("col") * V0, gp.day0_density("other") * V0,
                   V0.copy(), np.ones(nel), np.ones(nel), np.zeros(nel, dtype=np.int64))

    def solid_volume(self, rho: Densities) -> np.ndarray:
        return self.m_gag / rho.gag + self.m_col / rho.col + self.m_other / rho.other

    def mechanics(self, rho: Densities) -> GrowthState:
        """What the FE assembly needs: H^alpha and the solid volume per reference volume."""
        Hp, Hc = constituent_maps(self.U, self.F0p, self.F0c)
        return GrowthState(Hp, Hc, self.solid_volume(rho) / self.V0)

    def to_arrays(self, prefix="growth_") -> dict:
        return {prefix + f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays, prefix="growth_") -> "SpecimenGrowth":
        return cls(**{f.name: np.asarray(arrays[prefix + f.name]) for f in fields(cls)})


def growth_increments(rates_pct_per_day: np.ndarray, dt_days: float, increment: str) -> np.ndarray:
    """Volumetric growth ratio J_g of one increment: 1 + c dt (Eq. 18, `taylor`) or exp(c dt)."""
    c = np.asarray(rates_pct_per_day, float) / 100.0
    if increment == "taylor":
        return 1.0 + c * dt_days
    if increment == "exp":
        return np.exp(c * dt_days)
    raise ValueError(f"unknown increment {increment!r}")


@dataclass
class GrowthReport:
    iterations_max: int
    failed: int
    residual_MPa: float


def grow(sg: SpecimenGrowth, stimulated: np.ndarray, gp: GrowthParams, params, tol=1e-12, max_iter=50,
         day: int = 0) -> tuple[SpecimenGrowth, GrowthReport]:
    """Growth increment `day` (day -> day + 1) of every element (the EGR) with the growth parameters
    `gp` and the material `params` (:class:`cgfem.constitutive.params.MaterialParams`)."""
    cp, cc = element_rates(sg, stimulated, gp, day)    # Table 1 (per increment, time law), or matrix feedback
    Jp = growth_increments(cp, gp.dt_days, gp.increment)
    Jc = growth_increments(cc, gp.dt_days, gp.increment)
    bad = ~((Jp > 0) & (Jc > 0) & np.isfinite(Jp) & np.isfinite(Jc))
    if bad.any():
        worst = int(np.flatnonzero(bad)[0])
        raise NumericalError(f"growth rate law: {int(bad.sum())} element(s) got a growth ratio <= 0 "
                             f"(first: element {worst}, c_pg = {cp[worst]:.4g}, c_col = {cc[worst]:.4g} "
                             f"%/day)", step="growth")
    nel = sg.U.shape[0]
    dF, U, F0p, F0c = (np.empty((nel, 3, 3)) for _ in range(4))
    its = np.zeros(nel, dtype=np.int32)
    status = np.zeros(nel, dtype=np.int8)
    grow_elements(sg.U, sg.F0p, sg.F0c, np.cbrt(Jp), np.cbrt(Jc), params.alpha1, params.alpha2,
                  params.mu, params.fib_dir, params.fib_mod, tol, max_iter, dF, U, F0p, F0c, its,
                  status)
    failed = int((status != 0).sum())
    if failed:
        worst = int(np.flatnonzero(status)[0])
        raise NumericalError(f"element growth routine: {failed} element(s) found no stress-free "
                             f"grown configuration (first: element {worst})", step="growth")
    new = SpecimenGrowth(U, F0p, F0c, sg.m_gag * Jp, sg.m_col * Jc, sg.m_other.copy(), sg.V0,
                         sg.Jg_pg * Jp, sg.Jg_col * Jc, sg.stimulated_days + stimulated)
    T = np.empty((nel, 1, 3, 3))
    st = np.zeros((nel, 1), dtype=np.int8)
    ck.solid_cauchy(np.ascontiguousarray(U[:, None]), *constituent_maps(U, F0p, F0c),
                    params.alpha1, params.alpha2, params.mu, params.fib_dir, params.fib_mod, T, st)
    return new, GrowthReport(int(its.max()), failed, float(np.abs(T).max()))
