"""The configuration key table (Markdown), generated from the pydantic schema.

Pure: ``schema_table()`` returns the text and writes nothing. ``cgfem schema --markdown`` prints it;
``make docs`` (``python -m cgfem.docgen``) writes it into docs/reference-config.md, and a test fails
when that page and the schema drift apart. The walk is generic (every field of every nested section,
in schema order), so new keys appear without changes here; the notes below only add what the field
constraints cannot say (cross-key rules, defaults that depend on another key).
"""

from __future__ import annotations

import types
import typing
from typing import Any, Literal

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from cgfem.config.schema import Config, PerDay

__all__ = ["schema_rows", "schema_table"]

#: defaults that depend on another key (the field default is None)
DEFAULT_NOTES = {
    "protocol.growth.trigger.threshold_um_per_s": "0.25 if kind is permeation_velocity",
    "protocol.growth.trigger.threshold_MPa": "0.07 if kind is tresca",
}
#: rules the field constraints do not carry (checked by validators)
ALLOWED_NOTES = {
    "name": "safe folder name",
    "protocol.growth.trigger.threshold_um_per_s": "only with kind permeation_velocity",
    "protocol.growth.trigger.threshold_MPa": "only with kind tresca",
    "postgrowth.days": "each in 0..protocol.growth.days, distinct",
    "postgrowth.cc_strains": "strictly increasing",
    "protocol.precompression.height_mm": "<= specimen.height_mm",
    "protocol.growth.decay_days": "required with and only with rate_law time_decay",
    "solver.stepping.min_fraction": "<= initial_fraction",
}

_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if v is None:
        return "null"
    return str(v)


def _unwrap(annotation):
    """(base annotation, metadata list) of Annotated[...]."""
    meta = []
    while typing.get_origin(annotation) is typing.Annotated:
        args = typing.get_args(annotation)
        annotation, meta = args[0], meta + list(args[1:])
    return annotation, meta


def _bounds(meta) -> list[str]:
    out = []
    for m in meta:
        for attr, sym in _BOUNDS:
            value = getattr(m, attr, None)
            if value is not None:
                out.append(f"{sym} {_fmt(value)}")
        metadata = getattr(m, "metadata", None)       # a FieldInfo inside Annotated
        if metadata:
            out += _bounds(metadata)
        min_length = getattr(m, "min_length", None)
        if isinstance(min_length, int):
            out.append(f"len >= {min_length}")
    return list(dict.fromkeys(out))


def _type_and_item_bounds(annotation) -> tuple[str, list[str]]:
    annotation, meta = _unwrap(annotation)
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return " \\| ".join(f"`{a}`" for a in typing.get_args(annotation)), []
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        inner, item = _type_and_item_bounds(args[0]) if len(args) == 1 else ("value", [])
        return f"{inner} or null", item + _bounds(_unwrap(args[0])[1]) if len(args) == 1 else []
    if origin in (tuple, list):
        args = [a for a in typing.get_args(annotation) if a is not Ellipsis]
        inner, _ = _type_and_item_bounds(args[0]) if args else ("value", [])
        each = _bounds(_unwrap(args[0])[1]) if args else []
        return f"list[{inner}]", [f"each {', '.join(each)}"] if each else []
    if isinstance(annotation, type):
        return annotation.__name__, _bounds(meta)
    return str(annotation), _bounds(meta)


def _escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def schema_rows(model: type[BaseModel] = Config, prefix: str = "", default_obj: Any = None) -> list[list[str]]:
    """[key, type, default, allowed, meaning] for every leaf key of `model`, in schema order."""
    rows = []
    for name, field in model.model_fields.items():
        key = f"{prefix}{name}"
        annotation = field.annotation
        if default_obj is not None and hasattr(default_obj, name):
            default = getattr(default_obj, name)
        else:
            default = field.default
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            sub_default = default if isinstance(default, BaseModel) else None
            rows += schema_rows(annotation, key + ".", sub_default)
            continue
        per_day = next((m for m in field.metadata if isinstance(m, PerDay)), None)
        if per_day is not None:       # a number, or a list of numbers per day (0..N) or per increment
            type_text = "float or list[float]"
            n = "protocol.growth.days + 1 values (days 0..N)" if per_day.per == "day" else \
                "protocol.growth.days values (one per increment)"
            item_bounds = [f"{per_day.bound} {_fmt(per_day.limit)} (each)", f"or a list of {n}"]
        else:
            type_text, item_bounds = _type_and_item_bounds(annotation)
        allowed = list(dict.fromkeys(_bounds(field.metadata) + item_bounds))
        if key in ALLOWED_NOTES:
            allowed.append(ALLOWED_NOTES[key])
        if key in DEFAULT_NOTES:
            default_text = DEFAULT_NOTES[key]
        elif default is PydanticUndefined:
            default_text = "required"
        elif isinstance(default, str):
            default_text = f"`{default}`" if default else '`""`'
        else:
            default_text = _fmt(default)
        rows.append([f"`{key}`", type_text, default_text, _escape(", ".join(allowed)),
                     _escape(field.description or "")])
    return rows


def schema_table() -> str:
    """The markdown table (header + one row per key), newline-terminated."""
    lines = ["| key | type | default | allowed | meaning (unit), paper source |",
             "| --- | --- | --- | --- | --- |"]
    lines += ["| " + " | ".join(row) + " |" for row in schema_rows()]
    return "\n".join(lines) + "\n"

