"""Pilot experiments: PILOT.csv, `cgfem fit PILOT.csv`, `cgfem power --pilot` (n_upper, assurance) and the
paired day-vs-day-0 test of daily measures.

Synthetic pilots are made by cgfem itself: every disk is its own run with per-disk draws of the growth
rates, plus assay noise; the fit of the specimen means must return the population rates within 3
standard errors (several seeds). The power numbers are checked against computations written here
from the definitions (noncentral-t roots, chi-square quantiles by root finding, means of powers).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner
from scipy import optimize, stats

from cgfem.config.keys import set_value
from cgfem.fit.pilot import PILOT_COLUMNS, load_pilot
from cgfem_cli.main import cli
from support import small_config

ROOT = Path(__file__).resolve().parents[1]
STIM = ("protocol.growth.rates_percent_per_day.stimulated.pg",
        "protocol.growth.rates_percent_per_day.stimulated.col")
TRUTH = (4.6, 0.8)


def _cfg(days=4):
    # 0.35 um/s: well inside the small specimen's flux capacity (every element above the 0.25 um/s threshold)
    return small_config({"protocol": {"growth": {"days": days, "trigger": {"kind": "permeation_velocity"}},
                                      "permeation": {"velocity_um_per_s": 0.35}},
                         "output": {"vtu": False, "figures": False}}, n_thickness=6, n_radial=2, kind="axisymmetric")


def write_pilot(path: Path, rows, header=PILOT_COLUMNS, comment: str | None = None) -> Path:
    with open(path, "w", newline="") as f:
        if comment:
            f.write(f"# {comment}\n")
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in r])
    return path


def _one_error_line(res):
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), res.output
    return lines[0]


# ================================================================================ synthetic pilots by cgfem
def synthetic_pilot(cfg, seed, n_disks=8, cv_rate=0.10, noise=0.02, day=3):
    """Disks on day 0 and day `day`: each grown disk one run with its own rates (normal, CV `cv_rate`
    around TRUTH), GAG/WWI and COL/WWI of the whole disk (slice total) with a normal assay error of
    `noise` x the value. (The day-0 values do not depend on the rates: one run.)"""
    import cgfem
    from cgfem.config import load_config_dict
    from cgfem.evaluation import table_value

    rng = np.random.default_rng(seed)

    def values(rates, d):
        data = cfg.model_dump()
        data["postgrowth"]["days"] = [d]
        data["protocol"]["growth"]["days"] = d
        for k, v in zip(STIM, rates):
            set_value(data, k, float(v))
        r = cgfem.evaluate(load_config_dict(data))
        assert r.status == "done", r.reason
        return {m: table_value(r, "slices", d, m, "total") for m in ("gag_per_wwi", "col_per_wwi")}

    rows = []
    day0 = values(TRUTH, 0)
    for d in (0, day):
        for k in range(n_disks):
            rates = np.array(TRUTH) * (1 + cv_rate * rng.standard_normal(2))
            v = day0 if d == 0 else values(rates, d)
            for m, x in v.items():
                rows.append((f"disk{d}-{k}", d, m, "total", float(x * (1 + noise * rng.standard_normal()))))
    return rows


@pytest.fixture(scope="module")
def recovery(tmp_path_factory):
    """Three synthetic pilots (seeds 1-3, 8 disks on day 0 and 8 on day 3): two fitted with cgfem.fit.fit,
    the third through the command. (The whole-disk GAG/WWI and COL/WWI depend on the PG and the COL rate
    alone and the disks' rates are drawn independently, so treating the targets as independent is right
    here and the standard errors are honest; each SE rests on an SD of 8 disks.)"""
    from cgfem.fit import fit

    tmp = tmp_path_factory.mktemp("pilot_fit")
    cfg = _cfg(days=3)
    cfgfile = tmp / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(json.loads(cfg.model_dump_json())))
    out = []
    for seed in (1, 2, 3):
        path = write_pilot(tmp / f"pilot{seed}.csv", synthetic_pilot(cfg, seed), comment="synthetic (tests)")
        if seed < 3:
            pilot = load_pilot(path, cfg)
            res = fit(cfg, pilot.targets(), list(STIM))
            out.append((seed, path, res.estimate, res.standard_error, None))
        else:
            folder = tmp / "fit3"
            args = ["fit", str(path), str(cfgfile), "--out", str(folder), "-q"]
            for k in STIM:
                args += ["--param", k]
            r = CliRunner().invoke(cli, args)
            assert r.exit_code == 0, r.output
            info = json.loads((folder / "fit.json").read_text())
            est = np.array([p["estimate"] for p in info["parameters"]])
            se = np.array([p["standard_error"] for p in info["parameters"]])
            out.append((seed, path, est, se, folder))
    return cfg, out


def test_pilot_fit_recovers_the_population_rates_within_three_standard_errors(recovery):
    cfg, results = recovery
    for seed, _path, est, se, _ in results:
        for k, t, e, s in zip(STIM, TRUTH, est, se):
            assert np.isfinite(s) and 0 < s < 0.5 * t, (seed, k, s)
            assert abs(e - t) <= 3 * s, (seed, k, e, t, s)


def test_pilot_fit_json_records_groups_pooled_cvs_and_covariance(recovery):
    """fit.json: n, mean and SD of every (measure, slice, day) and CV_p / df of every (measure, slice)
    equal a direct numpy computation on the same rows (1e-12); the covariance is D R D of the SEs
    and correlations; the targets are the means with sd = SD / sqrt(n); fit.png is written."""
    cfg, results = recovery
    _seed, path, est, se, folder = results[-1]
    info = json.loads((folder / "fit.json").read_text())
    df = pd.read_csv(path, comment="#")
    assert info["pilot"]["specimens"] == df["specimen"].nunique() and info["pilot"]["rows"] == len(df)
    for g in info["pilot"]["groups"]:
        v = df[(df.measure == g["measure"]) & (df.slice == g["slice"]) & (df.day == g["day"])]["value"].to_numpy()
        assert g["n"] == v.size
        assert g["mean"] == pytest.approx(v.mean(), rel=1e-12, abs=0)
        assert g["sd"] == pytest.approx(v.std(ddof=1), rel=1e-12, abs=0)
    for p in info["pilot"]["pooled_cv"]:
        sub = df[(df.measure == p["measure"]) & (df.slice == p["slice"])]
        num = den = 0.0
        for _, g in sub.groupby("day"):
            v = g["value"].to_numpy()
            num += (v.size - 1) * (v.std(ddof=1) / v.mean()) ** 2
            den += v.size - 1
        assert p["df"] == den and p["cv_p"] == pytest.approx(math.sqrt(num / den), rel=1e-12, abs=0)
    res = pd.read_csv(folder / "residuals.csv")
    for _, r in res.iterrows():
        v = df[(df.measure == r.measure) & (df.day == r.day)]["value"].to_numpy()
        assert r.value == pytest.approx(v.mean(), rel=1e-9) and r.sd == pytest.approx(v.std(ddof=1) / math.sqrt(v.size), rel=1e-9)
    cov = np.array(info["covariance"]["matrix"], dtype=float)
    R = np.array(info["correlation"]["matrix"], dtype=float)
    np.testing.assert_allclose(cov, np.outer(se, se) * R, rtol=1e-12, atol=1e-300)
    assert (folder / "fit.png").stat().st_size > 1000


def test_pooled_cv_and_paired_sds_equal_numpy(tmp_path):
    """Unequal n per day, several measures and slices, a daily measure on the same disks over days:
    CV_p, df and the within-disk difference SDs equal a direct numpy computation to 1e-12; a day whose
    mean is indistinguishable from zero is left out of CV_p and keeps its SD."""
    rng = np.random.default_rng(11)
    rows = []
    for day, n in ((0, 4), (6, 3), (12, 5)):
        for k in range(n):
            spec = f"d{day}-{k}"
            base = rng.normal(1.0, 0.15)
            for sl, f in (("S", 1.0), ("M", 1.05), ("D", 1.2), ("total", 1.08)):
                rows.append((spec, day, "gag_per_wwi", sl, 0.03 * base * f * (1 + 0.03 * day) * rng.normal(1, 0.04)))
            rows.append((spec, day, "edge_lift_um", "", (0.0 if day == 0 else 3.0 * day) + rng.normal(0, 4.0)))
    for k in range(4):                                    # the day-12 disks in the bioreactor
        p0 = rng.normal(0.3, 0.05)
        for day in (0, 6, 12):
            rows.append((f"d12-{k}", day, "pressure_drop_MPa", "", p0 * (1 + 0.04 * day) + rng.normal(0, 0.01)))
    path = write_pilot(tmp_path / "p.csv", rows)
    pilot = load_pilot(path, _cfg(days=12))
    df = pd.DataFrame(rows, columns=PILOT_COLUMNS).fillna("")
    t975 = lambda n: stats.t.ppf(0.975, n - 1)  # noqa: E731
    for (measure, sl), sub in df.groupby(["measure", "slice"]):
        table = "slices" if sl else ("daily" if measure == "pressure_drop_MPa" else "release")
        p = pilot.pooled()[(table, measure, sl)]
        num = den = 0.0
        zero = {}
        for day, g in sub.groupby("day"):
            v = g["value"].to_numpy(dtype=float)
            if abs(v.mean()) <= t975(v.size) * v.std(ddof=1) / math.sqrt(v.size):
                zero[int(day)] = v.std(ddof=1)
                continue
            num += (v.size - 1) * (v.std(ddof=1) / v.mean()) ** 2
            den += v.size - 1
        assert p.df == den and p.cv == pytest.approx(math.sqrt(num / den), rel=1e-12, abs=0)
        assert p.zero_mean_days.keys() == zero.keys()
        for d in zero:
            assert p.zero_mean_days[d] == pytest.approx(zero[d], rel=1e-12)
    assert 0 in pilot.pooled()[("release", "edge_lift_um", "")].zero_mean_days
    # D - S of the same disks per day, pooled; day d - day 0 of the same disks, pooled over d = 6, 12
    w = df[df.measure == "gag_per_wwi"].pivot_table(index=["specimen", "day"], columns="slice", values="value")
    diff = (w["D"] - w["S"]).reset_index()
    ss = sum((len(g) - 1) * g[0].var(ddof=1) for _, g in diff.groupby("day"))
    dfd = sum(len(g) - 1 for _, g in diff.groupby("day"))
    q = pilot.paired()[("drain_vs_supply", "slices.D.gag_per_wwi")]
    assert q.df == dfd and q.sd == pytest.approx(math.sqrt(ss / dfd), rel=1e-12)
    pd_ = df[df.measure == "pressure_drop_MPa"].pivot_table(index="specimen", columns="day", values="value")
    d6, d12 = (pd_[6] - pd_[0]).to_numpy(), (pd_[12] - pd_[0]).to_numpy()
    q = pilot.paired()[("day_vs_day0", "daily.pressure_drop_MPa")]
    assert q.df == 6 and q.sd == pytest.approx(math.sqrt((3 * d6.var(ddof=1) + 3 * d12.var(ddof=1)) / 6), rel=1e-12)
    # targets: mean and SE of the mean; a comment line and blank lines are skipped, lines keep their numbers
    t = {(m.measure, m.slice, m.day): m for m in pilot.targets()}
    v = df[(df.measure == "gag_per_wwi") & (df.slice == "D") & (df.day == 6)]["value"].to_numpy(dtype=float)
    m = t[("gag_per_wwi", "D", 6)]
    assert m.value == pytest.approx(v.mean(), rel=1e-14) and m.sd == pytest.approx(v.std(ddof=1) / math.sqrt(3), rel=1e-14)


# ================================================================================ bad pilot input
HEAD = "specimen,day,measure,slice,value\n"
OK = "a,0,gag_per_wwi,total,0.03\nb,0,gag_per_wwi,total,0.031\n"


@pytest.mark.parametrize("text,where", [
    ("day,measure,slice,value,specimen\n", "no data rows"),
    ("specimen,day,measure,value\na,0,gag_per_wwi,0.03\n", "missing column(s) slice"),
    (HEAD + ",0,gag_per_wwi,total,0.03\n" + OK, "line 2: specimen: expected a label"),
    (HEAD + OK + "c,x,gag_per_wwi,total,0.03\n", "line 4: day: expected an integer day"),
    (HEAD + OK + "c,9,gag_per_wwi,total,0.03\n", "line 4: day: expected a simulated day in 0..protocol.growth.days = 4"),
    (HEAD + OK + "c,0,gag_per_ww,total,0.03\n", "line 4: measure: expected"),
    (HEAD + OK + "c,0,gag_per_wwi,X,0.03\n", "line 4: slice: expected one of S, M, D, total"),
    (HEAD + OK + "c,0,gag_per_wwi,total,nan\n", "line 4: value: expected a finite number"),
    (HEAD + OK + "c,0,gag_per_wwi,total,inf\n", "line 4: value: expected a finite number"),
    (HEAD + OK + "c,0,gag_per_wwi,total,abc\n", "line 4: value: expected a number"),
    (HEAD + OK + "b,0,gag_per_wwi,total,0.032\n", "line 4: specimen: expected one value of gag_per_wwi total on day 0 per disk"),
    (HEAD + OK + "a,4,col_per_wwi,total,0.09\nb,4,col_per_wwi,total,0.091\n",
     "line 4: day: expected the destructive (slices, release) measures of disk 'a' on one day, got day 4 here and day 0 on line 2"),
    (HEAD + OK + "a,3,pressure_drop_MPa,,0.3\nb,3,pressure_drop_MPa,,0.31\n",
     "line 4: day: expected no measure of disk 'a' after its destructive measures on day 0"),
    (HEAD + OK + "c,4,gag_per_wwi,total,0.04\n", "line 4: specimen: expected at least 2 disks for each (day, measure, slice), got 1"),
    (HEAD + "a,0,gag_per_wwi,total,0.03\nb,0,gag_per_wwi,total,0.03\n", "line 2: value: expected values that differ"),
])
def test_bad_pilot_is_one_line_exit_2_nothing_written(text, where, tmp_path):
    """The same one line from `cgfem fit` and from `cgfem power --pilot`, exit 2, nothing written."""
    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(json.loads(_cfg().model_dump_json())))
    pilot = tmp_path / "pilot.csv"
    pilot.write_text(text)
    out = tmp_path / "out"
    line = _one_error_line(CliRunner().invoke(cli, ["fit", str(pilot), str(cfgfile), "--param", STIM[0], "--out", str(out)]))
    assert where in line and str(pilot) in line, line
    assert not out.exists()
    study = _synthetic_study_folder(tmp_path / "study", _cfg(), kind="variability")
    before = sorted(p.name for p in study.iterdir())
    line2 = _one_error_line(CliRunner().invoke(cli, ["power", str(study), "--pilot", str(pilot)]))
    assert line2 == line
    assert sorted(p.name for p in study.iterdir()) == before


def test_pilot_spread_on_zero_mean_days():
    """A day whose pilot mean is indistinguishable from zero keeps its own SD; an outcome without any
    day of nonzero mean has no CV and its pooled SD applies on every day (with the 80 % upper limit)."""
    from cgfem.study.power import PilotSpreads, sd_upper

    sp = PilotSpreads({"release.edge_lift_um": (float("nan"), 0, {0: (12.0, 3), 12: (30.0, 5)}),
                       "slices.total.gag_per_wwi": (0.2, 6, {0: (0.004, 3)})}, {})
    pooled = math.sqrt((3 * 12.0 ** 2 + 5 * 30.0 ** 2) / 8)
    for day in (0, 6, 12):
        assert sp.spread("release.edge_lift_um", day) == ("sd", pytest.approx(pooled, rel=1e-14), 8)
        assert float(sp.sd("release.edge_lift_um", day, 40.0)) == pytest.approx(pooled, rel=1e-14)
    assert float(sp.sd("release.edge_lift_um", 6, 40.0, upper=True)) == pytest.approx(
        pooled * math.sqrt(8 / _chi2_quantile(0.2, 8)), rel=1e-9)
    assert sp.spread("slices.total.gag_per_wwi", 0) == ("sd", 0.004, 3)
    assert sp.spread("slices.total.gag_per_wwi", 6) == ("cv", 0.2, 6)
    np.testing.assert_allclose(sp.sd("slices.total.gag_per_wwi", 6, np.array([0.03, -0.04])), [0.006, 0.008])
    assert sp.sd("release.height_mm", 6, 0.3) is None and sd_upper(1.0, 8) > 1.0


def test_fit_measure_option_selects_rows_and_names_a_missing_measure(tmp_path):
    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(json.loads(_cfg().model_dump_json())))
    pilot = write_pilot(tmp_path / "p.csv", [("a", 0, "gag_per_wwi", "total", 0.03), ("b", 0, "gag_per_wwi", "total", 0.031)])
    out = tmp_path / "o"
    line = _one_error_line(CliRunner().invoke(cli, ["fit", str(pilot), str(cfgfile), "--param", STIM[0],
                                                    "--measure", "col_per_wwi", "--out", str(out)]))
    assert "--measure col_per_wwi: expected a measure of" in line and "gag_per_wwi" in line
    assert not out.exists()


def test_shipped_pilot_example_is_labelled_synthetic_and_valid():
    """configs/pilot_shear_example.csv: a comment says it is synthetic and names its script; 4 disks on
    day 0 and 4 on day 12, every one with the slices, release and CC measures; valid for paper_shear."""
    from cgfem.config import load_config

    path = ROOT / "configs" / "pilot_shear_example.csv"
    head = path.read_text().splitlines()[0]
    assert head.startswith("# SYNTHETIC") and "configs/make_pilot_example.py" in head
    assert (ROOT / "configs" / "make_pilot_example.py").is_file()
    pilot = load_pilot(path, load_config(ROOT / "configs" / "paper_shear.yaml"))
    days = {}
    for r in pilot.rows:
        if r.table != "daily":
            days.setdefault(r.specimen, set()).add(r.day)
    assert sorted(len([s for s, d in days.items() if d == {day}]) for day in (0, 12)) == [4, 4]
    measures = {(g.measure, g.slice) for g in pilot.groups.values()}
    for m in (("gag_per_wwi", "D"), ("col_per_wwi", "S"), ("H_A_30_MPa", "total"), ("diameter_mm", ""),
              ("edge_lift_um", ""), ("pressure_drop_MPa", "")):
        assert m in measures, m


# ================================================================================ power with pilot spreads
def _synthetic_study_folder(folder: Path, cfg, kind="parameter_uncertainty", n_cases=40, seed=5, spread=0.05):
    """study.csv of cases whose day-12 means follow drawn rates (a parameter-uncertainty study: each case
    one parameter set) and study.resolved.yaml with the base config."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    r = rng.normal(0.025, spread * 0.025, n_cases)
    g0 = np.full(n_cases, 0.030)
    rows = {"case": [f"case_{i:04d}" for i in range(n_cases)], "status": ["done"] * n_cases}
    rows["day0.slices.total.gag_per_wwi"] = g0
    rows["day12.slices.total.gag_per_wwi"] = g0 * (1 + r) ** 12
    rows["day0.slices.S.gag_per_wwi"] = g0
    rows["day0.slices.D.gag_per_wwi"] = g0
    rows["day12.slices.S.gag_per_wwi"] = g0 * (1 + r) ** 12
    rows["day12.slices.D.gag_per_wwi"] = g0 * (1 + 1.2 * r) ** 12
    rows["day0.daily.pressure_drop_MPa"] = np.full(n_cases, 0.3)
    rows["day12.daily.pressure_drop_MPa"] = 0.3 * (1 + 0.8 * r) ** 12
    pd.DataFrame(rows).to_csv(folder / "study.csv", index=False)
    (folder / "study.resolved.yaml").write_text(yaml.safe_dump(
        {"name": "s", "kind": kind, "power": {"alpha": 0.05, "power": 0.8, "n_max": 30},
         "base_config": json.loads(cfg.model_dump_json())}))
    return folder


def _pilot_rows(seed=3, n=4):
    rng = np.random.default_rng(seed)
    rows = []
    for day in (0, 12):
        for k in range(n):
            spec = f"d{day}-{k}"
            g = 0.03 * (1.34 if day else 1.0) * rng.normal(1, 0.12)
            rows += [(spec, day, "gag_per_wwi", "total", g), (spec, day, "gag_per_wwi", "S", g * rng.normal(1, 0.03)),
                     (spec, day, "gag_per_wwi", "D", g * rng.normal(1.05, 0.03))]
    for k in range(n):
        p0 = rng.normal(0.3, 0.06)
        rows += [(f"d12-{k}", 0, "pressure_drop_MPa", "", p0), (f"d12-{k}", 12, "pressure_drop_MPa", "", p0 * rng.normal(1.3, 0.05))]
    return rows


def _power_ind(n, delta, sa, sb, alpha=0.05):
    """Two-sided two-sample t-test power, pooled df = 2n - 2, ncp = delta / sqrt((sa^2 + sb^2) / n)."""
    df = 2 * n - 2
    crit = stats.t.isf(alpha / 2, df)
    nc = abs(delta) / math.sqrt((sa ** 2 + sb ** 2) / n)
    lower = stats.nct(df, nc).cdf(-crit)
    return stats.nct(df, nc).sf(crit) + (0.0 if math.isnan(lower) else lower)


def _paired_ind(n, delta, sd, alpha=0.05):
    crit = stats.t.isf(alpha / 2, n - 1)
    nc = abs(delta) * math.sqrt(n) / sd
    lower = stats.nct(n - 1, nc).cdf(-crit)
    return stats.nct(n - 1, nc).sf(crit) + (0.0 if math.isnan(lower) else lower)


def _n_root(f, target=0.8, hi=400.0):
    """The smallest integer n >= 2 above the continuous root of f(n) = target (brentq on a real n)."""
    if f(2.0) >= target:
        return 2
    return math.ceil(optimize.brentq(lambda n: f(n) - target, 2.0, hi) - 1e-9)


def _chi2_quantile(p, df):
    """The p-quantile of chi-square(df) by root finding on the regularised lower incomplete gamma."""
    from scipy.special import gammainc

    return optimize.brentq(lambda x: gammainc(df / 2, x / 2) - p, 1e-12, 10 * df + 100, xtol=1e-14)


def test_power_with_pilot_spreads_equals_independent_computations(tmp_path):
    """n_per_group (CV_p x model means), n_upper (CV_p sqrt(df / chi2_0.20)), assurance (mean over the
    cases of the power at n, each case's SDs CV_p x its own means) and n_assurance equal independent
    computations (+-1 specimen, 0.005); paired D - S and day 12 - day 0 take the pilot's SDs of
    within-disk differences."""
    from cgfem.study.power_run import run_power

    cfg = _cfg(days=12)
    study = _synthetic_study_folder(tmp_path / "s", cfg)
    pilot_path = write_pilot(tmp_path / "p.csv", _pilot_rows())
    table, _, _, opt = run_power(study, pilot=pilot_path, figures=False)
    assert opt.uncertainty
    df = pd.read_csv(study / "study.csv")
    pilot = load_pilot(pilot_path, cfg)
    cv = {p.outcome: (p.cv, p.df) for p in pilot.pooled().values()}
    c, dof = cv["slices.total.gag_per_wwi"]
    r = table[(table.outcome == "slices.total.gag_per_wwi") & (table.comparison == "day_vs_day0") & (table.day == 12)].iloc[0]
    a, b = df["day0.slices.total.gag_per_wwi"].to_numpy(), df["day12.slices.total.gag_per_wwi"].to_numpy()
    ma, mb = a.mean(), b.mean()
    assert r.sd_source == "pilot" and r.cv_pilot == pytest.approx(c, rel=1e-12) and r.df_pilot == dof
    assert r.sd_a == pytest.approx(c * ma, rel=1e-12) and r.sd_b == pytest.approx(c * mb, rel=1e-12) and r.measurement_sd == 0
    n = _n_root(lambda n: _power_ind(n, mb - ma, c * ma, c * mb))
    assert abs(int(r.n_per_group) - n) <= 1
    cu = c * math.sqrt(dof / _chi2_quantile(0.20, dof))
    nu = _n_root(lambda n: _power_ind(n, mb - ma, cu * ma, cu * mb))
    assert abs(int(r.n_upper) - nu) <= 1 and int(r.n_upper) >= int(r.n_per_group)
    ass = np.mean([_power_ind(int(r.n_per_group), y - x, c * x, c * y) for x, y in zip(a, b)])
    assert abs(r.assurance - ass) <= 0.005
    n_ass = next(m for m in range(2, 31) if np.mean([_power_ind(m, y - x, c * x, c * y) for x, y in zip(a, b)]) >= 0.8)
    assert abs(int(r.n_assurance) - n_ass) <= 1
    # paired D - S: the pilot's pooled SD of within-disk differences
    q = pilot.paired()[("drain_vs_supply", "slices.D.gag_per_wwi")]
    r = table[(table.outcome == "slices.D.gag_per_wwi") & (table.comparison == "drain_vs_supply_paired") & (table.day == 12)].iloc[0]
    d = df["day12.slices.D.gag_per_wwi"].to_numpy() - df["day12.slices.S.gag_per_wwi"].to_numpy()
    assert r.sd_source == "pilot" and r.sd_diff == pytest.approx(q.sd, rel=1e-12) and r.df_pilot == q.df
    assert abs(int(r.n_per_group) - _n_root(lambda n: _paired_ind(n, d.mean(), q.sd))) <= 1
    su = q.sd * math.sqrt(q.df / _chi2_quantile(0.20, q.df))
    assert abs(int(r.n_upper) - _n_root(lambda n: _paired_ind(n, d.mean(), su))) <= 1
    assert abs(r.assurance - np.mean([_paired_ind(int(r.n_per_group), x, q.sd) for x in d])) <= 0.005
    # the pressure drop, read on the same disks: day 12 - day 0 paired, the pilot's SD of the differences
    q = pilot.paired()[("day_vs_day0", "daily.pressure_drop_MPa")]
    r = table[(table.outcome == "daily.pressure_drop_MPa") & (table.comparison == "day_vs_day0_paired")].iloc[0]
    d = df["day12.daily.pressure_drop_MPa"].to_numpy() - df["day0.daily.pressure_drop_MPa"].to_numpy()
    assert r.sd_source == "pilot" and r.sd_diff == pytest.approx(q.sd, rel=1e-12) and r.df_pilot == q.df == 3
    assert abs(int(r.n_per_group) - _n_root(lambda n: _paired_ind(n, d.mean(), q.sd))) <= 1
    # outcomes the pilot did not measure keep the model SD (and no pilot columns)
    r = table[table.comparison == "drain_vs_supply"].iloc[0]
    assert r.sd_source == "pilot"                   # S and D both measured
    other = table[table.outcome == "slices.S.gag_per_wwi"]
    assert len(other) and (other.sd_source == "pilot").all()


def test_assurance_tends_to_the_point_estimate_power_as_the_fit_covariance_shrinks(tmp_path):
    """Cases drawn (cgfem.study.from_fit) from N(r0, (eps se)^2) for eps -> 0: the assurance at the
    point estimate's n approaches the point estimate's power at that n."""
    from cgfem.study.from_fit import FitDraws
    from cgfem.study.power import PilotSpreads, PowerOptions, power_table, power_two_sample

    cv = 0.12
    spreads = PilotSpreads({"slices.total.gag_per_wwi": (cv, 6, {})}, {})
    point = 0.03 * (1 + 0.025) ** 12
    gaps = []
    for eps in (1.0, 0.1, 0.01, 0.001):
        fd = FitDraws(tmp_path, "vary[0]", ["rate"], np.array([2.5]), np.array([[(eps * 0.8) ** 2]]), {},
                      np.array([-100.0]), np.array([np.inf]), np.array([True]), np.array([False]), "test")
        r = fd.draw(200, seed=4)[:, 0] / 100
        df = pd.DataFrame({"case": range(200), "status": "done", "day0.slices.total.gag_per_wwi": 0.03,
                           "day12.slices.total.gag_per_wwi": 0.03 * (1 + r) ** 12})
        t = power_table(df, opt=PowerOptions(pilot=spreads, uncertainty=True))
        row = t[(t.comparison == "day_vs_day0")].iloc[0]
        p_point = float(power_two_sample(int(row.n_per_group), point - 0.03, cv * 0.03, cv * point, 0.05))
        gaps.append(abs(row.assurance - p_point))
    assert gaps[-1] < 1e-3 and gaps[-1] < gaps[1] < gaps[0], gaps


def test_assurance_is_empty_for_a_study_of_specimens_and_n_upper_is_not(tmp_path):
    from cgfem.study.power_run import run_power

    study = _synthetic_study_folder(tmp_path / "s", _cfg(days=12), kind="variability")
    table, *_ = run_power(study, pilot=write_pilot(tmp_path / "p.csv", _pilot_rows()), figures=False)
    pilot_rows = table[table.sd_source == "pilot"]
    assert len(pilot_rows) and pilot_rows.assurance.isna().all() and pilot_rows.n_assurance.isna().all()
    assert pilot_rows.n_upper.notna().any()
    # without --pilot: every row from the model, the pilot columns empty
    table, *_ = run_power(study, figures=False)
    assert (table.sd_source == "model").all() and table.cv_pilot.isna().all() and table.n_upper.isna().all()


def test_daily_measure_day_vs_day0_is_paired_with_the_measurement_error_of_each_reading():
    """day_vs_day0_paired of a daily measure: sd^2 = var(x_d - x_0) over the cases + 2 s_meas^2 and the
    one-sample noncentral t (df = n - 1); the slices outcomes get no such row."""
    from cgfem.study.power import PowerOptions, power_table

    rng = np.random.default_rng(2)
    x0 = rng.normal(0.3, 0.06, 60)
    x6 = x0 * 1.2 + rng.normal(0, 0.01, 60)
    df = pd.DataFrame({"case": range(60), "status": "done", "day0.daily.pressure_drop_MPa": x0,
                       "day6.daily.pressure_drop_MPa": x6, "day0.slices.total.gag_per_wwi": 0.03,
                       "day6.slices.total.gag_per_wwi": rng.normal(0.035, 0.003, 60)})
    t = power_table(df, opt=PowerOptions(measurement_sd={}))
    r = t[t.comparison == "day_vs_day0_paired"]
    assert list(r.outcome) == ["daily.pressure_drop_MPa"]
    r = r.iloc[0]
    meas = 0.02 * x0.mean()                              # the default 2 % of the group-a mean
    sd = math.sqrt(np.var(x6 - x0, ddof=1) + 2 * meas ** 2)
    assert r.sd_diff == pytest.approx(np.std(x6 - x0, ddof=1), rel=1e-12) and r.measurement_sd == pytest.approx(meas)
    assert abs(int(r.n_per_group) - _n_root(lambda n: _paired_ind(n, (x6 - x0).mean(), sd))) <= 1
    unpaired = t[(t.comparison == "day_vs_day0") & (t.outcome == "daily.pressure_drop_MPa")].iloc[0]
    assert int(r.n_per_group) < int(unpaired.n_per_group)      # the disk-to-disk spread cancels


def test_cli_power_with_pilot_prints_n_upper_and_assurance(tmp_path):
    study = _synthetic_study_folder(tmp_path / "s", _cfg(days=12))
    res = CliRunner().invoke(cli, ["power", str(study), "--pilot", str(write_pilot(tmp_path / "p.csv", _pilot_rows())),
                                   "--no-figures"])
    assert res.exit_code == 0, res.output
    assert "n_upper = " in res.output and "n_assurance = " in res.output and "(pilot SD)" in res.output
    t = pd.read_csv(study / "power.csv")
    for col in ("sd_source", "cv_pilot", "df_pilot", "n_upper", "assurance", "n_assurance"):
        assert col in t.columns


def test_cli_power_bad_pilot_arguments_are_one_line_exit_2_nothing_written(tmp_path):
    """No such pilot file; a DATA.csv instead of a pilot; a study folder without its base config."""
    study = _synthetic_study_folder(tmp_path / "s", _cfg(days=12))
    data = tmp_path / "data.csv"
    data.write_text("day,measure,slice,value,sd\n12,gag_per_wwi,total,0.03,0.001\n")
    cases = [([str(tmp_path / "none.csv")], "no such pilot file"),
             ([str(data)], "missing column(s) specimen")]
    for args, where in cases:
        line = _one_error_line(CliRunner().invoke(cli, ["power", str(study), "--pilot", *args]))
        assert where in line, line
        assert not (study / "power.csv").exists()
    resolved = yaml.safe_load((study / "study.resolved.yaml").read_text())
    del resolved["base_config"]
    (study / "study.resolved.yaml").write_text(yaml.safe_dump(resolved))
    line = _one_error_line(CliRunner().invoke(cli, ["power", str(study), "--pilot",
                                                    str(write_pilot(tmp_path / "p.csv", _pilot_rows()))]))
    assert "study.resolved.yaml: expected the study's base_config" in line
    assert not (study / "power.csv").exists()


@pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")
def test_pilot_to_main_experiment_end_to_end(recovery, tmp_path):
    """The workflow of docs/guide-pilot.md on a tiny specimen: the fit of a pilot (fixture), a
    parameter-uncertainty study drawn from it (3 cases run), `cgfem power --pilot` with assurance."""
    from cgfem.study.execute import run_study
    from cgfem.study.spec import load_study

    cfg, results = recovery
    _seed, pilot_path, est, se, folder = results[-1]
    base = folder / "config.fitted.yaml"
    spec = {"name": "pu", "base": str(base), "set": {"postgrowth.days": [0, 3], "output.vtu": False},
            "design": "monte_carlo", "samples": 3, "seed": 1, "vary": [{"from_fit": str(folder)}]}
    path = tmp_path / "pu.yaml"
    path.write_text(yaml.safe_dump(spec))
    st = load_study(path)
    assert st.kind == "parameter_uncertainty"
    res = run_study(st, tmp_path / "pu", workers=1, log=lambda m: None)
    assert res.done == 3
    out = CliRunner().invoke(cli, ["power", str(tmp_path / "pu"), "--pilot", str(pilot_path), "--no-figures"])
    assert out.exit_code == 0, out.output
    t = pd.read_csv(tmp_path / "pu" / "power.csv")
    r = t[(t.outcome == "slices.total.gag_per_wwi") & (t.comparison == "day_vs_day0")].iloc[0]
    assert r.sd_source == "pilot" and r.df_pilot == 14 and 0 < r.assurance <= 1 and r.n_upper >= r.n_per_group
    drawn = pd.read_csv(tmp_path / "pu" / "study.csv")[list(STIM)].to_numpy()
    assert np.all(np.abs(drawn - est) < 5 * se)
