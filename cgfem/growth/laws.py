"""Growth laws beyond the paper's constant Table 1 rates, and collagen remodeling.

Per-increment rates and the time law (`protocol.growth.rate_law: time_decay`, tau =
`protocol.growth.decay_days`): increment t (day t -> t + 1) uses the table rates
c_t exp(-t dt / tau), c_t the configured value of that increment (:meth:`GrowthParams.table_rates`);
every element takes them as the trigger selects, with no per-element factor.

Matrix feedback (`protocol.growth.rate_law: matrix_feedback`, exponent n =
`protocol.growth.feedback_exponent`): on each growth day, element e's rate of constituent a
(PG counted as GAG, COL) is

    c_a,e = c_a,table(stimulated or not) * (rho_a(day 0) / rho_a,e(now))^n,
    rho_a,e = m_a,e / (V0_e det U_e),

the constituent's mass per **stress-free (grown) volume** of the element: V0_e det U_e is the
volume of the element in its current stress-free configuration kappa_r (U = the stored map from the
day-0 mesh to kappa_r, docs/theory.md Sec. 4). It is the tissue's own volume, independent of the
day's confinement and permeation compaction (the trigger already carries the load), the volume of
the unloaded tissue in which a lab measures concentrations (mg/ml), and the configuration in which
the element growth routine deposits the mass. rho_a(day 0) = phi_a rho_a^T (Table 2) since
det U = 1 on day 0, so nothing beyond the growth state (masses, U, V0) and the growth parameters
(:class:`cgfem.growth.params.GrowthParams`) is needed (checkpoints resume exactly). n = 0 is the constant law exactly.

Collagen remodeling (`material.col.remodeling_percent_per_day` = r): the collagen constants
mu, gamma1-3 and delta of every element scale by s = (1 - r/100)^(dt_days) per growth increment,
stimulated or not: the state with d increments has s^d. The growth solve of day d and the
re-equilibration that follows see the weakened network of the state with d + 1 increments; so the
new stress-free configuration is the one of the weakened network (the element swells as crosslinks
are lost). See docs/theory.md Sec. 4. Growth computes the day's material
(:func:`material_for_day`); the protocol gives it to the specimen
(:func:`cgfem.protocol.material_day.apply_material_day`).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cgfem.constitutive.params import MaterialParams
    from cgfem.growth.params import GrowthParams

__all__ = ["collagen_factor", "element_rates", "material_for_day"]


def element_rates(sg, stimulated: np.ndarray, gp: GrowthParams, day: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(c_pg, c_col) per element in %/day for growth increment `day` (day -> day + 1) of growth state
    `sg`: the table rates of that increment (per-increment lists, the time law:
    :meth:`GrowthParams.table_rates`), times the matrix feedback factors under that law."""
    r = gp.table_rates(day)
    cp = np.where(stimulated, r[1, 0], r[0, 0])
    cc = np.where(stimulated, r[1, 1], r[0, 1])
    if gp.rate_law != "matrix_feedback":
        return cp, cc
    n = gp.feedback_exponent
    V = sg.V0 * np.linalg.det(sg.U)                       # stress-free (grown) volume, mm^3
    rho0_gag = gp.day0_density("gag")
    rho0_col = gp.day0_density("col")
    with np.errstate(divide="ignore", invalid="ignore"):
        fp = (rho0_gag / (sg.m_gag / V)) ** n
        fc = (rho0_col / (sg.m_col / V)) ** n
    # a constituent absent on day 0 (volume fraction 0) has no content to feed back
    fp = np.where(sg.m_gag > 0, fp, 1.0) if rho0_gag == 0 else fp
    fc = np.where(sg.m_col > 0, fc, 1.0) if rho0_col == 0 else fc
    return cp * fp, cc * fc


def collagen_factor(gp: GrowthParams, day: int) -> float:
    """Scale of the collagen constants in the state with `day` growth increments."""
    r = gp.remodeling_percent_per_day
    if r == 0.0 or day == 0:
        return 1.0
    return float((1.0 - r / 100.0) ** (gp.dt_days * day))


def material_for_day(params: MaterialParams, gp: GrowthParams, day: int) -> MaterialParams:
    """The material of the state with `day` increments: collagen constants (mu, fibre moduli) scaled
    by :func:`collagen_factor`; `params` itself (the same object) for a factor of 1."""
    s = collagen_factor(gp, day)
    if s == 1.0:
        return params
    return replace(params, mu=params.mu * s, fib_mod=params.fib_mod * s)
