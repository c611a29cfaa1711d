"""Dotted config keys (``protocol.growth.trigger.kind``): values, the schema field, type and bounds.

The one place that knows how a dotted key maps onto the schema (:class:`cgfem.config.schema.Config`)
and onto a config's values, used by the loader's ``--set``, ``cgfem fit --param``, the study file's
``set``/``vary`` and the figures' reading of ``config.resolved.yaml``.

Values: ``get(obj, key, default)`` on a :class:`Config` (attributes) or a plain mapping (a
``model_dump`` or YAML), ``set_value(data, key, value)`` on a plain mapping (missing sections are
created; a mapping value is merged into an existing section), ``short_name(key)`` (its last two parts).
Schema: ``section(dotted)`` (the section model at a dotted path), ``schema_field(key)`` (the pydantic field
of a key holding a value, None for sections and unknown keys), ``leaf_keys()``,
``unknown_key(key)`` (None, or the one-line message with a did-you-mean), ``key_type(key)``,
``per_day_marker(key)`` and ``bounds(key)``.

>>> get({"a": {"b": 1}}, "a.b"), get({"a": {}}, "a.b", None)
(1, None)
>>> key_type("protocol.growth.days"), key_type("protocol.permeation.velocity_um_per_s")
('int', 'per_day')
>>> bounds("material.col.remodeling_percent_per_day")
Bounds(lower=0.0, upper=100.0, lower_open=False, upper_open=True)
>>> unknown_key("material.pg.alpha_MPa")
'material.pg.alpha_MPa: expected a config key (did you mean material.pg.alpha1_MPa?)'
"""

from __future__ import annotations

import difflib
import math
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Annotated, Any, Literal, NamedTuple, Union

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from cgfem.config.schema import Config, PerDay

__all__ = ["Bounds", "bounds", "did_you_mean", "get", "key_type", "leaf_keys", "per_day_marker", "schema_field",
           "section", "set_value", "short_name", "unknown_key"]

_MISSING = object()


# --------------------------------------------------------------------------- values
def get(obj: Any, key: str, default: Any = _MISSING) -> Any:
    """The value of dotted `key` in a Config (or section) or in a plain mapping.

    A missing key gives `default`, or KeyError naming the key when no default is given."""
    node = obj
    for part in key.split("."):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, BaseModel) and part in type(node).model_fields:
            node = getattr(node, part)
        elif default is _MISSING:
            raise KeyError(key)
        else:
            return default
    return node


def short_name(key: str) -> str:
    """The last two parts of a dotted key, for tables and logs (``stimulated.pg``)."""
    return ".".join(key.split(".")[-2:])


def set_value(data: dict, key: str, value: Any) -> None:
    """Set dotted `key` in a plain mapping: missing (or non-mapping) sections on the way become
    mappings; a mapping `value` is merged into an existing mapping at `key`."""
    *parents, leaf = key.split(".")
    node = data
    for part in parents:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    if isinstance(value, dict) and isinstance(node.get(leaf), dict):
        node[leaf] = _deep_merge(node[leaf], value)
    else:
        node[leaf] = value


def _deep_merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


# --------------------------------------------------------------------------- the schema
def _section_model(annotation: Any) -> type[BaseModel] | None:
    return annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None


def section(dotted: str, root: type[BaseModel] = Config) -> type[BaseModel] | None:
    """The section model at `dotted` ('' = the root), None if `dotted` is not a section."""
    model: type[BaseModel] | None = root
    for part in filter(None, dotted.split(".")):
        info = model.model_fields.get(part) if model is not None else None
        model = _section_model(info.annotation) if info is not None else None
        if model is None:
            return None
    return model


def schema_field(key: str, root: type[BaseModel] = Config) -> FieldInfo | None:
    """The pydantic field of a key that holds a value; None for a section or an unknown key."""
    model: type[BaseModel] | None = root
    info = None
    for part in key.split("."):
        if model is None or part not in model.model_fields:
            return None
        info = model.model_fields[part]
        model = _section_model(info.annotation)
    return None if model is not None else info


def leaf_keys(root: type[BaseModel] = Config, prefix: str = "") -> list[str]:
    """Every dotted key that holds a value, in schema order."""
    out = []
    for name, info in root.model_fields.items():
        sub = _section_model(info.annotation)
        out += leaf_keys(sub, f"{prefix}{name}.") if sub is not None else [f"{prefix}{name}"]
    return out


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """' (did you mean X?)' for the closest candidate, '' if none is close."""
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


def unknown_key(key: str, root: type[BaseModel] = Config) -> str | None:
    """None if `key` is a dotted path of the schema (a section or a key), else
    'key: expected a config key (did you mean ...?)'."""
    model: type[BaseModel] | None = root
    parts = key.split(".")
    for depth, part in enumerate(parts):
        fields = model.model_fields if model is not None else {}
        if part not in fields:
            prefix = ".".join(parts[:depth])
            candidates = [f"{prefix}.{name}" if prefix else name for name in fields]
            return f"{key}: expected a config key{did_you_mean(key, candidates)}"
        model = _section_model(fields[part].annotation)
    return None


# --------------------------------------------------------------------------- type and bounds
def _info(key_or_field: str | FieldInfo) -> FieldInfo:
    if isinstance(key_or_field, FieldInfo):
        return key_or_field
    info = schema_field(key_or_field)
    if info is None:
        raise KeyError(f"{key_or_field}: not a config key with a value")
    return info


def _parts(annotation: Any) -> tuple[list[Any], list[Any]]:
    """(the alternatives of `annotation` without Annotated and None, the metadata found on the way)."""
    if typing.get_origin(annotation) is Annotated:
        inner, *meta = typing.get_args(annotation)
        alts, more = _parts(inner)
        return alts, meta + more
    if typing.get_origin(annotation) in (Union, types.UnionType):
        alts, meta = [], []
        for arg in typing.get_args(annotation):
            if arg is not type(None):
                a, m = _parts(arg)
                alts, meta = alts + a, meta + m
        return alts, meta
    return [annotation], []


def per_day_marker(key_or_field: str | FieldInfo) -> PerDay | None:
    """The :class:`cgfem.config.schema.PerDay` marker of a per-day key (its bound and whether a list
    holds one value per day or per growth increment), None for other keys."""
    return next((m for m in _info(key_or_field).metadata if isinstance(m, PerDay)), None)


def key_type(key_or_field: str | FieldInfo) -> str:
    """What a key holds: 'float' (a real number, possibly null), 'int', 'bool', 'str', 'literal'
    (one of fixed words), 'per_day' (a number or a list of per-day or per-increment numbers), 'list'
    or 'other'."""
    info = _info(key_or_field)
    if any(isinstance(m, PerDay) for m in info.metadata):
        return "per_day"
    alts, _ = _parts(info.annotation)
    if float in alts:
        return "float"
    if bool in alts:
        return "bool"
    if int in alts:
        return "int"
    if str in alts:
        return "str"
    if any(typing.get_origin(a) is Literal for a in alts):
        return "literal"
    if any(typing.get_origin(a) in (tuple, list) for a in alts):
        return "list"
    return "other"


class Bounds(NamedTuple):
    """The allowed range of a key's number(s): lower/upper (-inf/inf where unbounded); an open end
    excludes its value (gt/lt), a closed one includes it (ge/le)."""

    lower: float
    upper: float
    lower_open: bool
    upper_open: bool

    def contains(self, value: float) -> bool:
        above = value > self.lower if self.lower_open else value >= self.lower
        below = value < self.upper if self.upper_open else value <= self.upper
        return above and below


def _constraints(info: FieldInfo) -> list[Any]:
    """Every constraint object of the field: its own metadata and that of the numbers inside it
    (``Annotated[float, Field(ge=0)] | None``, the items of a list key)."""
    alts, meta = _parts(info.annotation)
    for alt in alts:
        if typing.get_origin(alt) in (tuple, list):
            for item in typing.get_args(alt):
                meta += _parts(item)[1]
    out = []
    for m in list(info.metadata) + meta:
        out += list(m.metadata) if isinstance(m, FieldInfo) else [m]
    return out


def bounds(key_or_field: str | FieldInfo) -> Bounds:
    """The schema bounds of a key (ge/gt/le/lt of its field or of the numbers inside it; the bound of
    a per-day key applies to each day's number)."""
    lo, hi, lo_open, hi_open = -math.inf, math.inf, False, False
    for m in _constraints(_info(key_or_field)):
        if isinstance(m, PerDay):
            lo, lo_open = float(m.limit), m.bound == ">"
            continue
        for attr, is_lower, is_open in (("gt", True, True), ("ge", True, False), ("lt", False, True),
                                        ("le", False, False)):
            v = getattr(m, attr, None)
            if v is None:
                continue
            if is_lower:
                lo, lo_open = float(v), is_open
            else:
                hi, hi_open = float(v), is_open
    return Bounds(lo, hi, lo_open, hi_open)
