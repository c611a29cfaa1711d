"""What growth needs from the config, converted once: rates, rate law, increment, densities, remodeling.

``growth_params_from_config(cfg) -> GrowthParams`` reads `protocol.growth` (Table 1 rates, one number
or one per growth increment; rate law and its time constant, increment, dt), `specimen.composition`
(Table 2 true densities and day-0 volume fractions) and `material.col.remodeling_percent_per_day`;
the growth routines (:mod:`cgfem.growth.state`, :mod:`cgfem.growth.laws`) take a
:class:`GrowthParams` and never the config, as the FE kernels take
:class:`cgfem.constitutive.params.MaterialParams`.

The table rates of increment t (day t -> t + 1), :meth:`GrowthParams.table_rates`: the configured
value (entry t of a per-increment list), times exp(-t dt / tau) under ``rate_law: time_decay``
(docs/theory.md Sec. 4); the per-element matrix feedback factors come after
(:func:`cgfem.growth.laws.element_rates`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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
    """Mass growth functions c^alpha (% of the current mass per day), Table 1; PG counted as GAG.
    Each is one number (every increment) or a tuple with one number per growth increment."""

    pg: float | tuple[float, ...]
    col: float | tuple[float, ...]

    def on(self, t: int) -> tuple[float, float]:
        """(c_pg, c_col) of increment t, as configured (before any rate law)."""
        pick = lambda v: float(v[t]) if isinstance(v, tuple) else float(v)      # noqa: E731
        return pick(self.pg), pick(self.col)


@dataclass(frozen=True)
class GrowthParams:
    unstimulated: Rates
    stimulated: Rates
    dt_days: float               # growth time increment (day)
    increment: str               # taylor: J_g = 1 + c dt (Eq. 18); exp: exp(c dt) (Eq. 9)
    rate_law: str                # constant | matrix_feedback | time_decay
    feedback_exponent: float     # matrix_feedback exponent n (-)
    rho: Densities               # true densities (mg/mm^3)
    phi0: Fractions              # day-0 volume fractions (-)
    remodeling_percent_per_day: float   # collagen constants scale by (1 - r/100) per day
    decay_days: float | None = None     # time_decay: time constant tau (day)

    def day0_density(self, constituent: str) -> float:
        """Apparent density phi^alpha rho^alphaT of a constituent on day 0 (mg/mm^3)."""
        return getattr(self.phi0, constituent) * getattr(self.rho, constituent)

    def time_factor(self, t: int) -> float:
        """The time law's factor of increment t: exp(-t dt / tau) for time_decay, else 1 (exactly 1 on
        increment 0)."""
        if self.rate_law != "time_decay" or t == 0:
            return 1.0
        return math.exp(-t * self.dt_days / self.decay_days)

    def table_rates(self, t: int) -> np.ndarray:
        """(2, 2) %/day of increment t (day t -> t + 1): rows unstimulated, stimulated; columns PG, COL.
        The configured rates after the time law, before the per-element matrix feedback factors."""
        f = self.time_factor(t)
        r = np.array([self.unstimulated.on(t), self.stimulated.on(t)])
        return r if f == 1.0 else r * f

    def rate_array(self, n: int) -> np.ndarray:
        """(n, 2, 2) :meth:`table_rates` of increments 0 .. n - 1."""
        return np.array([self.table_rates(t) for t in range(n)]).reshape(n, 2, 2)


def growth_params_from_config(cfg) -> GrowthParams:
    """The growth parameters of a validated config."""
    g = cfg.protocol.growth
    r = g.rates_percent_per_day
    comp = cfg.specimen.composition
    names = ("water", "col", "gag", "other")
    num = lambda v: tuple(float(x) for x in v) if isinstance(v, tuple) else float(v)     # noqa: E731
    return GrowthParams(
        unstimulated=Rates(num(r.unstimulated.pg), num(r.unstimulated.col)),
        stimulated=Rates(num(r.stimulated.pg), num(r.stimulated.col)),
        dt_days=float(g.dt_days), increment=g.increment, rate_law=g.rate_law,
        feedback_exponent=float(g.feedback_exponent),
        rho=Densities(*(float(getattr(comp, n).true_density_mg_per_mm3) for n in names)),
        phi0=Fractions(*(float(getattr(comp, n).volume_fraction) for n in names)),
        remodeling_percent_per_day=float(cfg.material.col.remodeling_percent_per_day),
        decay_days=None if g.decay_days is None else float(g.decay_days))
