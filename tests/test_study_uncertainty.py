"""cgfem study: parameter uncertainty from a fit (`vary: [{from_fit: FIT_DIR}]`) and correlated sampling
(`correlation:`), without FE runs: the draws against their distributions, the bad input of every new key.

Correlated sampling: normal-score correlations (Monte Carlo, Gaussian copula) and rank correlations (Latin
hypercube, Iman-Conover) within 3 standard errors of the targets for normal, lognormal and uniform
marginals; every marginal unchanged (Kolmogorov-Smirnov at the 1 % level); the Latin hypercube strata kept.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy import stats

from cgfem.errors import ConfigError
from cgfem.study.sampling import Dist, correlation_matrix, sample_values
from cgfem.study.spec import load_study, load_study_dict

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
RATES = "protocol.growth.rates_percent_per_day"
KEYS = (f"{RATES}.stimulated.pg", f"{RATES}.stimulated.col", f"{RATES}.unstimulated.pg")
TINY = {"mesh.n_radial": 2, "mesh.n_thickness": 3, "protocol.growth.days": 1, "postgrowth.days": [1],
        "output.vtu": False}


def _fit_folder(folder: Path, est=(4.0, 0.6, 2.0), se=(0.3, 0.05, 0.2), r01=0.7, ident=(True, True, False),
                covariance=True, keys=KEYS, extra=None) -> Path:
    """A fit.json as `cgfem fit` writes it (parameters, correlation, covariance) for keys with the given
    estimates, SEs, one correlation and identifiability."""
    folder.mkdir(parents=True, exist_ok=True)
    n = len(keys)
    R = np.eye(n)
    R[0, 1] = R[1, 0] = r01
    s = np.array(se, float)
    cov = R * np.outer(s, s)
    bad = ~np.array(ident)
    R[bad, :] = np.nan
    R[:, bad] = np.nan
    cov[bad, :] = np.nan
    cov[:, bad] = np.nan
    clean = lambda M: [[None if not np.isfinite(v) else float(v) for v in row] for row in M]  # noqa: E731
    info = {"parameters": [{"key": k, "initial": float(e) * 0.9, "estimate": float(e) if ok else None,
                            "standard_error": float(x) if ok else None, "identifiable": bool(ok)}
                           for k, e, x, ok in zip(keys, est, se, ident)],
            "correlation": {"keys": list(keys), "matrix": clean(R)}}
    if covariance:
        info["covariance"] = {"keys": list(keys), "matrix": clean(cov)}
    info.update(extra or {})
    (folder / "fit.json").write_text(json.dumps(info))
    return folder


def _spec(vary, samples=400, design="monte_carlo", **extra):
    return {"name": "pu", "base": str(CONFIGS / "smoke.yaml"), "set": dict(TINY), "design": design,
            "samples": samples, "seed": 3, "vary": vary, **extra}


def _error(data, root="."):
    with pytest.raises(ConfigError) as exc:
        load_study_dict(data, root)
    return exc.value.messages


# ================================================================================ from_fit
def test_from_fit_draws_the_identifiable_keys_jointly_and_keeps_the_others(tmp_path):
    """400 cases: the drawn keys' sample means and covariance match the fit's (3 SE); the key the fit
    could not identify is not drawn (no column) and every case keeps its fitted-config value; the study
    is a parameter-uncertainty study and study.resolved.yaml states the draws and the rejected fraction."""
    fit = _fit_folder(tmp_path / "fit")
    st = load_study_dict(_spec([{"from_fit": "fit"}]), tmp_path)
    assert st.kind == "parameter_uncertainty" and st.columns == list(KEYS[:2])
    x = np.array([[c.values[k] for k in KEYS[:2]] for c in st.cases])
    mean, sd, n = np.array([4.0, 0.6]), np.array([0.3, 0.05]), len(x)
    assert np.all(np.abs(x.mean(0) - mean) < 3 * sd / math.sqrt(n))
    assert np.all(np.abs(x.std(0, ddof=1) / sd - 1) < 3 / math.sqrt(2 * (n - 1)))
    r = np.corrcoef(x.T)[0, 1]
    assert abs(r - 0.7) < 3 * (1 - 0.7 ** 2) / math.sqrt(n)
    for c in st.cases:
        assert c.cfg.protocol.growth.rates_percent_per_day.unstimulated.pg == pytest.approx(1.8)
        assert c.cfg.protocol.growth.rates_percent_per_day.stimulated.pg == c.values[KEYS[0]]
    rec = yaml.safe_load(st.resolved_yaml())
    assert rec["kind"] == "parameter_uncertainty" and rec["from_fit"]["keys"] == list(KEYS[:2])
    assert rec["from_fit"]["not_drawn"] == {KEYS[2]: pytest.approx(1.8)}
    assert rec["from_fit"]["rejected_fraction"] == 0.0 and rec["from_fit"]["draws"] == 400
    assert rec["from_fit"]["covariance_source"] == "fit.json covariance"
    # a fit.json without the covariance entry: D R D from the SEs and correlations, the same draws
    _fit_folder(tmp_path / "fit_old", covariance=False)
    old = load_study_dict(_spec([{"from_fit": "fit_old"}]), tmp_path)
    np.testing.assert_allclose([[c.values[k] for k in KEYS[:2]] for c in old.cases], x, rtol=1e-12)
    assert old.from_fit.covariance_source.startswith("fit.json standard_error and correlation")
    # with another sampled key the study is not a parameter-uncertainty study
    mixed = load_study_dict(_spec([{"from_fit": str(fit)}, {"key": "material.pg.alpha1_MPa", "distribution": "lognormal",
                                                            "mean": 0.046, "cv": 0.2}], samples=4), tmp_path)
    assert mixed.kind == "variability" and mixed.columns == [*KEYS[:2], "material.pg.alpha1_MPa"]


def test_from_fit_truncates_to_the_schema_bounds_by_rejection(tmp_path):
    """material.col.remodeling_percent_per_day >= 0 with estimate 0.1, SE 0.1: the rejected fraction is
    Phi(-1) within binomial error, no draw is negative and the accepted draws follow the truncated normal
    (Kolmogorov-Smirnov at 1 %); the correlated second key keeps its conditional law."""
    from cgfem.study.from_fit import load_from_fit

    key = "material.col.remodeling_percent_per_day"
    _fit_folder(tmp_path / "fit", est=(0.1, 4.0), se=(0.1, 0.3), r01=0.0, ident=(True, True), keys=(key, KEYS[0]))
    fd, problems = load_from_fit(tmp_path / "fit", "vary[0]")
    assert problems == []
    x = fd.draw(4000, seed=7)
    assert x.shape == (4000, 2) and x[:, 0].min() >= 0
    p = stats.norm.cdf(-1.0)
    assert abs(fd.rejected_fraction - p) < 4 * math.sqrt(p * (1 - p) / fd.drawn)
    assert fd.drawn == 4000 + fd.rejected
    assert stats.kstest(x[:, 0], stats.truncnorm(-1.0, np.inf, loc=0.1, scale=0.1).cdf).pvalue > 0.01
    assert stats.kstest(x[:, 1], stats.norm(4.0, 0.3).cdf).pvalue > 0.01


def test_cli_study_states_the_rejected_fraction(tmp_path):
    from cgfem_cli.main import cli

    _fit_folder(tmp_path / "fit")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(_spec([{"from_fit": "fit"}], samples=3)))
    res = CliRunner().invoke(cli, ["study", str(path), "--out", str(tmp_path / "out"), "--dry-run"])
    assert res.exit_code == 0, res.output
    assert "2 keys drawn jointly" in res.output and "rejected fraction 0.0000 (0 of 3 draws" in res.output
    assert f"{KEYS[2]} kept at the fitted config's 1.8" in res.output


@pytest.mark.parametrize("vary,extra,make,where", [
    ([{"from_fit": "nofit"}], {}, None, "vary[0].from_fit: expected a cgfem fit folder with fit.json"),
    ([{"from_fit": "fit"}], {}, "corrupt", "vary[0].from_fit: expected the fit.json of cgfem fit"),
    ([{"from_fit": "fit"}], {}, "none", "vary[0].from_fit: expected a fit with at least one identifiable key"),
    ([{"from_fit": "fit"}], {}, "notpsd", "vary[0].from_fit: expected a positive semidefinite covariance"),
    ([{"from_fit": "fit"}], {}, "badkey", "vary[0].from_fit: expected keys of this cgfem version"),
    ([{"from_fit": "fit", "key": KEYS[0]}], {}, "ok", "vary[0].key: expected no key with from_fit"),
    ([{"from_fit": "fit", "distribution": "normal"}], {}, "ok", "vary[0].distribution: expected no distribution with from_fit"),
    ([{"from_fit": "fit"}, {"from_fit": "fit"}], {}, "ok", "vary[1].from_fit: expected one from_fit entry"),
    ([{"from_fit": "fit"}], {"design": "latin_hypercube"}, "ok", "vary[0].from_fit: expected design monte_carlo"),
    ([{"from_fit": "fit"}], {"design": "saltelli", "samples": 4}, "ok", "vary[0].from_fit: expected no from_fit with design saltelli"),
    ([{"from_fit": "fit"}, {"key": KEYS[1], "distribution": "normal", "mean": 0.6, "sd": 0.1}], {}, "ok",
     "vary[1].key: expected a key the fit of vary[0].from_fit does not hold"),
    ([{"from_fit": "fit"}], {"set": {**TINY, KEYS[2]: 2.0}}, "ok", "vary[0].from_fit: expected the fit's keys not fixed in set"),
    ([{"from_fit": "fit"}, {"key": "material.pg.alpha1_MPa", "distribution": "lognormal", "mean": 0.046, "cv": 0.2}],
     {"correlation": [{"keys": [KEYS[0], "material.pg.alpha1_MPa"], "r": 0.3}]}, "ok",
     "correlation[0].keys[0]: expected a key of vary with a distribution, got '" + KEYS[0] + "', a key the fit of from_fit draws"),
    ([{"key": KEYS[0]}], {}, None, "vary[0]: expected either values (a grid axis) or a distribution"),
    ([{"distribution": "normal", "mean": 1.0, "sd": 0.1}], {}, None, "vary[0].key: expected a dotted config key"),
])
def test_bad_from_fit_is_one_line_exit_2_nothing_written(vary, extra, make, where, tmp_path):
    from cgfem_cli.main import cli

    if make == "ok":
        _fit_folder(tmp_path / "fit")
    elif make == "corrupt":
        (tmp_path / "fit").mkdir()
        (tmp_path / "fit" / "fit.json").write_text("{not json")
    elif make == "none":
        _fit_folder(tmp_path / "fit", ident=(False, False, False))
    elif make == "notpsd":
        _fit_folder(tmp_path / "fit")
        info = json.loads((tmp_path / "fit" / "fit.json").read_text())
        info["covariance"]["matrix"][0][1] = info["covariance"]["matrix"][1][0] = 1.0      # |r| > 1
        (tmp_path / "fit" / "fit.json").write_text(json.dumps(info))
    elif make == "badkey":
        _fit_folder(tmp_path / "fit", keys=("material.pg.alpha_MPa", *KEYS[1:]))
    data = {**_spec(vary, samples=3), **extra}
    msgs = _error(data, tmp_path)
    assert any(m.startswith(where) for m in msgs), msgs
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["study", str(path), "--out", str(out)])
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and all(ln.startswith("error: ") for ln in lines) and len(lines) == len(msgs), res.output
    assert not out.exists()


def test_shipped_parameter_uncertainty_study_validates(tmp_path):
    """configs/study_pilot_shear.yaml: the shear base on the axisymmetric path, postgrowth on days 0, 6
    and 12, vary holds only the pilot fit (checked against a fit folder made here), 100 cases."""
    data = yaml.safe_load((CONFIGS / "study_pilot_shear.yaml").read_text())
    assert data["vary"] == [{"from_fit": "../results/pilot_shear_fit"}] and data["samples"] == 100
    all4 = (f"{RATES}.unstimulated.pg", f"{RATES}.unstimulated.col", f"{RATES}.stimulated.pg", f"{RATES}.stimulated.col")
    _fit_folder(tmp_path / "results" / "pilot_shear_fit", est=(2.5, 0.4, 3.0, 0.6), se=(0.5, 0.1, 1.0, 0.3),
                ident=(True,) * 4, keys=all4)
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "paper_shear.yaml").write_text((CONFIGS / "paper_shear.yaml").read_text())
    st = load_study_dict({**data, "samples": 3}, tmp_path / "configs")
    assert st.kind == "parameter_uncertainty" and st.columns == list(all4)
    assert st.cases[0].cfg.mesh.kind == "axisymmetric" and list(st.cases[0].cfg.postgrowth.days) == [0, 6, 12]


# ================================================================================ correlation
MARGINALS = [Dist("normal", mean=1.0, sd=0.2, low=0.5), Dist("lognormal", mean=2.0, sd=0.6),
             Dist("uniform", low=-1.0, high=3.0)]
TARGET = [(0, 1, 0.6), (0, 2, -0.4), (1, 2, 0.3)]


def _R():
    return correlation_matrix(["a", "b", "c"], [("abc"[i], "abc"[j], r) for i, j, r in TARGET])


def _cdf(d: Dist, x):
    lo, hi = d.cdf_bounds()
    return (d.frozen().cdf(x) - lo) / (hi - lo)


@pytest.mark.parametrize("seed", [1, 2])
def test_monte_carlo_gaussian_copula_normal_score_correlations_and_marginals(seed):
    n = 3000
    x = sample_values(MARGINALS, "monte_carlo", n, seed, _R())
    z = np.column_stack([stats.norm.ppf(_cdf(d, x[:, j])) for j, d in enumerate(MARGINALS)])
    for i, j, r in TARGET:
        se = (1 - r ** 2) / math.sqrt(n)
        assert abs(np.corrcoef(z[:, i], z[:, j])[0, 1] - r) < 3 * se, (i, j)
    for j, d in enumerate(MARGINALS):
        assert stats.kstest(x[:, j], lambda v, d=d: _cdf(d, v)).pvalue > 0.01, j
        if d.low is not None:
            assert x[:, j].min() >= d.low
    # no correlation asked: exactly the independent design (the same numbers as before)
    np.testing.assert_array_equal(sample_values(MARGINALS, "monte_carlo", 50, seed, np.eye(3)),
                                  sample_values(MARGINALS, "monte_carlo", 50, seed))


@pytest.mark.parametrize("seed", [1, 2])
def test_latin_hypercube_iman_conover_rank_correlations_strata_and_marginals(seed):
    n = 1000
    x = sample_values(MARGINALS, "latin_hypercube", n, seed, _R())
    plain = sample_values(MARGINALS, "latin_hypercube", n, seed)
    for i, j, r in TARGET:
        rs = stats.spearmanr(x[:, i], x[:, j]).statistic
        assert abs(math.atanh(rs) - math.atanh(r)) < 3 * math.sqrt(1.06 / (n - 3)), (i, j, rs)
    for j, d in enumerate(MARGINALS):
        u = _cdf(d, x[:, j])
        assert sorted(np.floor(u * n).astype(int)) == list(range(n)), j        # one value in every stratum
        np.testing.assert_array_equal(np.sort(x[:, j]), np.sort(plain[:, j]))  # the same values, rearranged
        assert stats.kstest(x[:, j], lambda v, d=d: _cdf(d, v)).pvalue > 0.01, j


def test_correlation_section_through_the_study_file(tmp_path):
    """The study's cases carry exactly the correlated draws of sample_values; resolved yaml keeps the section."""
    from cgfem.study.spec import _dist
    from cgfem.config.keys import bounds

    vary = [{"key": "material.pg.alpha1_MPa", "distribution": "lognormal", "mean": 0.046, "cv": 0.2},
            {"key": "specimen.composition.gag.volume_fraction", "distribution": "normal", "mean": 0.014, "cv": 0.15,
             "low": 0.007, "high": 0.021, "balance": "water"}]
    corr = [{"keys": ["specimen.composition.gag.volume_fraction", "material.pg.alpha1_MPa"], "r": 0.6}]
    for design in ("monte_carlo", "latin_hypercube"):
        st = load_study_dict(_spec(vary, samples=40, design=design, correlation=corr))
        e = st.spec.vary
        R = np.array([[1.0, 0.6], [0.6, 1.0]])
        x = sample_values([_dist(v, bounds(v.key)) for v in e], design, 40, 3, R)
        np.testing.assert_allclose([[c.values[v.key] for v in e] for c in st.cases], x, rtol=1e-15)
        assert yaml.safe_load(st.resolved_yaml())["correlation"] == corr


@pytest.mark.parametrize("corr,extra,where", [
    ([{"keys": ["a.b", "material.pg.alpha1_MPa"], "r": 0.3}], {},
     "correlation[0].keys[0]: expected a key of vary with a distribution, got 'a.b', a key vary does not sample"),
    ([{"keys": ["protocol.permeation.velocity_um_per_s", "material.pg.alpha1_MPa"], "r": 0.3}], {},
     "correlation[0].keys[0]: expected a key of vary with a distribution, got 'protocol.permeation.velocity_um_per_s', a grid axis"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.pg.alpha1_MPa"], "r": 0.3}], {},
     "correlation[0].keys: expected two different keys"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa"], "r": 0.3},
      {"keys": ["material.col.mu_MPa", "material.pg.alpha1_MPa"], "r": 0.2}], {},
     "correlation[1].keys: expected each pair of keys once"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa"], "r": 1.0}], {}, "correlation[0].r: expected a number < 1, got 1.0"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa"], "r": 0.3, "rr": 0.3}], {},
     "correlation[0].rr: expected one of keys, r (did you mean r?), got an unknown key"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa", "material.col.delta_MPa"], "r": 0.3}], {},
     "correlation[0].keys: expected at most 2 item(s)"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa"], "r": 0.9},
      {"keys": ["material.pg.alpha1_MPa", "material.col.delta_MPa"], "r": 0.9},
      {"keys": ["material.col.mu_MPa", "material.col.delta_MPa"], "r": -0.9}], {},
     "correlation: expected a positive definite correlation matrix"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa"], "r": 0.3}], {"design": "latin_hypercube", "samples": 3},
     "samples: expected more samples than the 3 sampled keys for a correlated latin_hypercube"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa"], "r": 0.3}], {"design": "saltelli", "samples": 4},
     "correlation: expected no correlation with design saltelli"),
    ([{"keys": ["material.pg.alpha1_MPa", "material.col.mu_MPa"], "r": 0.3}], {"design": "grid", "samples": None},
     "correlation: expected no correlation with design grid"),
])
def test_bad_correlation_is_one_line_exit_2_nothing_written(corr, extra, where, tmp_path):
    from cgfem_cli.main import cli

    sampled = [{"key": k, "distribution": "lognormal", "mean": m, "cv": 0.2}
               for k, m in (("material.pg.alpha1_MPa", 0.046), ("material.col.mu_MPa", 0.11), ("material.col.delta_MPa", 0.53))]
    vary = ([{"key": "protocol.permeation.velocity_um_per_s", "values": [0.3, 0.4]}]
            + ([] if extra.get("design") == "grid" else sampled))
    if extra.get("design") == "grid":
        vary.append({"key": "material.pg.alpha1_MPa", "values": [0.04, 0.05]})
    if extra.get("design") == "saltelli":
        vary = sampled
    data = {k: v for k, v in {**_spec(vary, samples=4, correlation=corr), **extra}.items() if v is not None}
    msgs = _error(data)
    assert len(msgs) == 1 and msgs[0].startswith(where), msgs
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["study", str(path), "--out", str(out)])
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and lines[0] == f"error: {msgs[0]}", res.output
    assert not out.exists()


def test_studies_without_the_new_keys_are_unchanged():
    """The shipped studies give the same cases as the independent draws (no correlation section)."""
    st = load_study(CONFIGS / "study_power_shear.yaml", samples=5)
    assert st.kind == "variability" and st.from_fit is None
    resolved = yaml.safe_load(st.resolved_yaml())      # as before the new keys (a --resume still matches)
    assert "kind" not in resolved and "correlation" not in resolved and "from_fit" not in resolved
    from cgfem.config.keys import bounds
    from cgfem.study.spec import _dist

    sampled = [e for e in st.spec.vary if e.distribution]
    x = sample_values([_dist(e, bounds(e.key)) for e in sampled], "monte_carlo", 5, st.spec.seed)
    np.testing.assert_array_equal([[c.values[e.key] for e in sampled] for c in st.cases], x)
