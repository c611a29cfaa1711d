"""What growth needs from the config, converted once: rates, rate law, increment, densities, remodeling.

``growth_params_from_config(cfg) -> GrowthParams`` reads `protocol.growth` (Table 1 rates, rate law,
increment, dt), `specimen.composition` (Table 2 true densities and day-0 volume fractions) and
`material.col.remodeling_percent_per_day`; the growth routines (:mod:`cgfem.growth.state`,
:mod:`cgfem.growth.laws`) take a :class:`GrowthParams` and never the config, as the FE kernels take
:class:`cgfem.constitutive.params.MaterialParams`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Densities", "Fractions", "GrowthParams", "Rates", "growth_params_from_config"]


@dataclass(frozen=True)
class Densities:
    """True densities, mg/mm^3 (Table 2)."""

    water: float
    col: float
    gag: float
    other: float


@dataclass(frozen=True)
class Fractions:
    """Day-0 volume fractions phi^alpha (-), Table 2."""

    water: float
    col: float
    gag: float
    other: float


@dataclass(frozen=True)
class Rates:
    """Mass growth functions c^alpha (% of the current mass per day), Table 1; PG counted as GAG."""

    pg: float
    col: float


@dataclass(frozen=True)
class GrowthParams:
    unstimulated: Rates
    stimulated: Rates
    dt_days: float               # growth time increment (day)
    increment: str               # taylor: J_g = 1 + c dt (Eq. 18); exp: exp(c dt) (Eq. 9)
    rate_law: str                # constant | matrix_feedback
    feedback_exponent: float     # matrix_feedback exponent n (-)
    rho: Densities               # true densities (mg/mm^3)
    phi0: Fractions              # day-0 volume fractions (-)
    remodeling_percent_per_day: float   # collagen constants scale by (1 - r/100) per day

    def day0_density(self, constituent: str) -> float:
        """Apparent density phi^alpha rho^alphaT of a constituent on day 0 (mg/mm^3)."""
        return getattr(self.phi0, constituent) * getattr(self.rho, constituent)


def growth_params_from_config(cfg) -> GrowthParams:
    """The growth parameters of a validated config."""
    g = cfg.protocol.growth
    r = g.rates_percent_per_day
    comp = cfg.specimen.composition
    names = ("water", "col", "gag", "other")
    return GrowthParams(
        unstimulated=Rates(float(r.unstimulated.pg), float(r.unstimulated.col)),
        stimulated=Rates(float(r.stimulated.pg), float(r.stimulated.col)),
        dt_days=float(g.dt_days), increment=g.increment, rate_law=g.rate_law,
        feedback_exponent=float(g.feedback_exponent),
        rho=Densities(*(float(getattr(comp, n).true_density_mg_per_mm3) for n in names)),
        phi0=Fractions(*(float(getattr(comp, n).volume_fraction) for n in names)),
        remodeling_percent_per_day=float(cfg.material.col.remodeling_percent_per_day))
