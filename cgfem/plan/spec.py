"""The plan file of ``cgfem plan``: validated as strictly as a run config; nothing is written.

Public: ``load_plan(path) -> Plan``, ``load_plan_dict(data, root) -> Plan``. Every problem is one
line ``key: expected ..., got ...`` in a :class:`cgfem.errors.ConfigError` (exit 2).

Keys: ``name``, ``description``, ``base`` (a run config, relative to the plan file), ``set``
(fixed overrides, dotted keys as in study files), ``estimate`` (numeric config keys whose
standard errors the experiment should make small), ``candidate_days`` (harvest days to choose
from, increasing, within 0..protocol.growth.days after ``set``), ``measures`` (each a mapping
``measure``, ``slice``, ``sd``: an output column as in ``cgfem fit``'s DATA.csv, and the SD of one
measurement on one disk, a number in the measure's unit or ``"P%"`` of the model value on that
day), ``specimens`` (the total number N of disks), ``fixed`` (``{day: minimum count}``, e.g. the
day-0 controls ``{0: 4}``), ``criterion`` (``D`` | ``A`` | ``se:<estimated key>``) and
``difference`` (``central`` | ``forward``: the finite-difference scheme of the Jacobians).

The model runs use the base config + ``set`` with ``protocol.growth.days = max(candidate_days)``
(growth runs to the last candidate day; per-day lists under ``protocol`` are cut to those days),
``postgrowth.days = candidate_days`` (the base's postgrowth days are not used), no VTU, no
figures and one solver thread.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from cgfem.config.keys import bounds, did_you_mean, get, set_value
from cgfem.config.load import _show, load_config_dict, read_yaml_mapping, validate_spec
from cgfem.errors import ConfigError, InputError

__all__ = ["MeasureSpec", "Plan", "PlanMeasure", "PlanSpec", "key_bounds", "load_plan", "load_plan_dict"]

_PERCENT = re.compile(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*%\s*")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, populate_by_name=True)


class MeasureSpec(_Strict):
    measure: str = Field(description="an output column: of slices.csv (with a slice), release.csv or "
                                     "daily.csv (slice empty), as in cgfem fit's DATA.csv")
    slice: str | None = Field(None, description="S, M, D (or L1..Ln) or total for a slices.csv measure; "
                                                "empty for release.csv and daily.csv measures")
    sd: Any = Field(description="SD of one measurement on one disk: a number in the "
                                              "measure's unit, or 'P%' of the model value on that day")


class PlanSpec(_Strict):
    name: str = Field(description="plan name (letters, digits, . _ -); the default folder is results/<name>")
    description: str = ""
    base: str = Field(description="run config, relative to the plan file")
    set_: dict[str, Any] = Field(default_factory=dict, alias="set",
                                 description="fixed overrides, dotted keys as --set")
    estimate: Annotated[list[str], Field(min_length=1)] = Field(
        description="numeric config keys to estimate, e.g. protocol.growth.rates_percent_per_day.stimulated.pg")
    candidate_days: Annotated[list[int], Field(min_length=1)] = Field(
        description="harvest days to choose from (increasing; growth runs to the last)")
    measures: Annotated[list[MeasureSpec], Field(min_length=1)]
    specimens: int = Field(ge=1, description="total number of disks N")
    fixed: dict[int, int] = Field(default_factory=dict,
                                  description="minimum disks per day, e.g. {0: 4} for day-0 controls")
    criterion: str = Field("D", description="D (max det of the information) | A (min sum of relative "
                                            "variances) | se:<estimated key> (min that key's SE)")
    difference: Literal["central", "forward"] = Field(
        "central", description="finite-difference scheme of the Jacobians (2 or 1 runs per key)")


@dataclass
class PlanMeasure:
    table: str            # slices | release | daily
    measure: str
    slice: str            # "" for release and daily measures
    sd: float             # absolute SD (unit of the measure), or the relative SD when relative
    relative: bool        # True: sd is a fraction of the model value on each day
    sd_text: str          # as written in the plan file

    @property
    def label(self) -> str:
        return f"{self.measure}[{self.slice}]" if self.slice else self.measure


@dataclass
class Plan:
    spec: PlanSpec
    path: Path | None
    base_path: Path
    cfg: Any                              # the run config of the model runs (validated Config)
    keys: list[str]
    theta: list[float]                    # the estimated keys' values in the run config
    bounds: list[tuple[float, float, bool, bool]]
    days: list[int]
    measures: list[PlanMeasure]
    fixed: dict[int, int]
    criterion: str                        # D | A | se
    criterion_key: str | None = None      # the key of se:<key>
    notes: list[str] = field(default_factory=list)

    @property
    def specimens(self) -> int:
        return self.spec.specimens


# ------------------------------------------------------------------------------------- the keys
def key_bounds(key: str, cfg) -> tuple[float, float, bool, bool]:
    """(lower, upper, lower_open, upper_open) of a numeric config key from its schema; ValueError
    (the reason, without the key) if `key` is not a numeric key with a value in `cfg`.

    The one place the plan uses the config's key helpers (the same ones `cgfem fit` and
    `cgfem study` use for their keys)."""
    from cgfem.fit import check_params

    try:
        check_params([key], cfg)
    except InputError as exc:
        raise ValueError(str(exc).split(": ", 1)[-1]) from None
    return tuple(bounds(key))


# ------------------------------------------------------------------------------------- loading
def load_plan(path: str | Path) -> Plan:
    path = Path(path)
    data = read_yaml_mapping(path, "plan", "name, base, estimate, candidate_days, measures, specimens, ...")
    return load_plan_dict(data, path.parent, path)


def load_plan_dict(data: dict, root: Path | str = ".", path: Path | None = None) -> Plan:
    from cgfem.study.spec import _check_set

    spec = validate_spec(PlanSpec, data, "plan", _FIELDS, _dotted)
    base_path = Path(root) / spec.base
    if not base_path.is_file():
        raise ConfigError(f"base: expected an existing run config (relative to the plan file), got "
                          f"{spec.base!r} (no such file: {base_path})")
    problems = _check_set(spec)
    if problems:
        raise ConfigError(problems)
    from cgfem.config import load_config

    base_cfg = load_config(base_path)              # the base alone must be valid (its own messages)
    merged = base_cfg.model_dump(mode="json")
    merged["postgrowth"]["days"] = []              # the plan harvests on its candidate days instead
    for key, value in spec.set_.items():
        set_value(merged, key, value)
    try:
        cfg = load_config_dict(merged)             # base + set
    except ConfigError as exc:
        raise ConfigError([_in_set(m, spec.set_) for m in exc.messages]) from None
    days = _check_days(spec, cfg)
    keys, theta, bounds = _check_estimate(spec, cfg)
    measures = _check_measures(spec, cfg)
    fixed = _check_fixed(spec, days)
    criterion, ckey = _check_criterion(spec, keys, theta)
    run_cfg = _run_config(spec, merged, cfg, days, measures)
    return Plan(spec, path, base_path, run_cfg, keys, theta, bounds, days, measures, fixed, criterion, ckey)


def _in_set(message: str, set_: dict) -> str:
    """A config problem caused by `set`: name it as set.<key>."""
    key = message.split(":", 1)[0]
    return f"set.{message}" if key in set_ else message


# ------------------------------------------------------------------------------------- checks
def _check_days(spec: PlanSpec, cfg) -> list[int]:
    days = list(spec.candidate_days)
    n = cfg.protocol.growth.days
    bad = [d for d in days if not 0 <= d <= n]
    if bad:
        raise ConfigError(f"candidate_days: expected days in 0..protocol.growth.days = {n} (after set), "
                          f"got {bad[0]}")
    if len(set(days)) != len(days):
        raise ConfigError(f"candidate_days: expected distinct days, got {_show(days)}")
    if days != sorted(days):
        raise ConfigError(f"candidate_days: expected days in increasing order, got {_show(days)}")
    return days


def _check_estimate(spec: PlanSpec, cfg):
    keys, theta, bounds = [], [], []
    for i, key in enumerate(spec.estimate):
        at = f"estimate[{i}]"
        if key in keys:
            raise ConfigError(f"{at}: expected each key once, got {key!r} again "
                              f"(also estimate[{keys.index(key)}])")
        try:
            b = key_bounds(key, cfg)
        except ValueError as exc:
            raise ConfigError(f"{at}: {exc}") from None
        value = get(cfg, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{at}: expected a key with one finite number in the config (after set), got "
                              f"{_show(value)} for {key}")
        keys.append(key)
        theta.append(float(value))
        bounds.append(b)
    return keys, theta, bounds


def _measure_catalogue(cfg):
    from cgfem.fit import measures

    return measures(cfg)


def _check_measures(spec: PlanSpec, cfg) -> list[PlanMeasure]:
    from cgfem.post.measures import slice_names

    cat = _measure_catalogue(cfg)
    names = slice_names(cfg.postgrowth.n_slices) + ["total"]
    out: list[PlanMeasure] = []
    for i, m in enumerate(spec.measures):
        at = f"measures[{i}]"
        sl = (m.slice or "").strip()
        if sl:
            if m.measure not in cat["slices"]:
                raise ConfigError(f"{at}.measure: expected a slices.csv column with a slice "
                                  f"({', '.join(cat['slices'])}), got {m.measure!r}")
            if sl not in names:
                raise ConfigError(f"{at}.slice: expected one of {', '.join(names)} for {m.measure}, got {sl!r}")
            table = "slices"
        elif m.measure in cat["release"]:
            table = "release"
        elif m.measure in cat["daily"]:
            table = "daily"
        elif m.measure in cat["slices"]:
            raise ConfigError(f"{at}.slice: expected one of {', '.join(names)} for {m.measure}, got an "
                              f"empty slice")
        else:
            known = ", ".join((*cat["slices"], *cat["release"], *cat["daily"]))
            raise ConfigError(f"{at}.measure: expected one of {known}{did_you_mean(m.measure, known.split(', '))}, "
                              f"got {m.measure!r}")
        sd, relative = _parse_sd(m.sd, f"{at}.sd")
        pm = PlanMeasure(table, m.measure, sl, sd, relative, str(m.sd))
        twin = next((j for j, o in enumerate(out) if (o.measure, o.slice) == (pm.measure, pm.slice)), None)
        if twin is not None:
            raise ConfigError(f"{at}: expected each measure and slice once, got {pm.label} again "
                              f"(also measures[{twin}])")
        out.append(pm)
    return out


def _parse_sd(value, at: str) -> tuple[float, bool]:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ConfigError(f"{at}: expected a number > 0 (the measure's unit) or 'P%' of the model value, "
                          f"got {_show(value)}")
    if isinstance(value, str):
        match = _PERCENT.fullmatch(value)
        if not match:
            raise ConfigError(f"{at}: expected a number > 0 (the measure's unit) or 'P%' of the model value, "
                              f"got {value!r}")
        p = float(match.group(1))
        if not (math.isfinite(p) and p > 0):
            raise ConfigError(f"{at}: expected a percentage > 0, got {value!r}")
        return p / 100.0, True
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ConfigError(f"{at}: expected a finite number > 0 (the measure's unit) or 'P%', got {_show(value)}")
    return v, False


def _check_fixed(spec: PlanSpec, days: list[int]) -> dict[int, int]:
    total = 0
    for day, count in spec.fixed.items():
        if day not in days:
            raise ConfigError(f"fixed.{day}: expected a day among candidate_days ({', '.join(map(str, days))}), "
                              f"got day {day}")
        if count < 1:
            raise ConfigError(f"fixed.{day}: expected a number of disks >= 1, got {count}")
        total += count
    if total > spec.specimens:
        raise ConfigError(f"fixed: expected at most specimens = {spec.specimens} disks in total, got {total}")
    return {d: spec.fixed.get(d, 0) for d in days}


def _check_criterion(spec: PlanSpec, keys: list[str], theta: list[float]) -> tuple[str, str | None]:
    c = spec.criterion.strip()
    if c == "D":
        return "D", None
    if c == "A":
        zero = [k for k, v in zip(keys, theta) if v == 0]
        if zero:
            raise ConfigError(f"criterion: expected D or se:<key> when an estimated key is 0 (A scales each "
                              f"variance by the key's value squared), got A with {zero[0]} = 0")
        return "A", None
    if c.startswith("se:"):
        key = c[3:].strip()
        if key not in keys:
            raise ConfigError(f"criterion: expected se:<one of the estimated keys>{did_you_mean(key, keys)}, "
                              f"got {spec.criterion!r}")
        return "se", key
    raise ConfigError(f"criterion: expected D, A or se:<estimated key>, got {spec.criterion!r}")


def _run_config(spec: PlanSpec, merged: dict, cfg, days: list[int], measures: list[PlanMeasure]):
    """The config every model run starts from (module doc)."""
    n_old, n_new = cfg.protocol.growth.days, max(days)
    data = copy.deepcopy(cfg.model_dump(mode="json"))
    if n_new != n_old:
        _cut_per_day(data["protocol"], n_old, n_new)
    data["protocol"]["growth"]["days"] = n_new
    post = any(m.table != "daily" for m in measures)
    data["postgrowth"]["days"] = list(days) if post else []
    data["output"] = {**data.get("output", {}), "vtu": False, "figures": False}
    data["solver"]["threads"] = 1
    data["name"] = f"{spec.name}_model"[:100]
    try:
        return load_config_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"candidate_days: expected days the base config can run to (growth days = "
                          f"{n_new}), got a config problem: {exc.messages[0]}") from None


def _cut_per_day(node, n_old: int, n_new: int) -> None:
    """Per-day lists (days 0..N: N + 1 values; increments 0..N-1: N values) cut to the new N."""
    for k, v in list(node.items()):
        if isinstance(v, dict):
            _cut_per_day(v, n_old, n_new)
        elif isinstance(v, list) and len(v) == n_old + 1:
            node[k] = v[: n_new + 1]
        elif isinstance(v, list) and len(v) == n_old and n_old > 0:
            node[k] = v[:n_new]


# ------------------------------------------------------------------------------------- messages
_FIELDS = {"": PlanSpec, "measures": MeasureSpec}


def _dotted(loc: tuple) -> str:
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int) and not (i > 0 and loc[i - 1] == "fixed"):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out
