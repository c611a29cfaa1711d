"""`cgfem fit`: synthetic recovery, identifiability, bounds, outputs and bad input.

Synthetic data are made by cgfem itself (cgfem.fit.Model at hidden parameter values) plus Gaussian
noise of known SD; the fit must return the hidden values within two standard errors. Small
axisymmetric meshes (the confined column is 1D, so n_radial does not change slice composition).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cgfem.config import load_config
from cgfem.fit import Measurement, Model, fit, load_data
from cgfem_cli.main import cli
from support import small_config

STIM = ("protocol.growth.rates_percent_per_day.stimulated.pg",
        "protocol.growth.rates_percent_per_day.stimulated.col")
UNSTIM_PG = "protocol.growth.rates_percent_per_day.unstimulated.pg"


def _cfg(days=4, trigger="permeation_velocity", **growth):
    return small_config({"protocol": {"growth": {"days": days, "trigger": {"kind": trigger}, **growth}},
                         "output": {"vtu": False, "figures": False}},
                        n_thickness=6, n_radial=2, kind="axisymmetric")


PROTO = [Measurement(0, d, m, "total", "slices", 0.0, 1.0) for d in (2, 4)
         for m in ("gag_per_wwi", "col_per_wwi", "H_A_30_MPa")] + \
        [Measurement(0, 4, "height_mm", "", "release", 0.0, 1.0),
         Measurement(0, 3, "pressure_drop_MPa", "", "daily", 0.0, 1.0)]


def synthetic(cfg, keys, truth, seed, rel_sd=0.01):
    y = Model(cfg, PROTO, list(keys))(np.asarray(truth, float))
    rng = np.random.default_rng(seed)
    sd = rel_sd * np.abs(y)
    return [Measurement(i + 2, m.day, m.measure, m.slice, m.table, float(v + s * rng.standard_normal()),
                        float(s)) for i, (m, v, s) in enumerate(zip(PROTO, y, sd))]


def write_data(path: Path, data):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["day", "measure", "slice", "value", "sd"])
        for m in data:
            w.writerow([m.day, m.measure, m.slice, repr(m.value), repr(m.sd)])


@pytest.fixture(scope="module")
def recovery():
    """Hidden stimulated rates (4.6, 0.8 %/day), start at the config's 4.02 / 0.53, three seeds."""
    truth = (4.6, 0.8)
    cfg = _cfg()
    out = []
    for seed in (1, 2, 3):
        data = synthetic(cfg, STIM, truth, seed)
        out.append((seed, fit(cfg, data, list(STIM))))
    return truth, cfg, out


def test_synthetic_recovery_within_two_standard_errors(recovery):
    truth, cfg, results = recovery
    for seed, res in results:
        assert res.identifiable.all() and not res.notes, res.notes
        for k, t, est, se in zip(res.keys, truth, res.estimate, res.standard_error):
            assert np.isfinite(se) and 0 < se < 0.5 * t, (seed, k, se)
            assert abs(est - t) <= 2 * se, (seed, k, est, t, se)
        assert 0.05 < res.reduced_chi2 < 5, res.reduced_chi2
        assert res.correlation.shape == (2, 2) and np.allclose(np.diag(res.correlation), 1)
        assert res.success


def test_parameters_stay_inside_their_schema_bounds():
    """remodeling_percent_per_day >= 0: data made without remodeling, start at 1 %/day; no model run
    ever used a negative value, and the estimate is within two standard errors of 0."""
    key = "material.col.remodeling_percent_per_day"
    cfg0 = _cfg(days=4)
    data = synthetic(cfg0, [key], [0.0], seed=4)
    cfg = small_config({"protocol": {"growth": {"days": 4, "trigger": {"kind": "permeation_velocity"}}},
                        "material": {"col": {"remodeling_percent_per_day": 1.0}},
                        "output": {"vtu": False, "figures": False}}, n_thickness=6, n_radial=2,
                       kind="axisymmetric")
    res = fit(cfg, data, [key])
    assert min(t[0] for t in res.trials) >= 0.0
    assert res.lower[0] == 0.0 and res.upper[0] < 100
    assert 0.0 <= res.estimate[0] <= 2 * res.standard_error[0] + 1e-12


def test_identifiability_of_linear_models():
    """Closed forms: a full-rank J gives SE = sqrt(diag (J^T J)^-1) whatever the typical scales; two
    proportional columns are one unidentifiable combination (v = (2, -1)/sqrt(5) for b = 2 a); a zero
    column is insensitive."""
    from cgfem.fit.solve import identifiability, insensitive

    J = np.array([[2.0, 0.0], [0.0, 4.0], [0.0, 0.0]])
    keys, x = ["k.a", "k.b"], np.array([1.0, 1.0])
    for typ in (np.ones(2), np.array([3.0, 0.5])):
        dead, notes = insensitive(J, typ, keys, x)
        assert not dead.any() and notes == []
        r = identifiability(J, typ, keys, dead, x)
        assert r.identifiable.all() and r.combinations == []
        np.testing.assert_allclose(r.standard_error, np.sqrt(np.diag(np.linalg.inv(J.T @ J))), rtol=1e-14)
        np.testing.assert_allclose(r.correlation, np.eye(2), atol=1e-15)
    J = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [3.0, 6.0, 0.0]])
    keys, x, typ = ["k.a", "k.b", "k.c"], np.ones(3), np.ones(3)
    dead, notes = insensitive(J, typ, keys, x)
    assert dead.tolist() == [False, False, True] and "k.c: not identifiable" in notes[0]
    r = identifiability(J, typ, keys, dead, x)
    assert not r.identifiable.any() and np.isinf(r.standard_error).all()
    assert r.combinations in (["0.89 k.a - 0.45 k.b"], ["- 0.89 k.a + 0.45 k.b"])   # the sign of v is free


def test_unidentifiable_rate_is_reported_not_estimated():
    """Permeation trigger: every element is stimulated, so the unstimulated rate never enters the
    model: a zero Jacobian column, reported as not identifiable (estimate NaN, SE inf), kept at its
    starting value; the stimulated rate is still fitted."""
    cfg = _cfg()
    data = synthetic(cfg, STIM[:1], [4.6], seed=5)
    res = fit(cfg, data, [UNSTIM_PG, STIM[0]])
    assert list(res.identifiable) == [False, True]
    assert np.isinf(res.standard_error[0]) and np.isfinite(res.standard_error[1])
    assert any("unstimulated.pg: not identifiable" in n for n in res.notes)
    rows = res.parameter_rows()
    assert np.isnan(rows[0]["estimate"]) and abs(rows[1]["estimate"] - 4.6) < 3 * rows[1]["standard_error"]
    from cgfem.fit import fitted_config

    fc = fitted_config(cfg, res)
    assert fc.protocol.growth.rates_percent_per_day.unstimulated.pg == res.initial[0]
    assert fc.protocol.growth.rates_percent_per_day.stimulated.pg == pytest.approx(res.estimate[1])


def test_cli_fit_writes_outputs(tmp_path):
    """End to end: fit.csv, residuals.csv, fit.json (correlation, singular values, chi-square),
    fit.png and a runnable config.fitted.yaml with the estimates."""
    import yaml

    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(json.loads(_cfg().model_dump_json())))
    data = synthetic(_cfg(), STIM, (4.6, 0.8), seed=6)
    write_data(tmp_path / "data.csv", data)
    out = tmp_path / "fit"
    args = ["fit", str(tmp_path / "data.csv"), str(cfgfile), "--out", str(out), "-q"]
    for k in STIM:
        args += ["--param", k]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    for f in ("fit.csv", "residuals.csv", "fit.json", "fit.png", "config.fitted.yaml"):
        assert (out / f).is_file(), f
    info = json.loads((out / "fit.json").read_text())
    assert len(info["correlation"]["matrix"]) == 2 and info["dof"] == len(data) - 2
    fitted = load_config(out / "config.fitted.yaml")
    est = {p["key"]: p["estimate"] for p in info["parameters"]}
    assert fitted.protocol.growth.rates_percent_per_day.stimulated.pg == pytest.approx(est[STIM[0]])
    with open(out / "residuals.csv") as f:
        assert len(list(csv.DictReader(f))) == len(data)


# ================================================================================ bad input
GOOD = "day,measure,slice,value,sd\n4,gag_per_wwi,total,0.03,0.001\n"


@pytest.mark.parametrize("text,args,where", [
    ("day,measure,slice,value,sd\n4,gag_per_ww,total,0.03,0.001\n", [], "line 2: measure: expected"),
    ("day,measure,value,sd\n4,gag_per_wwi,0.03,0.001\n", [], "missing column(s) slice"),
    ("day,measure,slice,value,sd\n4,gag_per_wwi,total,0.03,0\n", [], "line 2: sd: expected a number > 0"),
    ("day,measure,slice,value,sd\n4,gag_per_wwi,total,0.03,-1\n", [], "line 2: sd: expected a number > 0"),
    ("day,measure,slice,value,sd\n9,gag_per_wwi,total,0.03,0.001\n", [], "line 2: day: expected a simulated day"),
    ("day,measure,slice,value,sd\n4,gag_per_wwi,X,0.03,0.001\n", [], "line 2: slice: expected one of"),
    ("day,measure,slice,value,sd\n4,gag_per_wwi,,0.03,0.001\n", [], "line 2: slice: expected one of"),
    ("day,measure,slice,value,sd\n4,height_mm,S,0.03,0.001\n", [], "line 2: measure: expected a slices.csv column"),
    ("day,measure,slice,value,sd\n4,height_mm,,abc,0.001\n", [], "line 2: value: expected a number"),
    ("day,measure,slice,value,sd\n", [], "no data rows"),
    (GOOD, ["--param", "protocol.growth.trigger.kind"], "--param protocol.growth.trigger.kind: expected a numeric"),
    (GOOD, ["--param", "protocol.growth.days"], "--param protocol.growth.days: expected a numeric"),
    (GOOD, ["--param", "protocol.growth.rates_percent_per_day.stimulated.pgg"], "--param protocol.growth.rates"),
    (GOOD, ["--param", STIM[0], "--param", STIM[0]], "expected each key once"),
    (GOOD, None, "--param: expected at least one"),
])
def test_bad_fit_input_is_one_line_exit_2_nothing_written(text, args, where, tmp_path):
    import yaml

    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(json.loads(_cfg().model_dump_json())))
    data = tmp_path / "data.csv"
    data.write_text(text)
    out = tmp_path / "out"
    argv = ["fit", str(data), str(cfgfile), "--out", str(out)]
    argv += ["--param", STIM[0]] if args is not None and not args else (args or [])
    res = CliRunner().invoke(cli, argv)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and where in lines[0], res.output
    if "line" in where or "column" in where or "rows" in where:
        assert str(data) in lines[0]
    assert not out.exists()


def test_missing_data_file_and_bad_config_exit_2(tmp_path):
    import yaml

    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(json.loads(_cfg().model_dump_json())))
    res = CliRunner().invoke(cli, ["fit", str(tmp_path / "none.csv"), str(cfgfile), "--param", STIM[0],
                                   "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "no such data file" in res.output
    (tmp_path / "d.csv").write_text(GOOD)
    res = CliRunner().invoke(cli, ["fit", str(tmp_path / "d.csv"), str(cfgfile), "--param", STIM[0],
                                   "--set", "protocol.growth.feedback_exponent=2", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "protocol.growth.feedback_exponent" in res.output
    assert not (tmp_path / "o").exists()


def test_load_data_accepts_replicates_and_release_measures(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("day,measure,slice,value,sd\n4,gag_per_wwi,S,0.03,0.001\n4,gag_per_wwi,S,0.031,0.001\n"
                 "4,edge_lift_um,,1.0,0.5\n0,pressure_drop_MPa,,0.3,0.01\n\n")
    data = load_data(p, _cfg())
    assert [m.table for m in data] == ["slices", "slices", "release", "daily"]
    assert [m.line for m in data] == [2, 3, 4, 5]
