"""`cgfem design KIND STUDY.yaml --coverage C`: the per-disk bisections and the coverage quantile agree
with a brute-force scan of the study's disks over a grid of protocol values."""

import json
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from cgfem.config import load_config_dict
from cgfem.config.keys import set_value
from cgfem.design_coverage import coverage_value
from cgfem.evaluation import evaluate
from cgfem.study.spec import load_study
from cgfem_cli.main import cli
from support import small_config

pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")

K0 = [1.5e-15, 2.46e-15, 3.2e-15]          # three disks: less permeable ones need more precompression
H0 = 0.29


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("cov")
    base = small_config({"protocol": {"growth": {"days": 1}, "permeation": {"velocity_um_per_s": 0.2}},
                         "postgrowth": {"days": [1]}, "solver": {"linear": "superlu"},
                         "output": {"vtu": False, "figures": False}}, n_thickness=3, n_radial=2, kind="axisymmetric")
    (root / "base.yaml").write_text(yaml.safe_dump(base.model_dump(mode="json")))
    study = {"name": "cov", "base": "base.yaml", "design": "grid",
             "vary": [{"key": "material.permeability.k0_m2_per_Pa_s", "values": K0}]}
    path = root / "cov.yaml"
    path.write_text(yaml.safe_dump(study))
    return path


def _feasible(cfg, key, value, contact_and_steady):
    """Brute force: the case's whole protocol at one value (contact check off: every day runs),
    judged from its daily table."""
    d = cfg.model_dump()
    set_value(d, key, value)
    set_value(d, "protocol.contact_check", False)
    set_value(d, "postgrowth.days", [])
    r = evaluate(load_config_dict(d), postgrowth=False)
    daily = r.tables["daily"]
    all_days = r.error is None and len(daily) == cfg.protocol.growth.days + 1
    return all_days and (float(daily["supply_stress_zz_MPa"].max()) < 0 if contact_and_steady else True)


def _scan(study, key, grid, to_value):
    return np.array([[_feasible(c.cfg, key, to_value(g), True) for g in grid] for c in study.cases]).mean(axis=0)


def _run(study_file, tmp_path, kind, coverage, *extra):
    out = tmp_path / kind
    res = CliRunner().invoke(cli, ["design", kind, str(study_file), "--coverage", str(coverage), "--workers", "1",
                                   "--out", str(out), *extra])
    assert res.exit_code == 0, res.output
    return out, res.output


def test_min_precompression_coverage_matches_a_brute_force_scan(study_file, tmp_path):
    coverage, tol = 0.6, 0.01                    # k = ceil(0.6 * 3) = 2 of the 3 disks
    out, output = _run(study_file, tmp_path, "min-precompression", coverage, "--tol", str(tol), "--max-strain", "0.16")
    table = pd.read_csv(out / "design_cases.csv")
    assert list(table.columns) == ["case", "material.permeability.k0_m2_per_Pa_s", "min_precompression_strain",
                                   "trials", "reason", "wall_s"]
    summary = json.loads((out / "design_coverage.json").read_text())
    answer = summary["min_precompression_strain"]
    assert summary["k_required"] == 2 and summary["n_cases"] == 3
    assert answer == sorted(table["min_precompression_strain"])[1]
    assert f"result: min_precompression_strain = {answer:.4f} for coverage 0.6" in output
    assert {p.name for p in out.iterdir()} >= {"design_cases.csv", "design_coverage.json", "study.resolved.yaml",
                                               "config.resolved.yaml"}
    grid = [0.0, 0.01, 0.02, 0.03, 0.04, 0.06, 0.1, 0.16]
    frac = _scan(load_study(study_file), "protocol.precompression.height_mm", grid, lambda s: H0 * (1 - s))
    above = [f for g, f in zip(grid, frac) if g >= answer]
    below = [f for g, f in zip(grid, frac) if g < answer - tol]
    assert above and below, (answer, grid)
    assert min(above) >= coverage and max(below) < coverage, (answer, list(zip(grid, frac)))
    # per disk: the threshold is feasible and the tolerance below it is not
    st = load_study(study_file)
    for case, s in zip(st.cases, table["min_precompression_strain"]):
        assert _feasible(case.cfg, "protocol.precompression.height_mm", H0 * (1 - s), True)
        if s > tol:
            assert not _feasible(case.cfg, "protocol.precompression.height_mm", H0 * (1 - (s - tol)), True)


def test_max_velocity_coverage_matches_a_brute_force_scan(study_file, tmp_path):
    coverage, tol = 0.9, 0.05                    # k = 3: every disk
    out, output = _run(study_file, tmp_path, "max-velocity", coverage, "--tol", str(tol), "--max-velocity", "1.0")
    table = pd.read_csv(out / "design_cases.csv")
    answer = json.loads((out / "design_coverage.json").read_text())["max_velocity_um_per_s"]
    assert answer == table["max_velocity_um_per_s"].min()
    grid = [0.1, 0.2, 0.3, 0.4, 0.5, 0.7]
    frac = _scan(load_study(study_file), "protocol.permeation.velocity_um_per_s", grid, lambda v: v)
    inside = [f for g, f in zip(grid, frac) if g <= answer]
    beyond = [f for g, f in zip(grid, frac) if g > answer + tol]
    assert inside and beyond, (answer, grid)
    assert min(inside) >= coverage and max(beyond) < coverage, (answer, list(zip(grid, frac)))


def test_coverage_value_is_the_kth_threshold():
    t = [0.05, None, 0.02, 0.08]                 # None: no threshold in the searched range
    assert coverage_value("min-precompression", t, 0.5) == (0.05, 2)
    assert coverage_value("min-precompression", t, 0.75) == (0.08, 3)
    assert coverage_value("min-precompression", t, 1.0) == (None, 4)
    assert coverage_value("max-velocity", t, 0.25) == (0.08, 1)
    assert coverage_value("max-velocity", t, 0.75) == (0.02, 3)
    assert coverage_value("max-velocity", t, 1.0) == (None, 4)
    assert coverage_value("max-velocity", [0.3] * 10, 0.95)[1] == math.ceil(9.5)


@pytest.mark.parametrize("args, message", [
    (["--coverage", "0"], "--coverage: expected a fraction in (0, 1], got 0.0"),
    (["--coverage", "1.5"], "--coverage: expected a fraction in (0, 1], got 1.5"),
    (["--coverage", "nan"], "--coverage: expected a fraction in (0, 1], got nan"),
    ([], "a study file; give --coverage C"),
    (["--coverage", "0.9", "--workers", "1", "--scheduler", "tcp://127.0.0.1:1"], "--workers and --scheduler exclude"),
])
def test_bad_study_input_is_one_line_exit_2_nothing_written(study_file, tmp_path, args, message):
    out = tmp_path / "never"
    res = CliRunner().invoke(cli, ["design", "min-precompression", str(study_file), "--out", str(out), *args])
    assert res.exit_code == 2 and res.output.count("\n") == 1 and res.output.startswith("error: ")
    assert message in res.output
    assert not out.exists()


@pytest.mark.parametrize("flag", [["--coverage", "0.9"], ["--workers", "2"], ["--samples", "3"]])
def test_coverage_flags_with_a_run_config_are_one_line_exit_2(tmp_path, flag):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("name: tiny\nmesh: {n_thickness: 3, n_radial: 2}\nprotocol: {growth: {days: 1}}\n")
    out = tmp_path / "never"
    res = CliRunner().invoke(cli, ["design", "max-velocity", str(cfg), "--out", str(out), *flag])
    assert res.exit_code == 2 and res.output.count("\n") == 1
    assert res.output.startswith(f"error: {flag[0]}: only with a study file (one with vary/design); ")
    assert not out.exists()
