"""YAML file -> ``--set`` overrides -> validated :class:`Config`; resolved YAML dump and its hash.

Public: ``load_config(path, overrides=())``, ``load_config_dict(data, overrides=())``,
``dump_config(cfg)``, ``config_hash(cfg)``, ``parse_overrides(overrides)``.
Every problem becomes one line ``dotted.key: expected <what>, got <value>`` in a
:class:`cgfem.errors.ConfigError` (a missing file is an :class:`cgfem.errors.InputError`).

YAML is read with a safe loader that also accepts exponent floats without a dot (``1e-4``,
YAML 1.2) and rejects duplicate keys.
"""

from __future__ import annotations

import copy
import hashlib
import json
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from cgfem.config.keys import did_you_mean, section, set_value, unknown_key
from cgfem.config.schema import Config
from cgfem.errors import ConfigError, InputError

__all__ = ["config_hash", "dump_config", "load_config", "load_config_dict", "parse_overrides"]


# --------------------------------------------------------------------------- YAML flavour
class _Loader(yaml.SafeLoader):
    """SafeLoader + YAML 1.2 exponent floats (``1e-4``) + an error on duplicate keys."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*(\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))


class _Dumper(yaml.SafeDumper):
    """Block mappings, flow-style lists (``cc_strains: [0.15, 0.3, 0.45]``)."""


_Dumper.add_representer(list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))


def _yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"invalid YAML{where}: {problem}"


# --------------------------------------------------------------------------- public API
def load_config(path: str | Path, overrides: Iterable[str] = ()) -> Config:
    """Read a YAML config file, apply ``KEY=VALUE`` overrides, validate."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such config file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, expected a YAML config file") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506  (_Loader is a SafeLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: {_yaml_problem(exc)}") from None
    if data is None:
        raise ConfigError(f"{path}: expected a mapping of config keys, got an empty file")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of config keys at the top level, got {_show(data)}")
    return load_config_dict(data, overrides)


def read_yaml_mapping(path: str | Path, what: str, keys_hint: str) -> dict:
    """The top-level mapping of a study or plan file (`what`: "study", "plan"); ConfigError with one
    line naming the file otherwise (`keys_hint`: the keys the message lists, e.g. "name, base, ...")."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: expected a {what} file, got no such file") from None
    except (IsADirectoryError, UnicodeDecodeError):
        raise ConfigError(f"{path}: expected a UTF-8 YAML {what} file, got a folder or binary file") from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506  (a SafeLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: {_yaml_problem(exc)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of {what} keys ({keys_hint}), got {_show(data)}")
    return data


#: a study's or plan's name: it names its results folder
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,79}")


def validate_spec(model, data: dict, what: str, fields: dict, dotted=None):
    """Validate the mapping of a study or plan file (`what`: "study", "plan") against its pydantic
    `model`; a ConfigError with one line per problem otherwise, naming the dotted key (`fields`:
    the model of each section, "" the top level, for the allowed keys of an unknown one; `dotted`
    renders a location, `_dotted` by default). The name must be a safe folder name."""
    dotted = dotted or _dotted
    try:
        spec = model.model_validate(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            key = dotted(tuple(p for p in err["loc"] if p != "[key]")).replace("set_", "set")
            if err["type"] == "extra_forbidden":
                parent = key.rsplit(".", 1)[0] if "." in key else ""
                section_model = fields.get(parent.split("[")[0], fields[""])
                allowed = [f.alias or n for n, f in section_model.model_fields.items()]
                leaf = key.rsplit(".", 1)[-1]
                lines.append(f"{key}: expected one of {', '.join(allowed)}{did_you_mean(leaf, allowed)}, "
                             f"got an unknown key")
            else:
                lines.append(f"{key or what}: {_describe(err, key)}")
        raise ConfigError(lines) from None
    if not SAFE_NAME.fullmatch(spec.name):
        raise ConfigError(f"name: expected a safe folder name (1-80 letters, digits, '.', '_' or '-'), "
                          f"got {spec.name!r}")
    return spec


def load_config_dict(data: Mapping[str, Any], overrides: Iterable[str] = ()) -> Config:
    """Validate a plain mapping (as read from YAML) after applying ``KEY=VALUE`` overrides."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"config: expected a mapping of config keys, got {_show(data)}")
    merged = copy.deepcopy(dict(data))
    for key, value in parse_overrides(overrides):
        set_value(merged, key, value)
    try:
        return Config.model_validate(merged)
    except ValidationError as exc:
        raise ConfigError(_messages(exc)) from None


def parse_overrides(overrides: Iterable[str]) -> list[tuple[str, Any]]:
    """``["a.b=0.35", "c=[1, 2]"]`` -> ``[("a.b", 0.35), ("c", [1, 2])]``; keys checked against the schema."""
    parsed, problems = [], []
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            problems.append(f"--set {item}: expected KEY=VALUE (e.g. protocol.growth.days=6), got {item!r}")
            continue
        unknown = unknown_key(key)
        if unknown:
            problems.append(f"{unknown}, got --set {item}")
            continue
        try:
            parsed.append((key, yaml.load(raw, Loader=_Loader)))  # noqa: S506
        except yaml.YAMLError as exc:
            problems.append(f"{key}: expected a YAML value in --set {item}, got {_yaml_problem(exc)}")
    if problems:
        raise ConfigError(problems)
    return parsed


def dump_config(cfg: Config) -> str:
    """The resolved config as YAML: every default filled in, keys in schema order."""
    data = cfg.model_dump(mode="json", exclude_none=True)
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100)


def config_hash(cfg: Config) -> str:
    """sha256 (hex) of :func:`dump_config`; equal to the hash of ``config.resolved.yaml``."""
    return hashlib.sha256(dump_config(cfg).encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------- pydantic -> one line
_EXPECTED = {
    "float_type": "a number", "float_parsing": "a number", "finite_number": "a finite number",
    "int_type": "an integer", "int_parsing": "an integer", "int_from_float": "an integer",
    "bool_type": "true or false", "bool_parsing": "true or false", "string_type": "a string",
    "list_type": "a list", "tuple_type": "a list", "dict_type": "a mapping", "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "greater_than": "a number > {gt}", "greater_than_equal": "a number >= {ge}",
    "less_than": "a number < {lt}", "less_than_equal": "a number <= {le}",
    "literal_error": "one of {expected}", "too_short": "at least {min_length} item(s)",
    "too_long": "at most {max_length} item(s)",
}


def _messages(exc: ValidationError) -> list[str]:
    lines = []
    for err in exc.errors():
        key = _dotted(err["loc"])
        if err["type"] == "cgfem_cross":
            for sub, msg in err["ctx"]["problems"]:
                # a sub key "[t]" names entry t of a list key
                full = (key + sub if sub.startswith("[") else ".".join(p for p in (key, sub) if p)) or "config"
                lines.append(f"{full}: {msg}")
        else:
            lines.append(f"{key or 'config'}: {_describe(err, key)}")
    return lines


def _describe(err: dict, key: str) -> str:
    kind, ctx = err["type"], err.get("ctx", {})
    if kind == "cgfem":
        return err["msg"]
    if kind == "extra_forbidden":
        parent, _, leaf = key.rpartition(".")
        parent_model = section(parent)
        allowed = list(parent_model.model_fields) if parent_model else []
        return f"expected one of {', '.join(allowed)}{did_you_mean(leaf, allowed)}, got an unknown key"
    if kind == "missing":
        return "expected a value (this key is required), got nothing"
    what = _EXPECTED.get(kind)
    what = what.format(**{k: _fmt(v) for k, v in ctx.items()}) if what else f"a valid value ({err['msg']})"
    return f"expected {what}, got {_show(err['input'])}"


def _dotted(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _show(value: Any, limit: int = 60) -> str:
    """A short YAML-like rendering of a user value for messages."""
    if isinstance(value, float) and value != value or value in (float("inf"), float("-inf")):
        text = {"inf": ".inf", "-inf": "-.inf"}.get(str(value), ".nan")   # as YAML writes them
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, dict):
        text = "a mapping " + json.dumps(value, default=str)
    else:
        try:
            text = json.dumps(value, default=str)
        except (TypeError, ValueError):
            text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
