"""Config schema and loader: shipped configs, paper defaults, overrides, round trip, one-line errors."""

import json
from pathlib import Path

import pydantic
import pytest
import yaml

from cgfem.config import Config, config_hash, dump_config, load_config, load_config_dict, parse_overrides
from cgfem.errors import ConfigError, InputError

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SHIPPED = sorted(p for p in CONFIGS.glob("*.yaml") if not p.name.startswith(("study_", "plan_")))  # study, plan files: tests/test_study_spec.py, tests/test_plan.py
MINIMAL = {"name": "t"}


def nested(dotted: str, value) -> dict:
    """nested("a.b.c", 1) -> {"name": "t", "a": {"b": {"c": 1}}}"""
    *parents, leaf = dotted.split(".")
    out = node = {}
    for part in parents:
        node = node.setdefault(part, {})
    node[leaf] = value
    return {**MINIMAL, **out}


def single_error(excinfo) -> str:
    messages = excinfo.value.messages
    assert len(messages) == 1, messages
    assert "pydantic" not in messages[0] and "http" not in messages[0]
    return messages[0]


# --------------------------------------------------------------------------- shipped configs, defaults
def test_the_four_configs_are_shipped():
    assert {p.name for p in SHIPPED} >= {"paper_permeation.yaml", "paper_shear.yaml", "paper_day0.yaml",
                                         "smoke.yaml"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_config_validates_and_is_named_after_its_file(path):
    cfg = load_config(path)
    assert isinstance(cfg, Config)
    assert cfg.name == path.stem


def test_paper_configs_carry_table1_and_sec25_values():
    perm = load_config(CONFIGS / "paper_permeation.yaml")
    shear = load_config(CONFIGS / "paper_shear.yaml")
    day0 = load_config(CONFIGS / "paper_day0.yaml")
    trig = perm.protocol.growth.trigger
    assert (trig.kind, trig.threshold_um_per_s, trig.threshold_MPa, trig.velocity) == (
        "permeation_velocity", 0.25, None, "darcy")
    assert perm.protocol.growth.rates_percent_per_day.stimulated.model_dump() == {"pg": 4.02, "col": 0.53}
    trig = shear.protocol.growth.trigger
    assert (trig.kind, trig.threshold_MPa, trig.threshold_um_per_s, trig.tresca) == ("tresca", 0.07, None, "difference")
    assert shear.protocol.growth.rates_percent_per_day.stimulated.model_dump() == {"pg": 3.35, "col": 0.59}
    for cfg in (perm, shear):
        assert cfg.postgrowth.days == (6, 12) and cfg.protocol.growth.days == 12
        assert cfg.protocol.growth.rates_percent_per_day.unstimulated.model_dump() == {"pg": 2.68, "col": 0.43}
        assert cfg.protocol.permeation.mode == "steady"
    assert (day0.protocol.growth.days, day0.postgrowth.days, day0.protocol.growth.trigger.kind) == (0, (0,), "none")


def test_smoke_config_is_coarse_and_short():
    cfg = load_config(CONFIGS / "smoke.yaml")
    assert (cfg.mesh.n_thickness, cfg.mesh.n_radial, cfg.protocol.growth.days) == (6, 6, 2)
    assert cfg.postgrowth.days == (2,)
    assert cfg.protocol.permeation.mode == "steady"
    assert (cfg.output.vtu, cfg.output.figures) == (True, False)


def test_defaults_are_the_paper_values():
    cfg = load_config_dict(MINIMAL)
    comp = cfg.specimen.composition
    assert [(getattr(comp, n).volume_fraction, getattr(comp, n).true_density_mg_per_mm3)
            for n in ("water", "col", "gag", "other")] == [
        (0.886, 1.000), (0.064, 1.439), (0.014, 1.852), (0.036, 1.351)]  # Table 2
    assert (cfg.specimen.diameter_mm, cfg.specimen.height_mm) == (3.2, 0.29)
    assert (cfg.mesh.kind, cfg.mesh.n_thickness, cfg.mesh.n_radial) == ("quarter_disk", 12, 26)
    assert cfg.material.pg.model_dump() == {"alpha1_MPa": 0.046, "alpha2": 2.02}  # Table 3
    assert cfg.material.col.model_dump() == {
        "mu_MPa": 0.11, "gamma1_MPa": 0.53, "gamma2_MPa": 0.53, "gamma3_MPa": 0.27, "delta_MPa": 0.53,
        "phi12_deg": 45.0, "phi13_deg": 35.0, "phi23_deg": 35.0,
        "remodeling_percent_per_day": 0.0}     # no remodeling in the paper (Discussion)
    assert cfg.material.permeability.model_dump() == {"law": "exponential", "k0_m2_per_Pa_s": 2.46e-15, "M": 8.88}
    assert cfg.protocol.precompression.height_mm == 0.25
    perm = cfg.protocol.permeation
    assert (perm.velocity_um_per_s, perm.ramp_s, perm.mode, perm.flux_area) == (0.5, 500.0, "steady", "current")
    assert (perm.steady_rtol, perm.hold_max_s, perm.dt_initial_s) == (1e-4, 20000.0, 10.0)
    growth = cfg.protocol.growth
    assert (growth.days, growth.dt_days, growth.increment, growth.trigger.kind) == (12, 1.0, "taylor", "none")
    assert (growth.rate_law, growth.feedback_exponent) == ("constant", 1.0)
    assert growth.trigger.threshold is None
    assert growth.rates_percent_per_day.stimulated.model_dump() == {"pg": 4.02, "col": 0.53}
    assert (cfg.postgrowth.days, cfg.postgrowth.cc_strains, cfg.postgrowth.n_slices) == ((), (0.15, 0.30, 0.45), 3)
    assert (cfg.output.vtu, cfg.output.figures) == (True, True)
    s = cfg.solver
    assert (s.linear, s.threads, s.newton.max_iter, s.newton.rtol, s.newton.atol) == ("auto", 2, 25, 1e-8, 1e-12)
    assert (s.stepping.cutback, s.stepping.grow, s.stepping.easy_iterations, s.stepping.min_fraction,
            s.stepping.initial_fraction) == (0.5, 1.5, 5, 1e-4, 0.1)


INTERFACE_KEYS = """
name specimen.diameter_mm specimen.height_mm mesh.kind mesh.n_thickness mesh.n_radial
material.pg.alpha1_MPa material.pg.alpha2 material.col.mu_MPa material.col.gamma1_MPa material.col.gamma2_MPa
material.col.gamma3_MPa material.col.delta_MPa material.col.phi12_deg material.col.phi13_deg material.col.phi23_deg
material.permeability.law material.permeability.k0_m2_per_Pa_s material.permeability.M
protocol.precompression.height_mm protocol.permeation.velocity_um_per_s protocol.permeation.ramp_s
protocol.permeation.mode protocol.growth.days protocol.growth.dt_days protocol.growth.increment
protocol.growth.trigger.kind protocol.growth.trigger.threshold_um_per_s protocol.growth.trigger.threshold_MPa
protocol.growth.trigger.tresca postgrowth.days postgrowth.cc_strains postgrowth.n_slices output.vtu output.figures
""".split() + [f"specimen.composition.{c}.{k}" for c in ("water", "col", "gag", "other")
               for k in ("volume_fraction", "true_density_mg_per_mm3")] + [
    f"protocol.growth.rates_percent_per_day.{s}.{c}" for s in ("unstimulated", "stimulated") for c in ("pg", "col")]


@pytest.mark.parametrize("key", INTERFACE_KEYS)
def test_every_interface_key_is_an_attribute_path(key):
    node = load_config_dict(MINIMAL)
    for part in key.split("."):
        assert part in type(node).model_fields, key
        node = getattr(node, part)


def test_config_is_frozen_and_hashable():
    cfg = load_config_dict(MINIMAL)
    with pytest.raises(pydantic.ValidationError):
        cfg.mesh.n_radial = 3
    assert hash(cfg) == hash(load_config_dict(MINIMAL))


def test_json_schema_lists_sections_with_descriptions():
    schema = Config.model_json_schema()
    assert list(schema["properties"])[:3] == ["name", "description", "specimen"]
    assert "Eq. (A2)" in schema["$defs"]["PG"]["properties"]["alpha1_MPa"]["description"]
    assert schema["required"] == ["name"]


# --------------------------------------------------------------------------- overrides, round trip
def test_override_of_a_scalar():
    cfg = load_config(CONFIGS / "paper_shear.yaml", ["protocol.permeation.velocity_um_per_s=0.35"])
    assert cfg.protocol.permeation.velocity_um_per_s == 0.35
    assert cfg.protocol.growth.trigger.kind == "tresca"  # the rest of the file is kept


def test_override_of_lists_and_words():
    cfg = load_config(CONFIGS / "paper_day0.yaml", ["postgrowth.cc_strains=[0.1, 0.2]",
                                                    "protocol.growth.trigger.kind=tresca",
                                                    "protocol.growth.days=3", "postgrowth.days=[3, 1]"])
    assert cfg.postgrowth.cc_strains == (0.1, 0.2)
    assert cfg.protocol.growth.trigger.threshold_MPa == 0.07  # the default threshold of the new kind
    assert cfg.postgrowth.days == (1, 3)  # sorted


def test_override_switching_trigger_kind_drops_the_old_threshold_with_null():
    path = CONFIGS / "paper_permeation.yaml"
    with pytest.raises(ConfigError) as excinfo:
        load_config(path, ["protocol.growth.trigger.kind=tresca"])
    assert single_error(excinfo).startswith("protocol.growth.trigger.threshold_um_per_s: expected no ")
    cfg = load_config(path, ["protocol.growth.trigger.kind=tresca", "protocol.growth.trigger.threshold_um_per_s=null"])
    assert (cfg.protocol.growth.trigger.threshold_MPa, cfg.protocol.growth.trigger.threshold_um_per_s) == (0.07, None)


def test_override_completes_a_section_from_the_paper_table():
    cfg = load_config_dict(MINIMAL, ["protocol.growth.rates_percent_per_day.stimulated.pg=3.35",
                                     "specimen.composition.water.volume_fraction=0.885",
                                     "specimen.composition.other.volume_fraction=0.037"])
    assert cfg.protocol.growth.rates_percent_per_day.stimulated.model_dump() == {"pg": 3.35, "col": 0.53}
    assert cfg.specimen.composition.water.true_density_mg_per_mm3 == 1.0


def test_override_mapping_merges_into_the_section():
    cfg = load_config(CONFIGS / "smoke.yaml", ["mesh={n_radial: 8}"])
    assert (cfg.mesh.n_thickness, cfg.mesh.n_radial) == (6, 8)


def test_override_value_may_contain_equals_sign():
    assert parse_overrides(["description=a=b"]) == [("description", "a=b")]


def test_exponent_floats_without_dot_are_numbers(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("name: t\nsolver:\n  newton: {atol: 1e-10, rtol: 1E-6}\n")
    cfg = load_config(path, ["material.permeability.k0_m2_per_Pa_s=3e-15"])
    assert (cfg.solver.newton.atol, cfg.solver.newton.rtol) == (1e-10, 1e-6)
    assert cfg.material.permeability.k0_m2_per_Pa_s == 3e-15


def test_loader_does_not_modify_its_input():
    data = {"name": "t", "mesh": {"n_radial": 8}}
    load_config_dict(data, ["mesh.n_radial=9"])
    assert data == {"name": "t", "mesh": {"n_radial": 8}}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_round_trip_dump_load_gives_same_config_and_hash(path, tmp_path):
    cfg = load_config(path)
    text = dump_config(cfg)
    again = load_config_dict(yaml.safe_load(text))  # plain PyYAML reads the dump
    assert again == cfg
    assert config_hash(again) == config_hash(cfg)
    (tmp_path / "r.yaml").write_text(text)
    assert load_config(tmp_path / "r.yaml") == cfg


def test_dump_fills_defaults_in_schema_order():
    data = yaml.safe_load(dump_config(load_config_dict(MINIMAL)))
    assert list(data) == ["name", "description", "specimen", "mesh", "material", "protocol", "postgrowth",
                          "output", "solver"]
    assert list(data["material"]["col"])[:2] == ["mu_MPa", "gamma1_MPa"]
    assert data["solver"]["newton"]["atol"] == 1e-12
    assert "threshold_MPa" not in data["protocol"]["growth"]["trigger"]  # kind none: no threshold


def test_hash_changes_with_any_value():
    base = load_config_dict(MINIMAL)
    assert len(config_hash(base)) == 64
    assert config_hash(base) != config_hash(load_config_dict(MINIMAL, ["solver.threads=3"]))


# --------------------------------------------------------------------------- bad input: one line naming the key
BAD = {
    "unknown key": (nested("mesh.n_radail", 26), "mesh.n_radail: ", "did you mean n_radial?"),
    "unknown section": ({**MINIMAL, "materials": {}}, "materials: ", "did you mean material?"),
    "wrong type": (nested("mesh.n_thickness", "twelve"), "mesh.n_thickness: ", "expected an integer, got 'twelve'"),
    "float for int": (nested("mesh.n_thickness", 12.5), "mesh.n_thickness: ", "expected an integer, got 12.5"),
    "bool for number": (nested("material.pg.alpha2", True), "material.pg.alpha2: ", "expected a number, got true"),
    "negative modulus": (nested("material.col.mu_MPa", -0.11), "material.col.mu_MPa: ",
                         "expected a number > 0, got -0.11"),
    "fractions sum": (nested("specimen.composition.water.volume_fraction", 0.9), "specimen.composition: ",
                      "to sum to 1 within 1e-06, got 1.014"),
    "fraction above 1": (nested("specimen.composition.gag.volume_fraction", 1.5),
                         "specimen.composition.gag.volume_fraction: ", "expected a number <= 1, got 1.5"),
    "threshold unit for tresca": (nested("protocol.growth.trigger", {"kind": "tresca", "threshold_um_per_s": 0.25}),
                                  "protocol.growth.trigger.threshold_um_per_s: ", "it uses threshold_MPa"),
    "threshold unit for velocity": (nested("protocol.growth.trigger", {"kind": "permeation_velocity",
                                                                      "threshold_MPa": 0.07}),
                                    "protocol.growth.trigger.threshold_MPa: ", "it uses threshold_um_per_s"),
    "threshold for none": (nested("protocol.growth.trigger", {"threshold_MPa": 0.07}),
                           "protocol.growth.trigger.threshold_MPa: ", "with kind 'none' (it has no threshold"),
    "angle out of range": (nested("material.col.phi13_deg", 95), "material.col.phi13_deg: ",
                           "expected a number <= 90, got 95"),
    "cc strains not increasing": (nested("postgrowth.cc_strains", [0.15, 0.45, 0.30]), "postgrowth.cc_strains: ",
                                  "expected strictly increasing strains, got [0.15, 0.45, 0.3]"),
    "cc strain too large": (nested("postgrowth.cc_strains", [0.15, 0.9]), "postgrowth.cc_strains[1]: ",
                            "expected a number < 0.8, got 0.9"),
    "postgrowth day late": ({**MINIMAL, "protocol": {"growth": {"days": 6}}, "postgrowth": {"days": [6, 12]}},
                            "postgrowth.days: ", "expected days in 0..protocol.growth.days = 6, got 12"),
    "duplicate postgrowth day": (nested("postgrowth.days", [6, 6]), "postgrowth.days: ", "expected distinct days"),
    "precompression taller": (nested("protocol.precompression.height_mm", 0.3), "protocol.precompression.height_mm: ",
                              "expected at most specimen.height_mm = 0.29, got 0.3"),
    "slices do not divide layers": (nested("mesh.n_thickness", 10), "mesh.n_thickness: ",
                                    "expected a multiple of postgrowth.n_slices = 3, got 10"),
    "bad law name": (nested("material.permeability.law", "holmes-mow"), "material.permeability.law: ",
                     "expected one of 'exponential' or 'holmes_mow', got 'holmes-mow'"),
    "bad mode": (nested("protocol.permeation.mode", "ramp"), "protocol.permeation.mode: ", "'steady' or 'transient'"),
    "section not a mapping": (nested("mesh", 12), "mesh: ", "expected a mapping, got 12"),
    "missing name": ({"mesh": {}}, "name: ", "this key is required"),
    "unsafe name": ({"name": "../elsewhere"}, "name: ", "expected a safe folder name"),
    "rate below -100%": (nested("protocol.growth.rates_percent_per_day.unstimulated.col", -100),
                         "protocol.growth.rates_percent_per_day.unstimulated.col: ", "expected a number > -100"),
    "taylor increment not positive": ({**MINIMAL, "protocol": {"growth": {"dt_days": 2, "rates_percent_per_day": {
        "stimulated": {"pg": -60}}}}}, "protocol.growth.rates_percent_per_day.stimulated.pg: ",
        "expected 1 + rate/100 * dt_days > 0"),
    "min step above initial": (nested("solver.stepping.min_fraction", 0.5), "solver.stepping.min_fraction: ",
                               "expected at most initial_fraction = 0.1, got 0.5"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_input_gives_one_line_naming_the_key(case):
    data, prefix, fragment = BAD[case]
    with pytest.raises(ConfigError) as excinfo:
        load_config_dict(data)
    line = single_error(excinfo)
    assert line.startswith(prefix), line
    assert fragment in line, line


def test_several_problems_give_one_line_each():
    data = {"name": "t", "mesh": {"n_radial": 1, "n_thikness": 12}, "material": {"pg": {"alpha1_MPa": 0}}}
    with pytest.raises(ConfigError) as excinfo:
        load_config_dict(data)
    keys = sorted(m.split(":")[0] for m in excinfo.value.messages)
    assert keys == ["material.pg.alpha1_MPa", "mesh.n_radial", "mesh.n_thikness"]


def test_unknown_set_key_is_named():
    with pytest.raises(ConfigError) as excinfo:
        load_config_dict(MINIMAL, ["protocol.permeation.velocity=0.35"])
    assert single_error(excinfo) == ("protocol.permeation.velocity: expected a config key (did you mean "
                                     "protocol.permeation.velocity_um_per_s?), got --set "
                                     "protocol.permeation.velocity=0.35")


def test_set_below_a_scalar_key_is_unknown():
    with pytest.raises(ConfigError) as excinfo:
        load_config_dict(MINIMAL, ["mesh.n_radial.x=1"])
    assert single_error(excinfo).startswith("mesh.n_radial.x: expected a config key")


def test_malformed_set_without_equals():
    with pytest.raises(ConfigError) as excinfo:
        load_config_dict(MINIMAL, ["protocol.growth.days"])
    assert single_error(excinfo) == ("--set protocol.growth.days: expected KEY=VALUE (e.g. protocol.growth.days=6), "
                                     "got 'protocol.growth.days'")


def test_set_value_with_yaml_error():
    with pytest.raises(ConfigError) as excinfo:
        load_config_dict(MINIMAL, ["postgrowth.days=[1, 2"])
    assert single_error(excinfo).startswith("postgrowth.days: expected a YAML value in --set postgrowth.days=[1, 2")


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: t\nmesh:\n  n_radial: 6\n   n_thickness: 6\n")
    with pytest.raises(ConfigError) as excinfo:
        load_config(path)
    line = single_error(excinfo)
    assert line.startswith(f"{path}: invalid YAML at line 4, column "), line


def test_duplicate_yaml_key_is_an_error(tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text("name: t\nmesh: {n_radial: 6}\nmesh: {n_thickness: 6}\n")
    with pytest.raises(ConfigError) as excinfo:
        load_config(path)
    assert "duplicate key 'mesh'" in single_error(excinfo)


def test_empty_file(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("# only a comment\n")
    with pytest.raises(ConfigError) as excinfo:
        load_config(path)
    assert single_error(excinfo) == f"{path}: expected a mapping of config keys, got an empty file"


def test_top_level_list(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- name: t\n")
    with pytest.raises(ConfigError) as excinfo:
        load_config(path)
    assert single_error(excinfo).startswith(f"{path}: expected a mapping of config keys at the top level, got [")


def test_missing_file_is_input_error(tmp_path):
    with pytest.raises(InputError, match="no such config file"):
        load_config(tmp_path / "nope.yaml")


# --------------------------------------------------------------------------- dotted keys (cgfem.config.keys)
def test_dotted_get_on_a_config_and_on_a_mapping():
    from cgfem.config import keys

    cfg = load_config_dict({"name": "k", "protocol": {"growth": {"trigger": {"kind": "tresca"}}}})
    data = cfg.model_dump()
    plain = lambda v: list(v) if isinstance(v, tuple) else v      # noqa: E731
    for key in keys.leaf_keys():
        assert plain(keys.get(cfg, key)) == plain(keys.get(data, key)), key
    assert keys.get(cfg, "protocol.growth.trigger.threshold_MPa") == 0.07
    assert keys.get(cfg, "protocol.growth.trigger") is cfg.protocol.growth.trigger
    assert keys.get(data, "material.pg.alpha9", "dflt") == "dflt" and keys.get(None, "a.b", None) is None
    assert keys.get(data, "name.x", None) is None            # below a leaf: missing, not an error
    with pytest.raises(KeyError, match="material.pg.alpha9"):
        keys.get(cfg, "material.pg.alpha9")


def test_dotted_set_creates_sections_and_merges_mappings():
    from cgfem.config.keys import set_value

    data = {"mesh": {"n_radial": 4}, "name": "x"}
    set_value(data, "protocol.growth.days", 3)                # new sections
    set_value(data, "mesh", {"n_thickness": 6})              # merged into the section
    set_value(data, "name.inner", 1)                         # a leaf on the way becomes a section
    set_value(data, "mesh.n_radial", [1, 2])
    assert data == {"mesh": {"n_radial": [1, 2], "n_thickness": 6}, "name": {"inner": 1},
                    "protocol": {"growth": {"days": 3}}}


def test_schema_walk_sections_fields_and_leaf_keys():
    from cgfem.config import keys
    from cgfem.config.schema import Trigger

    assert keys.section("") is Config and keys.section("protocol.growth.trigger") is Trigger
    assert keys.section("protocol.growth.days") is None and keys.section("nope") is None
    assert keys.schema_field("protocol.growth") is None and keys.schema_field("x.y") is None
    assert keys.schema_field("mesh.kind") is Config.model_fields["mesh"].annotation.model_fields["kind"]
    leaves = keys.leaf_keys()
    assert len(leaves) == len(set(leaves)) and leaves[:2] == ["name", "description"]
    assert all(keys.unknown_key(k) is None and keys.schema_field(k) is not None for k in leaves)
    assert all(keys.key_type(k) != "other" for k in leaves)
    assert keys.unknown_key("protocol.growth") is None
    assert keys.unknown_key("protocol.grwth.days") == ("protocol.grwth.days: expected a config key "
                                                       "(did you mean protocol.growth?)")
    assert keys.unknown_key("zzz") == "zzz: expected a config key"


@pytest.mark.parametrize("key,kind,bounds", [
    ("material.pg.alpha1_MPa", "float", (0.0, float("inf"), True, False)),
    ("material.col.remodeling_percent_per_day", "float", (0.0, 100.0, False, True)),
    ("material.col.phi12_deg", "float", (0.0, 90.0, False, False)),
    ("protocol.growth.trigger.threshold_MPa", "float", (0.0, float("inf"), False, False)),   # Annotated | None
    ("protocol.growth.rates_percent_per_day.stimulated.pg", "per_day", (-100.0, float("inf"), True, False)),
    ("protocol.growth.decay_days", "float", (0.0, float("inf"), True, False)),
    ("protocol.permeation.velocity_um_per_s", "per_day", (0.0, float("inf"), False, False)),
    ("protocol.precompression.height_mm", "per_day", (0.0, float("inf"), True, False)),
    ("postgrowth.cc_strains", "list", (0.0, 0.8, True, True)),                               # each item
    ("mesh.azimuth_samples", "int", (2.0, 64.0, False, False)),
    ("protocol.growth.days", "int", (0.0, float("inf"), False, False)),
    ("output.vtu", "bool", (-float("inf"), float("inf"), False, False)),
    ("mesh.kind", "literal", (-float("inf"), float("inf"), False, False)),
    ("name", "str", (-float("inf"), float("inf"), False, False)),
])
def test_key_type_and_bounds(key, kind, bounds):
    """The type and bounds of a key agree with what validation accepts: a value at a closed end is
    valid, at an open end it is not."""
    from cgfem.config import keys

    assert keys.key_type(key) == kind
    b = keys.bounds(key)
    assert tuple(b) == bounds
    base = {"name": "k", "protocol": {"growth": {"days": 2, "trigger": {"kind": "tresca"}}},
            "mesh": {"kind": "axisymmetric"}}
    for end, is_open in ((b.lower, b.lower_open), (b.upper, b.upper_open)):
        if kind not in ("float", "per_day", "int") or end in (float("inf"), -float("inf")):
            continue
        value = int(end) if kind == "int" else end
        data = json.loads(json.dumps(base))
        keys.set_value(data, key, value)
        ok = True
        try:
            load_config_dict(data)
        except ConfigError as exc:
            ok = not any(m.startswith(key) for m in exc.messages)
        assert ok == (not is_open), (key, value)
        assert b.contains(value) == (not is_open)
