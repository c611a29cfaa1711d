"""Config schema: one frozen pydantic model per YAML section; units are part of every key name.

Attribute paths equal the dotted keys of the schema table of docs/reference-config.md (``cfg.material.pg.alpha1_MPa``,
``cfg.protocol.growth.trigger.kind`` ...). Defaults are the paper's values (Tables 1-3, Secs. 2.5-2.6;
DOI 10.1115/1.3049856). Every model rejects unknown keys and accepts no silent type coercion
(strict mode: an int is accepted for a float, nothing else). Checks that involve more than one
key raise a ``cgfem_cross`` error whose context lists ``(relative.key, message)`` pairs, so that
``cgfem.config.load`` can turn each into one line naming the dotted key.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, GetCoreSchemaHandler, field_validator, model_validator
from pydantic_core import PydanticCustomError, core_schema

__all__ = [
    "Collagen", "Composition", "Config", "Constituent", "Growth", "Material", "Mesh", "Newton",
    "Output", "Permeability", "Permeation", "PerDay", "PG", "Postgrowth", "Precompression", "Protocol", "Rates",
    "RatesPercentPerDay", "Solver", "Specimen", "Stepping", "Trigger",
]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


def _raise_problems(problems: list[tuple[str, str]]) -> None:
    """Raise one error carrying every (relative dotted key, 'expected ..., got ...') pair."""
    if problems:
        summary = "; ".join(f"{key}: {msg}" if key else msg for key, msg in problems)
        raise PydanticCustomError("cgfem_cross", "{summary}", {"summary": summary, "problems": problems})


def _fill_defaults(data: Any, defaults: dict[str, dict[str, Any]]) -> Any:
    """Complete a partially given section (e.g. only ``water.volume_fraction``) from `defaults`."""
    if not isinstance(data, dict):
        return data
    filled = dict(data)
    for key, values in defaults.items():
        given = filled.get(key, {})
        if isinstance(given, dict):
            filled[key] = {**values, **given}
    return filled


def _fmt(value: float) -> str:
    return f"{value:.10g}"


def _per_day(bound: str, limit: float):
    """A `before` validator for keys that take one number or a list of per-day numbers (days 0..N).

    Accepts a number, or a YAML list of numbers (each ``bound`` ``limit``: '>=' or '>'); the list
    length is checked against protocol.growth.days in `Config`. One error line for any problem."""
    import math

    cmp = (lambda v: v >= limit) if bound == ">=" else (lambda v: v > limit)
    ok = lambda v: math.isfinite(v) and cmp(v)          # noqa: E731  (finite numbers only)
    what = (f"a finite number {bound} {_fmt(limit)} or a list of per-day numbers {bound} "
            f"{_fmt(limit)}")

    def check(value: Any) -> Any:
        if isinstance(value, (list, tuple)):
            if not value:
                raise PydanticCustomError("cgfem", "expected {what}, got an empty list", {"what": what})
            for day, v in enumerate(value):
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise PydanticCustomError("cgfem", "expected {what}, got {got} on day {day}",
                                              {"what": what, "got": repr(v), "day": day})
                if not ok(v) or v != v:
                    raise PydanticCustomError("cgfem", "expected {what}, got {got} on day {day}",
                                              {"what": what, "got": _fmt(v), "day": day})
            return tuple(float(v) for v in value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise PydanticCustomError("cgfem", "expected {what}, got {got}", {"what": what, "got": repr(value)})
        if not ok(value) or value != value:
            raise PydanticCustomError("cgfem", "expected {what}, got {got}", {"what": what, "got": _fmt(value)})
        return value

    return check


def _per_increment(bound: str, limit: float):
    """A `before` validator for keys that take one number or a list with one number per growth
    increment (entry t: the increment from day t to t + 1; the length is checked against
    protocol.growth.days in `Growth`). A bad entry is named by its index (``key[t]: expected a
    number > ..., got ...``)."""
    import math

    cmp = (lambda v: v >= limit) if bound == ">=" else (lambda v: v > limit)

    def number(v: Any = 0.0) -> str:
        finite = isinstance(v, bool) or not isinstance(v, (int, float)) or math.isfinite(v)
        return f"a {'' if finite else 'finite '}number {bound} {_fmt(limit)}"

    def bad(v: Any) -> bool:
        return (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                or not cmp(v))

    def show(v: Any) -> str:
        return _fmt(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else repr(v)

    def check(value: Any) -> Any:
        if isinstance(value, (list, tuple)):
            if not value:
                raise PydanticCustomError("cgfem", "expected {what} or a list of protocol.growth.days such "
                                          "numbers (one per growth increment), got an empty list",
                                          {"what": number()})
            for t, v in enumerate(value):
                if bad(v):
                    _raise_problems([(f"[{t}]", f"expected {number(v)}, got {show(v)}")])
            return tuple(float(v) for v in value)
        if bad(value):
            raise PydanticCustomError("cgfem", "expected {what} or a list of protocol.growth.days such numbers "
                                      "(one per growth increment), got {got}",
                                      {"what": number(value), "got": show(value)})
        return value

    return check


@dataclass(frozen=True)
class PerDay:
    """Marks a key that takes one number or a list of per-day numbers, each ``bound`` (``>=`` or
    ``>``) ``limit``; validates it (the `before` check of :func:`_per_day` or
    :func:`_per_increment`) and carries the bound for :func:`cgfem.config.keys.bounds`.
    ``per = "day"``: protocol.growth.days + 1 values, days 0..N (the bioreactor schedule);
    ``per = "increment"``: protocol.growth.days values, entry t for the growth increment from day t
    to t + 1 (the growth rates). The value of day or increment t:
    :func:`cgfem.config.schedule.per_day_value`."""

    bound: str
    limit: float
    per: str = "day"

    def values(self, days: int) -> int:
        """How many values a list of this key holds for protocol.growth.days = `days`."""
        return days + 1 if self.per == "day" else days

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> Any:
        check = _per_day if self.per == "day" else _per_increment
        return core_schema.no_info_before_validator_function(check(self.bound, self.limit), handler(source))

    def __get_pydantic_json_schema__(self, schema: Any, handler: Any) -> dict:
        """The JSON schema of the number and of each list entry carries the bound."""
        js = handler(schema)
        bound = {"minimum" if self.bound == ">=" else "exclusiveMinimum": self.limit}
        for alt in js.get("anyOf", []):
            if alt.get("type") == "number":
                alt.update(bound)
            elif alt.get("type") == "array" and isinstance(alt.get("items"), dict):
                alt["items"].update(bound)
                alt["minItems"] = 1
        return js


# --------------------------------------------------------------------------- specimen, mesh
TABLE2 = {  # true density rho^alphaT (mg/mm^3) and day-0 volume fraction phi^alpha, Table 2
    "water": {"volume_fraction": 0.886, "true_density_mg_per_mm3": 1.000},
    "col": {"volume_fraction": 0.064, "true_density_mg_per_mm3": 1.439},
    "gag": {"volume_fraction": 0.014, "true_density_mg_per_mm3": 1.852},
    "other": {"volume_fraction": 0.036, "true_density_mg_per_mm3": 1.351},
}
FRACTION_SUM_TOL = 1e-6


class Constituent(_Section):
    volume_fraction: float = Field(ge=0, le=1, description="day-0 volume fraction phi^alpha (-), Table 2")
    true_density_mg_per_mm3: float = Field(gt=0, description="true density rho^alphaT (mg/mm^3), Table 2")


class Composition(_Section):
    """Day-0 constituents (Table 2). PG mass = GAG mass; 'other' is inert solid of constant mass."""

    water: Constituent = Field(Constituent(**TABLE2["water"]), description="interstitial water")
    col: Constituent = Field(Constituent(**TABLE2["col"]), description="collagen (COL)")
    gag: Constituent = Field(Constituent(**TABLE2["gag"]), description="proteoglycan, counted as GAG")
    other: Constituent = Field(Constituent(**TABLE2["other"]), description="other solids, inert")

    @model_validator(mode="before")
    @classmethod
    def _complete_from_table2(cls, data: Any) -> Any:
        return _fill_defaults(data, TABLE2)

    @model_validator(mode="after")
    def _fractions_sum_to_one(self) -> Composition:
        parts = [getattr(self, n).volume_fraction for n in TABLE2]
        total = sum(parts)
        if abs(total - 1.0) > FRACTION_SUM_TOL:
            terms = " + ".join(_fmt(p) for p in parts)
            _raise_problems([("", f"expected the volume fractions water + col + gag + other to sum to 1 "
                                  f"within {FRACTION_SUM_TOL:g}, got {total:.7g} ({terms})")])
        return self


class Specimen(_Section):
    diameter_mm: float = Field(3.2, gt=0, description="day-0 disk diameter (mm), Sec. 2.6")
    height_mm: float = Field(0.29, gt=0, description="day-0 disk height (mm), Sec. 2.6")
    composition: Composition = Field(Composition(), description="Table 2")


class Mesh(_Section):
    kind: Literal["quarter_disk", "axisymmetric"] = Field(
        "quarter_disk", description="quarter_disk: the paper's 3D quarter disk of hexahedra (Sec. 2.6, "
        "the reference); axisymmetric: the meridian plane (r, z) with quadrilaterals, the fast path")
    fiber_frame: Literal["radial", "azimuthal_average"] = Field(
        "radial", description="axisymmetric only: collagen fibre frame E1 along e_r, E2 along e_theta "
        "(radial; closest to the quarter disk's release), or the fibre families averaged over the "
        "azimuth (azimuthal_average); the same in every radially confined step")
    azimuth_samples: int = Field(12, ge=2, le=64, description="axisymmetric azimuthal_average only: "
                                 "equally spaced fibre-frame azimuths in [0, 180) deg averaged")
    n_thickness: int = Field(12, ge=1, description="element layers through the height, Sec. 2.6; "
                                                   "a multiple of postgrowth.n_slices")
    n_radial: int = Field(26, ge=2, description="elements along a radius (1.6 mm / 26 = 61.5 um)")

    @model_validator(mode="after")
    def _axisymmetric_only(self) -> Mesh:
        if self.kind != "axisymmetric":
            # a non-default axisymmetric option on the 3D mesh is a mistake (the resolved config
            # of a quarter-disk run lists the defaults, which is fine)
            problems = [(k, f"expected only with mesh.kind = axisymmetric, got mesh.kind = {self.kind}")
                        for k in ("fiber_frame", "azimuth_samples")
                        if getattr(self, k) != type(self).model_fields[k].default]
            _raise_problems(problems)
        return self


# --------------------------------------------------------------------------- material
class PG(_Section):
    """Proteoglycan law T^p = -alpha1 (J_e^p)^(-alpha2) I, Eq. (A2)."""

    alpha1_MPa: float = Field(0.046, gt=0, description="alpha1 in Eq. (A2) (MPa), Table 3")
    alpha2: float = Field(2.02, gt=0, description="alpha2 in Eq. (A2) (-), Table 3")


class Collagen(_Section):
    """Collagen: neo-Hookean (A4) plus tension-only fibre families (A5-A6)."""

    mu_MPa: float = Field(0.11, gt=0, description="shear modulus mu in Eq. (A4) (MPa), Table 3")
    gamma1_MPa: float = Field(0.53, ge=0, description="primary fibre constant gamma1, Eq. (A6) (MPa), Table 3")
    gamma2_MPa: float = Field(0.53, ge=0, description="primary fibre constant gamma2, Eq. (A6) (MPa), Table 3")
    gamma3_MPa: float = Field(0.27, ge=0, description="primary fibre constant gamma3 (E3 = normal to the "
                                                      "articular surface), Eq. (A6) (MPa), Table 3")
    delta_MPa: float = Field(0.53, ge=0, description="constant of each of the six secondary families, "
                                                     "Eq. (A6) (MPa), Table 3")
    remodeling_percent_per_day: float = Field(
        0.0, ge=0, lt=100, description="collagen remodeling (crosslink loss): mu, gamma1-3 and delta of every "
        "element scale by (1 - r/100) per growth day (%/day); 0 = none, as in the paper (Discussion)")
    phi12_deg: float = Field(45.0, ge=0, le=90, description="angle of the +-12 families to E1, Eq. (A5) (deg), Table 3")
    phi13_deg: float = Field(35.0, ge=0, le=90, description="angle of the +-13 families to E1, Eq. (A5) (deg), Table 3")
    phi23_deg: float = Field(35.0, ge=0, le=90, description="angle of the +-23 families to E2, Eq. (A5) (deg), Table 3")


class Permeability(_Section):
    """Strain-dependent permeability k(e); e = current void ratio incl. deposited solid, e0 = day 0."""

    law: Literal["exponential", "holmes_mow"] = Field(
        "exponential",
        description="exponential: k = k0 exp(M (e - e0)/(1 + e0)) (Lai-Mow); holmes_mow: Eq. (6) as printed. "
                    "Default exponential: Eq. (6) gives ~1.3 MPa day-0 pressure drop, not the paper's 0.29 MPa")
    k0_m2_per_Pa_s: float = Field(2.46e-15, gt=0, description="day-0 permeability k0 (m^2/(Pa s)), Sec. 2.6")
    M: float = Field(8.88, ge=0, description="nondimensional strain-dependence constant M, Eq. (6), Sec. 2.6")


class Material(_Section):
    pg: PG = PG()
    col: Collagen = Collagen()
    permeability: Permeability = Permeability()


# --------------------------------------------------------------------------- protocol
class Precompression(_Section):
    height_mm: Annotated[float | tuple[float, ...], PerDay(">", 0.0)] = Field(
        0.25, description="supply platen position after precompression (mm), Sec. 2.6 (0.29 -> 0.25 mm, "
        "14%); or a list of protocol.growth.days + 1 per-day heights (day 0 .. N), the platen moved "
        "drained before a day whose height differs")


class Permeation(_Section):
    velocity_um_per_s: Annotated[float | tuple[float, ...], PerDay(">=", 0.0)] = Field(
        0.5, description="prescribed supply-face Darcy flux (um/s), Sec. 2.6; or a list of "
        "protocol.growth.days + 1 per-day values (day 0 .. N), 0 = a rest day without flow")
    ramp_s: float = Field(500.0, gt=0, description="duration of the linear flux ramp (s), Sec. 2.6 (transient mode)")
    mode: Literal["steady", "transient"] = Field(
        "steady", description="steady: solve the steady Darcy + equilibrium problem directly; transient: "
                              "the paper's poroelastic ramp + hold until steady")
    flux_area: Literal["current", "reference"] = Field(
        "current", description="flux prescribed per current (deformed) or reference supply-face area")
    steady_rtol: float = Field(1e-4, gt=0, lt=1, description="transient hold ends when the relative change of "
                                                             "the supply pressure per step is below this (-)")
    hold_max_s: float = Field(20000.0, gt=0, description="longest transient hold before giving up (s)")
    dt_initial_s: float = Field(10.0, gt=0, description="first transient time step (s)")


_THRESHOLDS = {"permeation_velocity": ("threshold_um_per_s", 0.25), "tresca": ("threshold_MPa", 0.07)}  # Sec. 2.5


class Trigger(_Section):
    """On-off growth trigger at the element centroid (Sec. 2.5); the threshold key matches the kind."""

    kind: Literal["none", "permeation_velocity", "tresca"] = Field(
        "none", description="none: unstimulated rates everywhere; permeation_velocity or tresca: stimulated "
                            "rates where the element-centroid measure exceeds the threshold")
    threshold_um_per_s: Annotated[float, Field(ge=0)] | None = Field(
        None, description="permeation trigger threshold (um/s), Sec. 2.5: 0.25 (default for that kind)")
    threshold_MPa: Annotated[float, Field(ge=0)] | None = Field(
        None, description="Tresca trigger threshold (MPa), Sec. 2.5: 0.07 (default for that kind)")
    tresca: Literal["difference", "half"] = Field(
        "difference", description="difference: sigma_max - sigma_min (ABAQUS TRESC); half: (sigma_max - sigma_min)/2")
    velocity: Literal["darcy", "relative"] = Field(
        "darcy", description="darcy: volumetric flux |w| = |phi_f (v_f - v_s)|; relative: |w|/phi_f")

    @model_validator(mode="before")
    @classmethod
    def _default_threshold_for_kind(cls, data: Any) -> Any:
        if isinstance(data, dict) and isinstance(data.get("kind"), str):
            key, default = _THRESHOLDS.get(data["kind"], (None, None))
            if key is not None and data.get(key) is None:
                data = {**data, key: default}
        return data

    @model_validator(mode="after")
    def _threshold_matches_kind(self) -> Trigger:
        used = _THRESHOLDS.get(self.kind, (None,))[0]
        problems = []
        for key in ("threshold_um_per_s", "threshold_MPa"):
            value = getattr(self, key)
            if key != used and value is not None:
                hint = f"it uses {used}" if used else "it has no threshold"
                hint += "; remove the key or set it to null"
                problems.append((key, f"expected no {key} with kind '{self.kind}' ({hint}), got {_fmt(value)}"))
        _raise_problems(problems)
        return self

    @property
    def threshold(self) -> float | None:
        """The active threshold in its config unit (um/s or MPa), None for kind 'none'."""
        key = _THRESHOLDS.get(self.kind, (None,))[0]
        return getattr(self, key) if key else None


TABLE1 = {  # mass growth functions c^alpha (% of current mass per day), Table 1, permeation trigger
    "unstimulated": {"pg": 2.68, "col": 0.43},
    "stimulated": {"pg": 4.02, "col": 0.53},
}


TABLE1_SHEAR_STIMULATED = {"pg": 3.35, "col": 0.59}  # Table 1, shear trigger, stimulated


RATE_LIMIT = PerDay(">", -100.0, per="increment")     # a rate above -100 %/day (the mass stays > 0)


class Rates(_Section):
    pg: Annotated[float | tuple[float, ...], RATE_LIMIT] = Field(
        description="PG (GAG) mass growth function c^p (%/day), Table 1; or a list of protocol.growth.days "
        "values, entry t for the increment from day t to t + 1")
    col: Annotated[float | tuple[float, ...], RATE_LIMIT] = Field(
        description="COL mass growth function c^c (%/day), Table 1; or a list of protocol.growth.days "
        "values, entry t for the increment from day t to t + 1")


class RatesPercentPerDay(_Section):
    unstimulated: Rates = Field(Rates(**TABLE1["unstimulated"]), description="Table 1, both triggers")
    stimulated: Rates = Field(Rates(**TABLE1["stimulated"]), description="Table 1 (permeation: 4.02/0.53, "
                                                                         "shear: 3.35/0.59)")

    @model_validator(mode="before")
    @classmethod
    def _complete_from_table1(cls, data: Any) -> Any:
        return _fill_defaults(data, TABLE1)


class Growth(_Section):
    days: int = Field(12, ge=0, description="growth increments N, applied on days 0..N-1 (Sec. 2.6)")
    dt_days: float = Field(1.0, gt=0, description="growth time increment Delta t (day), Sec. 2.6")
    increment: Literal["taylor", "exp"] = Field(
        "taylor", description="taylor: dF_g = (1 + c dt)^(1/3) I, Eq. (18); exp: exp(c dt)^(1/3) I, Eq. (9)")
    trigger: Trigger = Trigger()
    rates_percent_per_day: RatesPercentPerDay = RatesPercentPerDay()
    rate_law: Literal["constant", "matrix_feedback", "time_decay"] = Field(
        "constant", description="constant: the Table 1 (or per-day) rates; matrix_feedback: c = c_table "
        "(rho_a(day 0) / rho_a)^n per element and constituent, rho_a = mass per stress-free (grown) element "
        "volume (Discussion: rates may fall as matrix content rises); time_decay: the increment from day t "
        "to t + 1 uses c_table exp(-t dt_days / decay_days) (rates falling as the culture goes on); one "
        "law at a time")
    feedback_exponent: float = Field(1.0, ge=0, description="matrix_feedback only: exponent n (-)")
    decay_days: Annotated[float, Field(gt=0)] | None = Field(
        None, description="time_decay only (required there): time constant tau of the rates (day)")

    @model_validator(mode="before")
    @classmethod
    def _stimulated_defaults_of_the_trigger(cls, data: Any) -> Any:
        """Table 1 gives different stimulated rates per trigger: the shear (tresca) trigger's
        3.35/0.59 %/day fill in what a tresca config leaves out (the permeation trigger's 4.02/0.53
        otherwise)."""
        if not isinstance(data, dict):
            return data
        trig = data.get("trigger")
        kind = trig.get("kind") if isinstance(trig, dict) else getattr(trig, "kind", None)
        if kind != "tresca":
            return data
        rates = data.get("rates_percent_per_day", {})
        if not isinstance(rates, dict):
            return data
        stim = rates.get("stimulated", {})
        if not isinstance(stim, dict):
            return data
        rates = {**rates, "stimulated": {**TABLE1_SHEAR_STIMULATED, **stim}}
        return {**data, "rates_percent_per_day": rates}

    @model_validator(mode="after")
    def _taylor_increment_positive(self) -> Growth:
        problems = []
        if self.rate_law != "matrix_feedback" and self.feedback_exponent != 1.0:
            problems.append(("feedback_exponent", f"expected only with rate_law = matrix_feedback, got "
                                                  f"rate_law = {self.rate_law}"))
        if self.rate_law == "time_decay" and self.decay_days is None:
            problems.append(("decay_days", "expected a number > 0 (the time constant, day) with rate_law = "
                                           "time_decay, got nothing"))
        if self.rate_law != "time_decay" and self.decay_days is not None:
            problems.append(("decay_days", f"expected only with rate_law = time_decay (one rate law at a time), "
                                           f"got rate_law = {self.rate_law}"))
        for state in ("unstimulated", "stimulated"):
            for part in ("pg", "col"):
                key = f"rates_percent_per_day.{state}.{part}"
                rate = getattr(getattr(self.rates_percent_per_day, state), part)
                if isinstance(rate, tuple) and len(rate) != self.days:
                    problems.append((key, f"expected a number or a list of protocol.growth.days = {self.days} "
                                          f"values (one per growth increment, day t -> t + 1), got "
                                          f"{len(rate)} values"))
                    continue
                if self.increment != "taylor":
                    continue
                # the time law only scales a rate towards 0, so the table value decides
                for t, r in enumerate(rate if isinstance(rate, tuple) else (rate,)):
                    if 1 + r / 100 * self.dt_days <= 0:
                        at = f"{key}[{t}]" if isinstance(rate, tuple) else key
                        problems.append((at, f"expected 1 + rate/100 * dt_days > 0 for increment 'taylor' "
                                             f"(dt_days = {_fmt(self.dt_days)}), got {_fmt(r)}"))
                        break
        _raise_problems(problems)
        return self


class Protocol(_Section):
    precompression: Precompression = Precompression()
    permeation: Permeation = Permeation()
    growth: Growth = Growth()
    contact_check: bool = Field(
        True, description="stop the run with status contact_lost after the first permeation day whose "
        "solid stress_zz at the supply platen is tensile (> 0 MPa): the bonded-platen model holds a disk "
        "that would lift off (docs/theory.md); false: keep the bonded model on every day")


# --------------------------------------------------------------------------- postgrowth, output, solver
class Postgrowth(_Section):
    """Transfer to the CC chamber, confined compression, release, slicing (Sec. 2.6)."""

    days: Annotated[tuple[Annotated[int, Field(ge=0)], ...], Field(strict=False)] = Field(
        (), description="growth days whose checkpoint gets the postgrowth tests (0 = day-0 specimen); sorted")
    cc_strains: Annotated[tuple[Annotated[float, Field(gt=0, lt=0.8)], ...], Field(strict=False, min_length=1)] = Field(
        (0.15, 0.30, 0.45), description="confined-compression engineering strains (fraction), Sec. 2.6")
    n_slices: int = Field(3, ge=1, description="equal-thickness slices S, M, D (supply -> drain), Sec. 2.6")

    @field_validator("days")
    @classmethod
    def _distinct_days(cls, days: tuple[int, ...]) -> tuple[int, ...]:
        if len(set(days)) != len(days):
            raise PydanticCustomError("cgfem", "expected distinct days, got {got}", {"got": list(days)})
        return tuple(sorted(days))

    @field_validator("cc_strains")
    @classmethod
    def _increasing_strains(cls, strains: tuple[float, ...]) -> tuple[float, ...]:
        if any(b <= a for a, b in zip(strains, strains[1:])):
            raise PydanticCustomError("cgfem", "expected strictly increasing strains, got {got}",
                                      {"got": list(strains)})
        return strains


class Output(_Section):
    vtu: bool = Field(True, description="write vtu/*.vtu and vtu/specimen.pvd (ParaView)")
    figures: bool = Field(True, description="draw figures/*.png from the tables")


class Newton(_Section):
    max_iter: int = Field(25, ge=1, description="Newton iterations per load step")
    rtol: float = Field(1e-8, gt=0, lt=1, description="max-norm residual of each field (u, p) relative to "
                                                      "the step's first residual (-)")
    atol: float = Field(1e-12, ge=0, description="max-norm residual relative to a typical nodal force or "
                                                 "fluid flow (-)")


class Stepping(_Section):
    """Adaptive load stepping; fractions are of the step's total load."""

    cutback: float = Field(0.5, gt=0, lt=1, description="step fraction multiplier after a failed step")
    grow: float = Field(1.5, ge=1, description="step fraction multiplier after an easy step")
    easy_iterations: int = Field(5, ge=1, description="a step converging in at most this many iterations is easy")
    min_fraction: float = Field(1e-4, gt=0, le=1, description="smallest step fraction before giving up")
    initial_fraction: float = Field(0.1, gt=0, le=1, description="first step fraction")

    @model_validator(mode="after")
    def _min_below_initial(self) -> Stepping:
        if self.min_fraction > self.initial_fraction:
            _raise_problems([("min_fraction", f"expected at most initial_fraction = "
                                              f"{_fmt(self.initial_fraction)}, got {_fmt(self.min_fraction)}")])
        return self


class Solver(_Section):
    linear: Literal["auto", "pardiso", "superlu"] = Field(
        "auto", description="sparse direct solver; auto = pardiso if importable, else superlu")
    newton: Newton = Newton()
    stepping: Stepping = Stepping()
    threads: int = Field(2, ge=1, description="threads for numba kernels and the linear solver")


# --------------------------------------------------------------------------- root
_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


class Config(_Section):
    """A whole experiment: specimen, material, bioreactor protocol, postgrowth tests, solver."""

    name: str = Field(description="run name; results go to results/<name>/ (letters, digits, . _ -)")
    description: str = Field("", description="free text, kept in config.resolved.yaml")
    specimen: Specimen = Specimen()
    mesh: Mesh = Mesh()
    material: Material = Material()
    protocol: Protocol = Protocol()
    postgrowth: Postgrowth = Postgrowth()
    output: Output = Output()
    solver: Solver = Solver()

    @field_validator("name")
    @classmethod
    def _safe_folder_name(cls, name: str) -> str:
        if not _SAFE_NAME.fullmatch(name):
            raise PydanticCustomError(
                "cgfem", "expected a safe folder name (1-100 letters, digits, '.', '_' or '-', starting with "
                         "a letter or digit), got {got}", {"got": repr(name)})
        return name

    @model_validator(mode="after")
    def _cross_section_checks(self) -> Config:
        problems = []
        n_slices = self.postgrowth.n_slices
        if self.mesh.n_thickness % n_slices:
            problems.append(("mesh.n_thickness", f"expected a multiple of postgrowth.n_slices = {n_slices}, "
                                                 f"got {self.mesh.n_thickness}"))
        days = self.protocol.growth.days
        late = [day for day in self.postgrowth.days if day > days]
        if late:
            problems.append(("postgrowth.days", f"expected days in 0..protocol.growth.days = {days}, "
                                                f"got {', '.join(map(str, late))}"))
        h0, h = self.specimen.height_mm, self.protocol.precompression.height_mm
        for key, value in (("protocol.permeation.velocity_um_per_s", self.protocol.permeation.velocity_um_per_s),
                           ("protocol.precompression.height_mm", h)):
            if isinstance(value, tuple) and len(value) != days + 1:
                problems.append((key, f"expected a number or a list of protocol.growth.days + 1 = {days + 1} "
                                      f"per-day values (day 0 .. {days}), got {len(value)} values"))
        for day, hd in enumerate(h if isinstance(h, tuple) else (h,)):
            if hd > h0:
                on = f" on day {day}" if isinstance(h, tuple) else ""
                problems.append(("protocol.precompression.height_mm",
                                 f"expected at most specimen.height_mm = {_fmt(h0)}, got {_fmt(hd)}{on}"))
                break
        _raise_problems(problems)
        return self
