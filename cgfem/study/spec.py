"""The study file: what varies around a base config, validated as strictly as the run config.

Public: ``load_study(path) -> Study`` (spec, base config and every case config, all validated),
``Study.resolved_yaml()``. Every problem is one line ``key: expected ..., got ...`` in a
:class:`cgfem.errors.ConfigError` (exit 2); nothing is written by loading.

Keys: ``name``, ``description``, ``base`` (a run config, relative to the study file), ``set``
(fixed overrides, dotted keys as ``--set``), ``design`` (grid | latin_hypercube | monte_carlo |
saltelli), ``samples`` (not for grid; for saltelli the N base samples, a power of 2, giving
N (2k + 2) cases for k sampled keys, no grid axes: see :mod:`cgfem.study.sensitivity`), ``seed``,
``vary`` (each ``key`` with ``values`` = a grid axis, or a ``distribution`` normal | lognormal |
uniform with ``mean`` and ``cv`` or ``sd``, optional ``low``/``high`` truncation; uniform takes
``low`` and ``high``; or ``from_fit: FIT_DIR``, the keys of a `cgfem fit` drawn jointly:
:mod:`cgfem.study.from_fit`), ``correlation`` (``[{keys: [A, B], r: R}, ...]`` between sampled
keys: :mod:`cgfem.study.sampling`), ``power`` (defaults of ``cgfem power``), ``refine_on_capacity``
(rerun a case stopped by a mesh verdict at the resolution the verdict names:
:mod:`cgfem.study.refine`). A varied
``specimen.composition.<c>.volume_fraction`` must name the constituent that keeps the four fractions
summing to 1 (``balance: water``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field

from cgfem.config.keys import Bounds, bounds, get, key_type, schema_field, set_value, unknown_key
from cgfem.config.load import (read_yaml_mapping, _show, load_config, load_config_dict, parse_overrides,
                               validate_spec)
from cgfem.config.schema import Config
from cgfem.errors import ConfigError
from cgfem.study.sampling import Dist, grid_points, sample_values

__all__ = ["Case", "Study", "StudySpec", "VaryEntry", "load_study", "load_study_dict"]

CONSTITUENTS = ("water", "col", "gag", "other")
MAX_CASES = 100_000
MAX_CASE_ERRORS = 5
# a distribution may leave out low/high only where it puts less than this probability beyond the
# key's bound; it is then truncated at the bound, so no case can get an invalid value
TAIL_TOLERANCE = 1e-9


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, populate_by_name=True)


class VaryEntry(_Strict):
    key: str | None = Field(None, description="dotted config key, e.g. material.pg.alpha1_MPa (not with from_fit)")
    values: Annotated[list[Any], Field(strict=False)] | None = Field(
        None, description="grid axis: every value is a case (or a group of sampled cases)")
    distribution: Literal["normal", "lognormal", "uniform"] | None = Field(
        None, description="sampled key: normal | lognormal (mean, cv or sd) | uniform (low, high)")
    mean: float | None = Field(None, description="mean of the untruncated distribution (unit of the key)")
    cv: float | None = Field(None, gt=0, description="coefficient of variation sd/mean (-)")
    sd: float | None = Field(None, gt=0, description="standard deviation (unit of the key)")
    low: float | None = Field(None, description="lower truncation (or uniform lower end), unit of the key")
    high: float | None = Field(None, description="upper truncation (or uniform upper end), unit of the key")
    balance: Literal["water", "col", "gag", "other"] | None = Field(
        None, description="for a varied specimen.composition.<c>.volume_fraction: the constituent whose "
                          "fraction becomes 1 - (sum of the others), so the four always sum to 1")
    from_fit: str | None = Field(
        None, description="a cgfem fit output folder (relative to the study file): its identifiable keys drawn "
                          "jointly from the normal with the fit's estimates and covariance (no other field)")


class PowerSpec(_Strict):
    alpha: float = Field(0.05, gt=0, lt=1, description="two-sided significance level (-)")
    power: float = Field(0.8, gt=0, lt=1, description="target power 1 - beta (-)")
    n_max: int = Field(30, ge=2, description="largest number of specimens per group considered feasible")
    measurement_sd: dict[str, Union[float, str]] = Field(
        default_factory=dict, description="outcome (without day<d>. prefix) or glob pattern -> measurement "
                                          "error SD in the outcome's unit, or 'P%' of the group-a mean")


class CorrelationEntry(_Strict):
    keys: Annotated[list[str], Field(strict=False, min_length=2, max_length=2)] = Field(
        description="two sampled keys of vary")
    r: float = Field(gt=-1, lt=1, description="monte_carlo: correlation of the normal scores (Gaussian copula); "
                                              "latin_hypercube: target rank (Spearman) correlation (Iman-Conover)")


class StudySpec(_Strict):
    name: str = Field(description="study name (letters, digits, . _ -); the default folder is results/<name>")
    description: str = ""
    base: str = Field(description="run config the cases start from, relative to the study file")
    set_: dict[str, Any] = Field(default_factory=dict, alias="set",
                                 description="fixed overrides of every case, dotted keys as --set")
    design: Literal["grid", "latin_hypercube", "monte_carlo", "saltelli"]
    samples: int | None = Field(None, ge=1, description="sampled specimens per grid point (not for grid); "
                                                        "saltelli: N base samples (a power of 2), N (2k + 2) cases")
    seed: int = Field(0, ge=0, description="seed of numpy.random.default_rng for the sampled values")
    vary: Annotated[list[VaryEntry], Field(strict=False, min_length=1)]
    correlation: Annotated[list[CorrelationEntry], Field(strict=False)] = Field(
        default_factory=list, description="pairwise correlations between sampled keys: [{keys: [A, B], r: R}, ...]")
    power: PowerSpec = PowerSpec()
    refine_on_capacity: bool = Field(
        False, description="a case that stops because its mesh cannot carry a steady state the "
                           "specimen has (reason 'day <d>: mesh: ...') is run again with the "
                           "mesh.n_thickness the verdict names, instead of being a failed row")


@dataclass
class Case:
    index: int
    name: str                      # case_NNNN
    values: dict[str, Any]         # dotted key -> value (varied keys, then the balancing fraction)
    cfg: Config


@dataclass
class Study:
    spec: StudySpec
    path: Path | None
    base_path: Path
    base_data: dict                # base config + set, as a plain mapping (resolved)
    cases: list[Case] = field(default_factory=list)
    columns: list[str] = field(default_factory=list)    # the varied-value columns of study.csv
    from_fit: Any = None           # cgfem.study.from_fit.FitDraws of a from_fit entry (None without)

    @property
    def kind(self) -> str:
        """parameter_uncertainty (vary holds only from_fit), grid, sensitivity (saltelli) or variability."""
        if all(e.from_fit is not None for e in self.spec.vary):
            return "parameter_uncertainty"
        return {"grid": "grid", "saltelli": "sensitivity"}.get(self.spec.design, "variability")

    def resolved_yaml(self) -> str:
        """study.resolved.yaml: the spec with defaults, the resolved base config and the case count."""
        data = self.spec.model_dump(mode="json", by_alias=True, exclude_none=True)
        if not data.get("correlation"):
            data.pop("correlation", None)     # a study without the section resolves as before it existed
        if self.kind == "parameter_uncertainty":
            data["kind"] = self.kind
        data["cases"] = len(self.cases)
        data["value_columns"] = list(self.columns)
        if self.from_fit is not None:
            data["from_fit"] = self.from_fit.record()
        if self.spec.design == "saltelli":
            from cgfem.study.sensitivity import saltelli_record

            data["saltelli"] = saltelli_record(self.spec)
        data["base_config"] = self.base_data
        return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100)


# ------------------------------------------------------------------------------------------- loading
def load_study(path: str | Path, overrides=(), samples: int | None = None) -> Study:
    """Read and validate a study file; `overrides` (``KEY=VALUE``) are added to its ``set`` and
    `samples` replaces its ``samples`` (e.g. a quick pilot of a large Monte Carlo)."""
    path = Path(path)
    data = read_yaml_mapping(path, "study", "name, base, design, vary, ...")
    if overrides:
        data = {**data, "set": {**(data.get("set") or {}), **dict(parse_overrides(overrides))}}
    if samples is not None:
        data = {**data, "samples": samples}
    return load_study_dict(data, path.parent, path)


def load_study_dict(data: dict, root: Path | str = ".", path: Path | None = None) -> Study:
    spec = validate_spec(StudySpec, data, "study", _STUDY_FIELDS)
    problems = []
    base_path = (Path(root) / spec.base)
    if not base_path.is_file():
        problems.append(f"base: expected an existing run config (relative to the study file), got "
                        f"{spec.base!r} (no such file: {base_path})")
        raise ConfigError(problems)
    problems += _check_set(spec)
    if problems:
        raise ConfigError(problems)
    base_raw = load_config(base_path)              # the base alone must be valid (its own messages)
    merged = base_raw.model_dump(mode="json")
    for key, value in spec.set_.items():
        set_value(merged, key, value)
    base_cfg = load_config_dict(merged)            # base + set
    base_data = base_cfg.model_dump(mode="json")
    problems = _check_vary(spec, base_data)
    fit_draws = None
    for i, e in enumerate(spec.vary):
        if e.from_fit is not None and not problems:
            from cgfem.study.from_fit import load_from_fit

            fit_draws, more = load_from_fit(Path(root) / e.from_fit, f"vary[{i}]")
            problems += more or _check_fit_keys(spec, fit_draws, f"vary[{i}]")
    problems += _check_correlation(spec, [*fit_draws.keys, *fit_draws.fixed] if fit_draws else ())
    if problems:
        raise ConfigError(problems)
    study = Study(spec, path, base_path, base_data, from_fit=fit_draws)
    _build_cases(study)
    return study


# ------------------------------------------------------------------------------------------- checks
def _check_set(spec: StudySpec) -> list[str]:
    problems = []
    for key in spec.set_:
        msg = unknown_key(key)
        if msg:
            problems.append(f"set.{msg}, got {key!r}")
        elif schema_field(key) is None:
            problems.append(f"set.{key}: expected a config key with a value, got a section "
                            f"(give its keys, e.g. {key}.<key>)")
    return problems


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _check_vary(spec: StudySpec, base: dict) -> list[str]:
    problems: list[str] = []
    seen: dict[str, int] = {}
    balancers = set()
    varied_fractions = []
    n_fit = 0
    for i, e in enumerate(spec.vary):
        at = f"vary[{i}]"
        if e.from_fit is not None:
            n_fit += 1
            problems += _check_from_fit_entry(at, e, spec, n_fit)
            continue
        if e.key is None:
            problems.append(f"{at}.key: expected a dotted config key (or from_fit: FIT_DIR), got nothing")
            continue
        msg = unknown_key(e.key)
        if msg:
            problems.append(f"{at}.key: {msg.split(': ', 1)[1]}, got {e.key!r}")
            continue
        info = schema_field(e.key)
        if info is None:
            problems.append(f"{at}.key: expected a config key with a value, got the section {e.key!r}")
            continue
        if e.key in seen:
            problems.append(f"{at}.key: expected each key once in vary, got {e.key!r} again (also vary[{seen[e.key]}])")
        seen[e.key] = i
        if e.key in spec.set_:
            problems.append(f"{at}.key: expected a key not fixed in set, got {e.key!r} (remove it from set)")
        base_value = get(base, e.key, None)
        if isinstance(base_value, (list, tuple, dict)):
            problems.append(f"{at}.key: expected a scalar config key, got the list-valued key {e.key!r} "
                            f"(varying per-day or list values is not supported)")
            continue
        # volume fractions and their balance
        parts = e.key.split(".")
        is_fraction = parts[:2] == ["specimen", "composition"] and parts[-1] == "volume_fraction"
        if is_fraction:
            varied_fractions.append((i, parts[2]))
            if e.balance is None:
                problems.append(f"{at}.balance: expected the constituent that keeps the volume fractions summing "
                                f"to 1 (one of water, col, gag, other; usually water), got nothing")
            elif e.balance == parts[2]:
                problems.append(f"{at}.balance: expected another constituent than the varied one, got {e.balance!r}")
            else:
                balancers.add(e.balance)
        elif e.balance is not None:
            problems.append(f"{at}.balance: expected balance only for a specimen.composition.<c>.volume_fraction "
                            f"key, got balance {e.balance!r} for {e.key!r}")
        # grid axis or distribution
        if (e.values is None) == (e.distribution is None):
            problems.append(f"{at}: expected either values (a grid axis) or a distribution, got "
                            f"{'both' if e.values is not None else 'neither'}")
            continue
        if e.values is not None:
            extra = [k for k in ("mean", "cv", "sd", "low", "high") if getattr(e, k) is not None]
            if extra:
                problems.append(f"{at}.{extra[0]}: expected no {extra[0]} for a grid axis (values), got "
                                f"{_fmt(getattr(e, extra[0]))}")
            if not e.values:
                problems.append(f"{at}.values: expected at least one value (an empty grid axis gives no case), got []")
            for j, v in enumerate(e.values):
                if isinstance(v, (list, tuple, dict)):
                    problems.append(f"{at}.values[{j}]: expected a scalar value, got {_show(v)} (varying per-day "
                                    f"or list values is not supported)")
            if len(set(map(repr, e.values))) != len(e.values):
                problems.append(f"{at}.values: expected distinct values, got {_show(e.values)}")
            continue
        if spec.design == "grid":
            problems.append(f"{at}.distribution: expected values only with design grid (a distribution needs "
                            f"design monte_carlo, latin_hypercube or saltelli), got {e.distribution}")
            continue
        problems += _check_distribution(at, e, info)
    if spec.design == "saltelli":
        from cgfem.study.sensitivity import saltelli_problems

        problems += saltelli_problems(spec)
    if spec.design == "grid" and spec.samples is not None:
        problems.append(f"samples: expected no samples with design grid (each grid point is one case), got {spec.samples}")
    if spec.design != "grid":
        if spec.samples is None:
            problems.append(f"samples: expected the number of sampled specimens (>= 1) for design {spec.design}, "
                            f"got nothing")
        if not any(e.distribution or e.from_fit for e in spec.vary):
            problems.append(f"vary: expected at least one entry with a distribution for design {spec.design}, "
                            f"got only grid axes (use design grid)")
    if len(balancers) > 1:
        problems.append(f"vary: expected one balancing constituent for every varied volume fraction, got "
                        f"{', '.join(sorted(balancers))}")
    for i, c in varied_fractions:
        if c in balancers:
            problems.append(f"vary[{i}].key: expected the balancing constituent {c!r} not to be varied itself, "
                            f"got {spec.vary[i].key!r}")
    return problems


def _check_from_fit_entry(at: str, e: VaryEntry, spec: StudySpec, n_fit: int) -> list[str]:
    """A ``{from_fit: FIT_DIR}`` entry: no other field, one such entry, design monte_carlo (saltelli's own
    check names it for that design)."""
    extra = [k for k in ("key", "values", "distribution", "mean", "cv", "sd", "low", "high", "balance")
             if getattr(e, k) is not None]
    if extra:
        return [f"{at}.{extra[0]}: expected no {extra[0]} with from_fit (the fit's keys and their distribution "
                f"come from the fit), got {_fmt(getattr(e, extra[0]))}"]
    if n_fit > 1:
        return [f"{at}.from_fit: expected one from_fit entry in vary, got a second one ({e.from_fit!r})"]
    if spec.design in ("grid", "latin_hypercube"):
        return [f"{at}.from_fit: expected design monte_carlo with from_fit (the fit's keys are drawn jointly "
                f"from a normal truncated by rejection, which keeps no Latin hypercube strata or grid), got "
                f"design {spec.design}"]
    return []


def _check_fit_keys(spec: StudySpec, fd, at: str) -> list[str]:
    """The fit's keys (drawn or kept) are not varied or set elsewhere in the study."""
    problems = []
    for key in [*fd.keys, *fd.fixed]:
        if key in spec.set_:
            problems.append(f"{at}.from_fit: expected the fit's keys not fixed in set, got {key!r} (remove it "
                            f"from set)")
        others = [j for j, e in enumerate(spec.vary) if e.key == key]
        if others:
            problems.append(f"vary[{others[0]}].key: expected a key the fit of {at}.from_fit does not hold, got "
                            f"{key!r} (the fit draws it)")
    return problems


def _check_correlation(spec: StudySpec, fit_keys=()) -> list[str]:
    """The correlation section: sampled keys of vary, each pair once, a positive definite matrix."""
    if not spec.correlation:
        return []
    import numpy as np

    from cgfem.study.sampling import correlation_matrix, spearman_to_pearson

    if spec.design == "grid":
        return [f"correlation: expected no correlation with design grid (a grid has no sampled keys), got "
                f"{len(spec.correlation)} entries"]
    if spec.design == "saltelli":
        return []                                    # saltelli_problems names it
    sampled = [e.key for e in spec.vary if e.distribution is not None]
    grid = {e.key for e in spec.vary if e.values is not None}
    problems, pairs, seen = [], [], {}
    for i, c in enumerate(spec.correlation):
        at = f"correlation[{i}]"
        a, b = c.keys
        bad = False
        for j, k in enumerate(c.keys):
            if k not in sampled:
                what = ("a grid axis" if k in grid else
                        "a key the fit of from_fit draws (its covariance gives its correlations)"
                        if k in fit_keys else "a key vary does not sample")
                problems.append(f"{at}.keys[{j}]: expected a key of vary with a distribution, got {k!r}, {what}")
                bad = True
        if bad:
            continue
        if a == b:
            problems.append(f"{at}.keys: expected two different keys, got {a!r} twice")
            continue
        pair = frozenset((a, b))
        if pair in seen:
            problems.append(f"{at}.keys: expected each pair of keys once, got {a!r}, {b!r} again (also "
                            f"correlation[{seen[pair]}])")
            continue
        seen[pair] = i
        pairs.append((a, b, c.r))
    if problems:
        return problems
    keys = [k for k in sampled if any(k in p[:2] for p in pairs)]
    R = correlation_matrix(keys, pairs)
    w = np.linalg.eigvalsh(R)
    if w.min() <= 1e-10:
        return [f"correlation: expected a positive definite correlation matrix of {', '.join(keys)}, got one with "
                f"the eigenvalue {w.min():.3g} (these pairwise correlations contradict each other)"]
    if spec.design == "latin_hypercube":
        wp = np.linalg.eigvalsh(spearman_to_pearson(R))
        if wp.min() <= 1e-10:
            return [f"correlation: expected rank correlations a normal copula can have, got normal-score "
                    f"correlations 2 sin(pi r / 6) with the eigenvalue {wp.min():.3g}"]
        if spec.samples is not None and spec.samples <= len(sampled):
            return [f"samples: expected more samples than the {len(sampled)} sampled keys for a correlated "
                    f"latin_hypercube (Iman-Conover), got {spec.samples}"]
    return []


def _check_distribution(at: str, e: VaryEntry, info) -> list[str]:
    p: list[str] = []
    kind = key_type(info)
    if kind not in ("float", "per_day"):
        what = "an integer key (vary it with values)" if kind == "int" else "a key that is not a number"
        return [f"{at}.distribution: expected a real-valued config key for a distribution, got {e.key!r}, {what}"]
    if e.distribution == "uniform":
        extra = [k for k in ("mean", "cv", "sd") if getattr(e, k) is not None]
        if extra:
            p.append(f"{at}.{extra[0]}: expected only low and high for a uniform distribution, got "
                     f"{extra[0]} = {_fmt(getattr(e, extra[0]))}")
        for k in ("low", "high"):
            if getattr(e, k) is None:
                p.append(f"{at}.{k}: expected a number for a uniform distribution (low and high), got nothing")
    else:
        if e.mean is None:
            p.append(f"{at}.mean: expected a number for a {e.distribution} distribution, got nothing")
        if (e.cv is None) == (e.sd is None):
            p.append(f"{at}: expected exactly one of cv and sd for a {e.distribution} distribution, got "
                     f"{'both' if e.cv is not None else 'neither'}")
        if e.distribution == "lognormal" and e.mean is not None and e.mean <= 0:
            p.append(f"{at}.mean: expected a number > 0 for a lognormal distribution, got {_fmt(e.mean)}")
    if e.low is not None and e.high is not None and e.low >= e.high:
        p.append(f"{at}.high: expected a number > low = {_fmt(e.low)}, got {_fmt(e.high)}")
    if p:
        return p
    b = bounds(info)
    tail = _tails(e, b)
    for side, bound, strict, name in (("low", b.lower, b.lower_open, "below"),
                                      ("high", b.upper, b.upper_open, "above")):
        if not math.isfinite(bound):
            continue
        op = (">" if strict else ">=") if side == "low" else ("<" if strict else "<=")
        given = getattr(e, side)
        if given is not None:
            bad = (given < bound or (given == bound and strict)) if side == "low" else \
                (given > bound or (given == bound and strict))
            if bad:
                p.append(f"{at}.{side}: expected a number {op} {_fmt(bound)} ({e.key} must be {op} "
                         f"{_fmt(bound)}), got {_fmt(given)}")
        elif tail[side] > TAIL_TOLERANCE:
            p.append(f"{at}.{side}: expected a truncation {side} {op} {_fmt(bound)} ({e.key} must be {op} "
                     f"{_fmt(bound)}; this {e.distribution} distribution puts {tail[side]:.2g} of its "
                     f"probability {name}), got nothing")
    if not p and e.distribution != "uniform":
        d = _dist(e)
        lo, hi = d.cdf_bounds()
        if hi - lo < 1e-9:
            p.append(f"{at}: expected low/high that keep some probability of the distribution, got "
                     f"[{_fmt(e.low)}, {_fmt(e.high)}] around mean {_fmt(e.mean)}")
    return p


def _dist(e: VaryEntry, key_bounds: Bounds | None = None) -> Dist:
    """The entry's distribution; `key_bounds` (from the key's schema) truncate where low/high are not
    given (only reached when the tail beyond the bound is below TAIL_TOLERANCE)."""
    if e.distribution == "uniform":
        return Dist("uniform", low=e.low, high=e.high)
    sd = e.sd if e.sd is not None else abs(e.cv * e.mean)
    low, high = e.low, e.high
    if key_bounds is not None:
        lo_b, hi_b = key_bounds.lower, key_bounds.upper
        if low is None and math.isfinite(lo_b) and not (e.distribution == "lognormal" and lo_b <= 0):
            low = lo_b
        if high is None and math.isfinite(hi_b):
            high = hi_b
    return Dist(e.distribution, mean=e.mean, sd=sd, low=low, high=high)


def _tails(e: VaryEntry, b: Bounds) -> dict[str, float]:
    """Probability of the untruncated distribution below the lower / above the upper bound of the key."""
    if e.distribution == "uniform":
        return {"low": 0.0, "high": 0.0}
    d = Dist(e.distribution, mean=e.mean, sd=e.sd if e.sd is not None else abs(e.cv * e.mean)).frozen()
    low = float(d.cdf(b.lower)) if math.isfinite(b.lower) else 0.0
    high = float(d.sf(b.upper)) if math.isfinite(b.upper) else 0.0
    return {"low": low, "high": high}


# ------------------------------------------------------------------------------------------- cases
def _build_cases(study: Study) -> None:
    spec = study.spec
    grid = [e for e in spec.vary if e.values is not None]
    sampled = [e for e in spec.vary if e.distribution is not None]
    points = grid_points([e.values for e in grid])
    n_samples = spec.samples if spec.design != "grid" else 1
    if spec.design == "saltelli":                  # N (2k + 2) rows of Saltelli's matrix, no grid axes
        n_samples = spec.samples * (2 * len(sampled) + 2)
    n_cases = len(points) * n_samples
    if n_cases > MAX_CASES:
        how = (f"N (2k + 2) = {spec.samples} x {2 * len(sampled) + 2} for design saltelli"
               if spec.design == "saltelli" else f"{len(points)} grid points x {n_samples} samples")
        raise ConfigError(f"vary: expected at most {MAX_CASES} cases, got {n_cases} ({how})")
    n_draw = spec.samples if spec.design == "saltelli" else n_samples     # saltelli: N base samples
    corr = None
    if spec.correlation:
        from cgfem.study.sampling import correlation_matrix

        corr = correlation_matrix([e.key for e in sampled], [(*c.keys, c.r) for c in spec.correlation])
    draws = (sample_values([_dist(e, bounds(e.key)) for e in sampled], spec.design, n_draw, spec.seed, corr)
             if sampled else None)
    fd = study.from_fit
    fit_values = fd.draw(n_samples, spec.seed) if fd is not None else None
    balance = next((e.balance for e in spec.vary if e.balance), None)
    columns = [k for e in spec.vary for k in ([e.key] if e.from_fit is None else fd.keys)]
    bal_key = f"specimen.composition.{balance}.volume_fraction" if balance else None
    if bal_key:
        columns.append(bal_key)
    study.columns = columns
    problems: list[str] = []
    n_bad = 0
    index = 0
    for point in points:
        for s in range(n_samples):
            values: dict[str, Any] = {}
            for e in spec.vary:
                if e.values is not None:
                    values[e.key] = point[grid.index(e)]
                elif e.from_fit is not None:
                    values.update({k: float(v) for k, v in zip(fd.keys, fit_values[s])})
                else:
                    values[e.key] = float(draws[s, sampled.index(e)])
            data = copy.deepcopy(study.base_data)
            for key, value in (fd.fixed.items() if fd is not None else ()):
                set_value(data, key, value)          # a key the fit cannot determine: the fitted config's value
            data["name"] = f"{spec.name}_case_{index:04d}"
            if "solver.threads" not in spec.set_:
                data["solver"]["threads"] = 1
            for key, value in values.items():
                set_value(data, key, value)
            if bal_key:
                comp = data["specimen"]["composition"]
                others = sum(comp[c]["volume_fraction"] for c in CONSTITUENTS if c != balance)
                values[bal_key] = 1.0 - others
                comp[balance]["volume_fraction"] = values[bal_key]
            name = f"case_{index:04d}"
            try:
                cfg = load_config_dict(data)
            except ConfigError as exc:
                n_bad += 1
                if n_bad <= MAX_CASE_ERRORS:
                    shown = ", ".join(f"{k} = {_fmt(v)}" for k, v in values.items())
                    problems.append(f"{name} ({shown}): {exc.messages[0]}")
                cfg = None
            study.cases.append(Case(index, name, values, cfg))
            index += 1
    if problems:
        if n_bad > MAX_CASE_ERRORS:
            problems.append(f"vary: {n_bad - MAX_CASE_ERRORS} more of the {n_cases} generated cases are invalid; "
                            f"narrow the distributions (low/high)")
        raise ConfigError(problems)


# ------------------------------------------------------------------------------------------- messages
_STUDY_FIELDS = {"": StudySpec, "vary": VaryEntry, "power": PowerSpec, "correlation": CorrelationEntry}
