"""design: saltelli and cgfem sensitivity: Saltelli's sample matrix through the keys' marginals, the
Sobol' indices of SALib's estimators (Ishigami's closed form; a cgfem outcome that depends on one
key alone), holes and constant outcomes, and one-line errors."""

import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from cgfem.errors import ConfigError
from cgfem.study.sampling import Dist, saltelli_uniforms
from cgfem.study.sensitivity import (SENSITIVITY_COLUMNS, outcome_indices, rows_per_base_sample,
                                     run_sensitivity, saltelli_problems, sobol_indices)
from cgfem.study.spec import load_study, load_study_dict

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TINY = {"mesh.kind": "axisymmetric", "mesh.n_radial": 2, "mesh.n_thickness": 3, "output.vtu": False,
        "output.figures": False}
RATES = "protocol.growth.rates_percent_per_day"
# three keys whose uniform ranges are valid configs; an affine map takes each to [-pi, pi] (Sobol'
# indices do not change under a bijection of one input)
ISHIGAMI_KEYS = {"material.pg.alpha1_MPa": (0.03, 0.06), "material.col.mu_MPa": (0.05, 0.2),
                 "material.permeability.M": (5.0, 13.0)}
# distributed leaves sockets of its scheduler to the garbage collector (ResourceWarning), not a test problem
pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")


def _spec(name, vary, samples, seed=1, set_=None, design="saltelli"):
    return {"name": name, "base": str(CONFIGS / "smoke.yaml"), "set": {**TINY, **(set_ or {})}, "design": design,
            "samples": samples, "seed": seed, "vary": vary}


def _uniform(key, lo, hi):
    return {"key": key, "distribution": "uniform", "low": lo, "high": hi}


def _error(data):
    with pytest.raises(ConfigError) as exc:
        load_study_dict(data, ".")
    return exc.value.messages


def _one_error_line(res):
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), res.output
    return lines[0]


def _synthetic_study(folder: Path, n_base: int, outcomes: dict, seed: int = 1):
    """A Saltelli study folder over ISHIGAMI_KEYS whose study.csv holds outcomes computed from the case
    values (`outcomes`: name without day prefix -> f(x1, x2, x3) with x in [-pi, pi]), all cases done."""
    st = load_study_dict(_spec("synthetic", [_uniform(k, *b) for k, b in ISHIGAMI_KEYS.items()], n_base, seed), ".")
    folder.mkdir(parents=True)
    (folder / "study.resolved.yaml").write_text(st.resolved_yaml(), encoding="utf-8")
    values = np.array([[c.values[k] for k in ISHIGAMI_KEYS] for c in st.cases])
    x = np.column_stack([-math.pi + 2 * math.pi * (values[:, j] - lo) / (hi - lo)
                         for j, (lo, hi) in enumerate(ISHIGAMI_KEYS.values())])
    df = pd.DataFrame({"case": [c.name for c in st.cases]})
    for j, k in enumerate(ISHIGAMI_KEYS):
        df[k] = values[:, j]
    df["status"], df["reason"], df["wall_s"] = "done", "", 0.1
    for name, f in outcomes.items():
        df[f"day0.{name}"] = f(*x.T)
    df.to_csv(folder / "study.csv", index=False, float_format="%.17g")
    return st, df, x


# ------------------------------------------------------------------------------------------- the design
def test_saltelli_design_is_salibs_matrix_through_the_marginals():
    """Rows in SALib's order (per base sample A, AB_i, BA_i, B), every column through its key's
    truncated inverse CDF, water balancing the varied GAG fraction; the resolved file records N."""
    from SALib.sample import sobol

    vary = [{"key": "specimen.composition.gag.volume_fraction", "distribution": "normal", "mean": 0.014, "cv": 0.15,
             "low": 0.007, "high": 0.021, "balance": "water"},
            {"key": "material.pg.alpha1_MPa", "distribution": "lognormal", "mean": 0.046, "cv": 0.2},
            _uniform(f"{RATES}.stimulated.pg", 3.0, 5.0)]
    n, k = 8, 3
    st = load_study_dict(_spec("design", vary, n, seed=5), ".")
    assert len(st.cases) == n * (2 * k + 2) == n * rows_per_base_sample(k)
    got = np.array([[c.values[e["key"]] for e in vary] for c in st.cases])
    # SALib's own matrix (an independent call), moved by half a 2^-30 cell into (0, 1), mapped by Dist.ppf
    problem = {"num_vars": k, "names": np.array(["a", "b", "c"], dtype=object), "bounds": [[0.0, 1.0]] * k}
    u = sobol.sample(problem, n, calc_second_order=True, scramble=True, seed=5) + 2.0 ** -31
    assert np.array_equal(u, saltelli_uniforms(n, k, 5)) and (u > 0).all() and (u < 1).all()
    dists = [Dist("normal", 0.014, 0.15 * 0.014, 0.007, 0.021), Dist("lognormal", 0.046, 0.2 * 0.046),
             Dist("uniform", low=3.0, high=5.0)]
    want = np.column_stack([d.ppf(u[:, j]) for j, d in enumerate(dists)])
    assert np.array_equal(got, want)
    # the block structure of every base sample: AB_i = A with key i from B, BA_i = B with key i from A
    for blk in got.reshape(n, 2 * k + 2, k):
        A, B = blk[0], blk[-1]
        assert (A != B).all()
        for i in range(k):
            ab, ba = blk[1 + i], blk[1 + k + i]
            assert ab[i] == B[i] and np.array_equal(np.delete(ab, i), np.delete(A, i))
            assert ba[i] == A[i] and np.array_equal(np.delete(ba, i), np.delete(B, i))
    assert got[:, 0].min() >= 0.007 and got[:, 0].max() <= 0.021
    for c in st.cases:
        comp = c.cfg.specimen.composition
        assert sum(getattr(comp, m).volume_fraction for m in ("water", "col", "gag", "other")) == pytest.approx(1, abs=1e-12)
        assert c.values["specimen.composition.water.volume_fraction"] == comp.water.volume_fraction
    rec = yaml.safe_load(st.resolved_yaml())
    assert rec["design"] == "saltelli" and rec["samples"] == n and rec["cases"] == n * (2 * k + 2)
    assert rec["saltelli"]["base_samples"] == n and rec["saltelli"]["keys"] == [e["key"] for e in vary]
    assert rec["saltelli"]["rows_per_base_sample"] == 2 * k + 2
    # the same seed gives the same design, another seed another one
    again = load_study_dict(_spec("design", vary, n, seed=5), ".")
    assert [c.values for c in again.cases] == [c.values for c in st.cases]
    other = load_study_dict(_spec("design", vary, n, seed=6), ".")
    assert [c.values for c in other.cases] != [c.values for c in st.cases]


def test_saltelli_bad_input_is_one_line_and_nothing_written(tmp_path):
    from cgfem_cli.main import cli

    good = [_uniform(f"{RATES}.stimulated.pg", 3.0, 5.0)]
    for samples in (12, 1, 3):
        msgs = _error(_spec("bad", good, samples))
        assert msgs == [f"samples: expected a power of 2 >= 2 for design saltelli (N base samples of the Sobol' "
                        f"sequence, N (2k + 2) cases for k keys), got {samples}"]
    grid = _error(_spec("bad", good + [{"key": "protocol.permeation.velocity_um_per_s", "values": [0.3, 0.4]}], 4))
    assert len(grid) == 1 and grid[0].startswith("vary[1].values: expected a distribution with design saltelli "
                                                 "(Sobol' indices decompose the variance of independent inputs)")
    assert _error(_spec("bad", good, None)) == [
        "samples: expected the number of sampled specimens (>= 1) for design saltelli, got nothing"]
    # a correlation section and jointly drawn fit keys: refused with one line each (whatever the schema
    # of the other designs holds, the saltelli check names them)
    from types import SimpleNamespace

    entry = SimpleNamespace(key="material.pg.alpha1_MPa", values=None, from_fit="results/fit")
    spec = SimpleNamespace(samples=8, correlation=[{"keys": ["a", "b"], "r": 0.5}], vary=[entry])
    msgs = saltelli_problems(spec)
    assert len(msgs) == 2 and msgs[0].startswith("correlation: expected no correlation with design saltelli")
    assert msgs[1].startswith("vary[0].from_fit: expected no from_fit with design saltelli")
    for bad_key in ({"correlation": [{"keys": ["material.pg.alpha1_MPa", f"{RATES}.stimulated.pg"], "r": 0.5}]},):
        msgs = _error({**_spec("bad", good, 4), **bad_key})
        assert len(msgs) == 1 and msgs[0].startswith("correlation: expected")
    # through the command: one line, exit 2, no folder
    out = tmp_path / "out"
    for data in (_spec("bad", good, 12), _spec("bad", good + [{"key": "material.pg.alpha2", "values": [2.0, 2.1]}], 4)):
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump(data))
        res = CliRunner().invoke(cli, ["study", str(path), "--out", str(out)])
        assert ": expected " in _one_error_line(res)
        assert not out.exists()
    res = CliRunner().invoke(cli, ["study", str(CONFIGS / "study_sensitivity_shear.yaml"), "--samples", "100",
                                   "--out", str(out), "--dry-run"])
    assert "samples: expected a power of 2" in _one_error_line(res) and not out.exists()


def test_shipped_sensitivity_study_is_the_shear_tissue():
    """The same base and 12 marginals as the shipped shear Monte Carlo, its overrides but for the
    two documented choices (the bonded model, postgrowth on day 12 only), design saltelli, N = 256
    (6656 cases; validated here with a 2-sample pilot, the full study is a benchmark)."""
    data = yaml.safe_load((CONFIGS / "study_sensitivity_shear.yaml").read_text())
    mc = yaml.safe_load((CONFIGS / "study_power_shear.yaml").read_text())
    assert (data["design"], data["samples"]) == ("saltelli", 256) and data["refine_on_capacity"]
    assert data["base"] == mc["base"] and data["vary"] == mc["vary"]
    assert data["set"] == {**mc["set"], "postgrowth.days": [12], "protocol.contact_check": False}
    k = sum("distribution" in e for e in data["vary"])
    assert k == 12 and data["samples"] * rows_per_base_sample(k) == 6656
    st = load_study(CONFIGS / "study_sensitivity_shear.yaml", samples=2)
    assert len(st.cases) == 2 * 26 and st.cases[0].cfg.postgrowth.days == (12,)


# ------------------------------------------------------------------------------------------- the indices
def _ishigami(a, b):
    return lambda x1, x2, x3: np.sin(x1) + a * np.sin(x2) ** 2 + b * x3 ** 4 * np.sin(x1)


def _ishigami_indices(a, b):
    """Closed-form variance decomposition of f = sin x1 + a sin^2 x2 + b x3^4 sin x1, x_i ~ U(-pi, pi).

    Moments of U(-pi, pi): E sin x = 0, E sin^2 x = 1/2, E sin^4 x = 3/8, E x^4 = pi^4/5, E x^8 = pi^8/9
    (checked by quadrature below). Then f = sin x1 (1 + b x3^4) + a sin^2 x2 and
      V1  = Var E[f|x1] = E sin^2 x1 (1 + b E x3^4)^2,
      V2  = Var E[f|x2] = a^2 (E sin^4 - (E sin^2)^2),
      V3  = Var E[f|x3] = 0 (E sin x1 = 0),
      V13 = E sin^2 x1 b^2 (E x^8 - (E x^4)^2) (the x1-x3 interaction; no other term),
    S1 = (V1, V2, 0) / V, ST = (V1 + V13, V2, V13) / V with V = V1 + V2 + V13."""
    from scipy.integrate import quad

    mean = lambda g: quad(g, -math.pi, math.pi, limit=200)[0] / (2 * math.pi)
    e_s2, e_s4 = mean(lambda x: math.sin(x) ** 2), mean(lambda x: math.sin(x) ** 4)
    e_x4, e_x8 = mean(lambda x: x ** 4), mean(lambda x: x ** 8)
    assert (e_s2, e_s4, e_x4, e_x8) == pytest.approx((1 / 2, 3 / 8, math.pi ** 4 / 5, math.pi ** 8 / 9), rel=1e-10)
    V1 = e_s2 * (1 + b * e_x4) ** 2
    V2 = a ** 2 * (e_s4 - e_s2 ** 2)
    V13 = e_s2 * b ** 2 * (e_x8 - e_x4 ** 2)
    V = V1 + V2 + V13
    # the total variance of f, independently by quadrature: E f^2 - (E f)^2 over the cube
    from scipy.integrate import nquad

    f = _ishigami(a, b)
    ef = nquad(lambda x1, x2, x3: f(x1, x2, x3), [[-math.pi, math.pi]] * 3)[0] / (2 * math.pi) ** 3
    ef2 = nquad(lambda x1, x2, x3: f(x1, x2, x3) ** 2, [[-math.pi, math.pi]] * 3,
                opts={"limit": 100})[0] / (2 * math.pi) ** 3
    assert ef2 - ef ** 2 == pytest.approx(V, rel=1e-6)
    return np.array([V1, V2, 0.0]) / V, np.array([V1 + V13, V2, V13]) / V


def test_our_estimator_is_salibs_analyze_without_second_order():
    from SALib.analyze import sobol as salib

    n, k = 64, 3
    x = -math.pi + 2 * math.pi * saltelli_uniforms(n, k, 3)
    Y = _ishigami(7.0, 0.1)(*x.T)
    problem = {"num_vars": k, "names": np.array(["x1", "x2", "x3"], dtype=object), "bounds": [[-math.pi, math.pi]] * k}
    ref = salib.analyze(problem, Y, calc_second_order=True, num_resamples=200, conf_level=0.95, seed=4)
    ours = sobol_indices(Y, k, seed=4, num_resamples=200)
    for name in ("S1", "ST"):
        assert np.array_equal(ours[name], ref[name]), name
    for name in ("S1_conf", "ST_conf"):          # the same sums, several keys per call: rounding apart
        assert ours[name] == pytest.approx(ref[name], rel=1e-12, abs=1e-15), name
        assert (ours[name] > 0.01).all()
    with pytest.raises(ValueError, match="seed"):
        sobol_indices(Y, k, seed=0)


def test_ishigami_indices_through_the_study_and_the_command(tmp_path):
    """A Saltelli study of three uniform keys (mapped affinely to [-pi, pi]), its study.csv holding the
    Ishigami function of the case values: cgfem sensitivity gives the analytic first-order and total
    indices within twice their bootstrap half-widths."""
    from cgfem_cli.main import cli

    a, b = 7.0, 0.1
    S1, ST = _ishigami_indices(a, b)
    _synthetic_study(tmp_path / "ish", 256, {"test.ishigami": _ishigami(a, b)}, seed=2)
    res = CliRunner().invoke(cli, ["sensitivity", str(tmp_path / "ish"), "--no-figures"])
    assert res.exit_code == 0, res.output
    t = pd.read_csv(tmp_path / "ish" / "sensitivity.csv", keep_default_na=False, na_values=[""])
    assert list(t.columns) == SENSITIVITY_COLUMNS
    assert list(t["key"]) == list(ISHIGAMI_KEYS) and (t["day"] == 0).all()
    assert (t["n_cases"] == 256 * 8).all() and (t["n_missing"] == 0).all() and t["note"].isna().all()
    for col, exact in (("S1", S1), ("ST", ST)):
        err = np.abs(t[col].to_numpy() - exact)
        half = t[f"{col}_conf"].to_numpy()
        assert (half > 0).all() and (half < 0.2).all(), (col, half)
        assert (err <= 2 * half).all(), (col, t[col].to_numpy(), exact, half)
    assert not (tmp_path / "ish" / "sensitivity.png").exists()


# ------------------------------------------------------------------------------------------- holes, constants
def test_holes_drop_whole_base_samples_and_say_so(tmp_path):
    n, k = 8, 3
    step = rows_per_base_sample(k)
    _, df, x = _synthetic_study(tmp_path / "h", n, {
        "test.linear": lambda x1, x2, x3: x1 + 2 * x2 + 0.5 * x1 * x3,
        "test.gappy": lambda x1, x2, x3: x1 + x2,
        "test.constant": lambda x1, x2, x3: np.full_like(x1, 5.0)})
    # block 1: a failed case, block 3: no steady state, block 5: a case missing from study.csv (not
    # finished), block 6: a done case without a value of test.linear only
    df.loc[9, ["status", "day0.test.linear", "day0.test.gappy", "day0.test.constant"]] = ["failed", np.nan, np.nan, np.nan]
    df.loc[3 * step + 2, ["status", "day0.test.linear", "day0.test.gappy", "day0.test.constant"]] = [
        "no_steady_state", np.nan, np.nan, np.nan]
    df.loc[6 * step + 7, "day0.test.linear"] = np.nan
    for blk in (0, 2, 4, 6):                    # test.gappy: a hole in every base sample but block 7
        df.loc[blk * step + 1, "day0.test.gappy"] = np.nan
    df = df.drop(index=5 * step + 4)
    df.to_csv(tmp_path / "h" / "study.csv", index=False, float_format="%.17g")
    table, path, figs = run_sensitivity(tmp_path / "h", figures=True)
    assert figs == []                            # no key outcome in this table: no figure
    t = pd.read_csv(path, keep_default_na=False, na_values=[""])
    assert len(t) == 3 * k                       # every outcome, every key: nothing dropped silently
    lin = t[t["outcome"] == "test.linear"]
    assert (lin["n_cases"] == 4 * step).all() and (lin["n_missing"] == 4 * step).all()
    note = lin["note"].iloc[0]
    assert note.startswith("4 cases without a value (done without a value 1, failed 1, no_steady_state 1, "
                           "not finished 1): 4 of 8 base samples dropped with all their 8 rows, indices from the "
                           "other 4; biased if the holes depend on the inputs"), note
    # the indices are those of the estimator on the complete base samples alone
    f = x[:, 0] + 2 * x[:, 1] + 0.5 * x[:, 0] * x[:, 2]
    keep = [j for j in range(n) if j not in (1, 3, 5, 6)]
    ref = sobol_indices(f.reshape(n, step)[keep].ravel(), k, seed=2)
    mem = table[table["outcome"] == "test.linear"]
    for name in ("S1", "S1_conf", "ST", "ST_conf"):
        assert mem[name].to_numpy() == pytest.approx(ref[name], rel=1e-12, abs=1e-15)
        assert lin[name].to_numpy() == pytest.approx(ref[name], rel=1e-5)       # the CSV's 6 digits
    # too few complete base samples: empty indices, the reason in the note
    gap = t[t["outcome"] == "test.gappy"]
    assert gap["S1"].isna().all() and gap["ST"].isna().all() and (gap["n_missing"] == 7 * step).all()
    assert "only 1 of 8 base samples complete, indices not computed (need >= 2)" in gap["note"].iloc[0]
    # an outcome that does not vary: empty indices and a note, not an error
    const = t[t["outcome"] == "test.constant"]
    assert const[["S1", "S1_conf", "ST", "ST_conf"]].isna().all().all()
    assert "does not vary across the 40 cases" in const["note"].iloc[0]
    assert "3 cases without a value" in const["note"].iloc[0]


def test_outcome_varying_only_off_the_a_and_b_rows_is_reported():
    n, k = 4, 2
    step = rows_per_base_sample(k)
    values = np.zeros(n * step)
    values[1::step] = np.arange(1, n + 1)      # AB_1 rows only
    res, n_cases, n_missing, note = outcome_indices(values, np.full(n * step, "done"), k, seed=1)
    assert res is None and (n_cases, n_missing) == (n * step, 0)
    assert note.startswith("does not vary across the A and B rows")


# ------------------------------------------------------------------------------------------- cgfem cases
@pytest.fixture(scope="module")
def rates_study(tmp_path_factory):
    """Permeation trigger with the Darcy flux 0.3 um/s above its 0.25 um/s threshold in every element,
    the four growth rates sampled: a Saltelli study of N = 16 (160 cases), run on 2 workers."""
    from cgfem.study.execute import run_study

    root = tmp_path_factory.mktemp("rates")
    vary = [_uniform(f"{RATES}.unstimulated.pg", 2.0, 3.4), _uniform(f"{RATES}.stimulated.pg", 3.0, 5.0),
            _uniform(f"{RATES}.unstimulated.col", 0.3, 0.6), _uniform(f"{RATES}.stimulated.col", 0.4, 0.7)]
    extra = {"protocol.growth.days": 2, "postgrowth.days": [2], "postgrowth.cc_strains": [0.3],
             "protocol.permeation.velocity_um_per_s": 0.3, "protocol.growth.trigger.kind": "permeation_velocity",
             "protocol.growth.trigger.threshold_MPa": None, "protocol.growth.trigger.threshold_um_per_s": 0.25,
             "protocol.growth.trigger.velocity": "darcy"}
    path = root / "rates.yaml"
    path.write_text(yaml.safe_dump(_spec("rates", vary, 16, seed=1, set_=extra)))
    st = load_study(path)
    run_study(st, root / "out", workers=2, log=lambda m: None)
    return root / "out", st


def test_gag_per_wwi_depends_on_the_stimulated_pg_rate_alone(rates_study, tmp_path):
    """Every element stimulated on every day, so the GAG mass grows at the stimulated PG rate alone
    and the initial wet weight is fixed: the total index of that key carries the variance, the other
    three rate keys none. The figure is written."""
    from cgfem_cli.main import cli

    out, st = rates_study
    df = pd.read_csv(out / "study.csv")
    assert len(df) == 160 and (df["status"] == "done").all()
    for d in (0, 1, 2):
        assert (df[f"day{d}.daily.stimulated_fraction"] == 1.0).all()
    res = CliRunner().invoke(cli, ["sensitivity", str(out), "--out", str(tmp_path / "sa")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "sa" / "sensitivity.png").stat().st_size > 10_000
    t = pd.read_csv(tmp_path / "sa" / "sensitivity.csv", keep_default_na=False, na_values=[""])
    g = t[(t["outcome"] == "slices.total.gag_per_wwi") & (t["day"] == 2)].set_index("key")
    key = f"{RATES}.stimulated.pg"
    assert g.loc[key, "ST"] > 0.95, g
    others = g.drop(index=key)
    assert (others["ST"] < 0.02).all() and (others["S1"].abs() < 0.02).all(), g
    assert abs(g.loc[key, "ST"] - 1) <= 2 * g.loc[key, "ST_conf"]
    # COL/WWI: the stimulated COL rate, by the same argument
    c = t[(t["outcome"] == "slices.total.col_per_wwi") & (t["day"] == 2)].set_index("key")
    assert c.loc[f"{RATES}.stimulated.col", "ST"] > 0.95 and (c.drop(index=f"{RATES}.stimulated.col")["ST"] < 0.02).all()
    # day-0 outcomes do not vary when only growth rates vary: empty indices and a note, not an error
    d0 = t[(t["day"] == 0) & (t["outcome"] == "daily.pressure_drop_MPa")]
    assert len(d0) == 4 and d0["ST"].isna().all() and d0["note"].str.startswith("does not vary across the 160").all()
    assert t[t["outcome"] == "daily.stimulated_fraction"]["ST"].isna().all()
    assert "GAG/WWI, whole disk (mg/mg), day 2: largest ST stimulated PG growth rate (%/day)" in res.output


def test_outcome_patterns_select(rates_study, tmp_path):
    out, _ = rates_study
    table, path, figs = run_sensitivity(out, ["slices.*.gag_per_wwi", "release.edge_lift_um"], tmp_path / "p",
                                        figures=False)
    assert set(table["outcome"]) == {"slices.S.gag_per_wwi", "slices.M.gag_per_wwi", "slices.D.gag_per_wwi",
                                     "slices.total.gag_per_wwi", "release.edge_lift_um"}
    assert figs == [] and path == tmp_path / "p" / "sensitivity.csv" and not (out / "sensitivity.csv").exists()


def test_saltelli_study_same_table_on_one_and_two_workers(tmp_path):
    from cgfem.study.execute import run_study

    vary = [_uniform(f"{RATES}.stimulated.pg", 3.0, 5.0), _uniform("material.pg.alpha1_MPa", 0.04, 0.05)]
    extra = {"protocol.growth.days": 1, "postgrowth.days": [1], "protocol.permeation.velocity_um_per_s": 0.3}
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump(_spec("w", vary, 2, seed=3, set_=extra)))
    st = load_study(path)
    assert len(st.cases) == 12
    run_study(st, tmp_path / "w1", workers=1, log=lambda m: None)
    run_study(st, tmp_path / "w2", workers=2, log=lambda m: None, warm=False)
    t1, t2 = pd.read_csv(tmp_path / "w1" / "study.csv"), pd.read_csv(tmp_path / "w2" / "study.csv")
    keep = [c for c in t1.columns if c != "wall_s"]
    assert list(t1.columns) == list(t2.columns) and (t1["status"] == "done").all()
    pd.testing.assert_frame_equal(t1[keep], t2[keep], check_exact=True)
    assert list(t1["case"]) == [c.name for c in st.cases]
    assert np.allclose(t1[f"{RATES}.stimulated.pg"], [c.values[f"{RATES}.stimulated.pg"] for c in st.cases], rtol=1e-9)


# ------------------------------------------------------------------------------------------- the command
def test_sensitivity_command_bad_input_one_line_exit_2_nothing_written(tmp_path):
    from cgfem_cli.main import cli

    run = lambda *args: CliRunner().invoke(cli, ["sensitivity", *map(str, args)])
    # a study that is not a Saltelli design
    mc = load_study_dict(_spec("mc", [_uniform(f"{RATES}.stimulated.pg", 3.0, 5.0)], 4, design="monte_carlo"), ".")
    folder = tmp_path / "mc"
    folder.mkdir()
    (folder / "study.resolved.yaml").write_text(mc.resolved_yaml())
    pd.DataFrame({"case": ["case_0000"], "status": ["done"], "day0.x.y": [1.0]}).to_csv(folder / "study.csv", index=False)
    line = _one_error_line(run(folder))
    assert line == (f"error: {folder}: expected a study of design saltelli (Sobol' indices need its sample matrix), "
                    f"got design monte_carlo (cgfem power analyses it)")
    assert sorted(p.name for p in folder.iterdir()) == ["study.csv", "study.resolved.yaml"]
    # a good Saltelli folder and bad options
    good = tmp_path / "good"
    _synthetic_study(good, 4, {"test.f": lambda x1, x2, x3: x1 + x2 ** 2})
    (tmp_path / "afile").write_text("x")
    cases = [([tmp_path / "nope"], "expected a study folder"),
             ([tmp_path / "afile"], "expected a study folder"),
             ([good, "--outcome", "nope.*"], "--outcome nope.*: expected a pattern matching an outcome"),
             ([good, "--outcome", "day0.test.f"], "--outcome day0.test.f: expected a pattern matching"),
             ([good, "--outcome", ""], "--outcome '': expected a glob pattern"),
             ([good, "--out", tmp_path / "afile"], "expected a folder, got an existing file")]
    for args, expect in cases:
        line = _one_error_line(run(*args, "--out", tmp_path / "o") if "--out" not in map(str, args) else run(*args))
        assert expect in line, line
        assert not (tmp_path / "o").exists() and not (good / "sensitivity.csv").exists()
    # a resolved file that does not describe a Saltelli matrix
    broken = tmp_path / "broken"
    shutil.copytree(good, broken)
    rec = yaml.safe_load((broken / "study.resolved.yaml").read_text())
    rec["cases"] = 31
    (broken / "study.resolved.yaml").write_text(yaml.safe_dump(rec))
    assert "expected saltelli.keys, saltelli.base_samples = N and cases = N (2k + 2)" in _one_error_line(run(broken))
    # a case name outside the design
    df = pd.read_csv(good / "study.csv")
    df.loc[0, "case"] = "case_9999"
    df.to_csv(broken / "study.csv", index=False)
    (broken / "study.resolved.yaml").write_text((good / "study.resolved.yaml").read_text())
    assert "expected case names case_0000 .. case_0031, got 'case_9999'" in _one_error_line(run(broken))
    assert not (broken / "sensitivity.csv").exists()
    # and the good folder works, the summary names the outcome table
    res = run(good, "--no-figures")
    assert res.exit_code == 0 and f"wrote {good / 'sensitivity.csv'}" in res.output, res.output
    assert len(pd.read_csv(good / "sensitivity.csv")) == 3
