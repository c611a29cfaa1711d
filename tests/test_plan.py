"""cgfem plan: Jacobians against closed forms, the optimal allocation against brute force,
identifiability, one-line errors for every key of the plan file, and the CLI end to end.

The model part runs one tiny plan on the permeation trigger (every element stimulated on every
day, so the growth is homogeneous): with the Eq. (18) Taylor increment (`increment: taylor`,
dt = 1 day, cgfem/growth/state.py growth_increments) every mass follows
m_d = m_0 (1 + c / 100)^d, c the stimulated rate of its constituent, so
dm_d / dc = m_0 d (1 + c / 100)^(d - 1) / 100 and the unstimulated rates never enter. The plan's
Jacobians are central differences with the relative step h = 1e-3 |c| (cgfem/plan/jacobian.py);
their truncation error here is h^2 (d - 1)(d - 2) / (6 (100 + c)^2) < 1e-8 relative.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from cgfem.errors import ConfigError, InputError, NumericalError
from cgfem.plan import design as dz
from cgfem.plan.jacobian import JacobianResult, derivative, plan_steps
from cgfem.plan.spec import load_plan, load_plan_dict
from cgfem_cli.main import cli

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
RATES = "protocol.growth.rates_percent_per_day"
U_PG, U_COL, S_PG, S_COL = (f"{RATES}.unstimulated.pg", f"{RATES}.unstimulated.col",
                            f"{RATES}.stimulated.pg", f"{RATES}.stimulated.col")
MASSES = ("gag_mg", "col_mg", "gag_per_wwi", "col_per_wwi")
# distributed leaves sockets of its scheduler to the garbage collector (ResourceWarning), not a test problem
pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")

TINY = {
    "name": "tiny_plan",
    "base": str(CONFIGS / "paper_permeation.yaml"),
    "set": {"mesh.kind": "axisymmetric", "mesh.n_thickness": 6, "mesh.n_radial": 2, "protocol.growth.days": 3},
    "estimate": [U_PG, U_COL, S_PG, S_COL],
    "candidate_days": [0, 1, 2, 3],
    "measures": ([{"measure": m, "slice": s, "sd": "5%"} for s in ("S", "total") for m in MASSES]
                 + [{"measure": "stimulated_fraction", "sd": 0.05}]),
    "specimens": 7,
    "fixed": {0: 2},
    "criterion": "D",
}


# ------------------------------------------------------------------------------ brute force
def brute_force(I_days, N, fixed, kind, theta=None, key=None):
    """(best value, allocation) over every allocation, by a plain loop; the criterion straight from
    the information: log det (max), sum Var_i / theta_i^2 (min), SE of `key` (min)."""
    K = len(I_days)
    best, best_n = None, None
    for n in _allocations(N, K):
        if any(a < f for a, f in zip(n, fixed)):
            continue
        v = crit_value(I_days, n, kind, theta, key)
        if best is None or better(v, best, kind):
            best, best_n = v, n
    return best, best_n


def _allocations(N, K):
    """Every K-tuple of integers >= 0 summing to N (recursively)."""
    if K == 1:
        yield (N,)
        return
    for a in range(N + 1):
        for rest in _allocations(N - a, K - 1):
            yield (a, *rest)


def crit_value(I_days, n, kind, theta=None, key=None):
    M = sum(a * I for a, I in zip(n, I_days))
    lam = np.linalg.eigvalsh(M)
    singular = not (lam[-1] > 0 and lam[0] > 1e-12 * lam[-1])
    if kind == "D":
        return -math.inf if singular else float(np.linalg.slogdet(M)[1])
    if singular:
        return math.inf
    C = np.linalg.inv(M)
    if kind == "A":
        return float(np.sum(np.diag(C) / np.asarray(theta) ** 2))
    return float(math.sqrt(C[key, key]))


def better(a, b, kind):
    return a > b if kind == "D" else a < b


def same_value(a, b, kind):
    if kind == "D":
        return abs(a - b) <= 1e-9 * max(1.0, abs(b))
    return abs(a - b) <= 1e-9 * abs(b)


def random_information(seed, K=5, M=3, p=3, zero_day0=True):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(K, M, p)) * np.linspace(0.3, 2.0, K)[:, None, None]
    if zero_day0:
        J[0] = 0.0                    # day-0 controls: no rate information (as in the model)
    return dz.day_information(J, np.ones((K, M)))


# ------------------------------------------------------------------------------ the model plan (one run)
def _plan_run(tmp, data: dict) -> dict:
    """`cgfem plan` of the plan `data` on one worker into tmp/out."""
    path = tmp / "plan.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp / "out"
    res = CliRunner().invoke(cli, ["plan", str(path), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "plan.json").read_text())
    return {"out": out, "output": res.output, "doc": doc, "csv": pd.read_csv(out / "plan.csv"),
            "plan": load_plan(path)}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    return _plan_run(tmp_path_factory.mktemp("plan"), TINY)


def _jac(doc):
    """values (K, M) and Jacobian (K, M, p) from plan.json."""
    keys = doc["keys"]
    values = np.array([[m["value"] for m in d["measures"]] for d in doc["days"]])
    J = np.array([[[m["jacobian"][k] for k in keys] for m in d["measures"]] for d in doc["days"]])
    return values, J


def test_permeation_jacobians_equal_the_closed_form(tiny_run):
    doc, plan = tiny_run["doc"], tiny_run["plan"]
    values, J = _jac(doc)
    days = np.array(doc["candidate_days"])
    labels = [(m["measure"], m["slice"]) for m in doc["measures"]]
    cfg = plan.cfg
    assert cfg.protocol.growth.increment == "taylor" and cfg.protocol.growth.dt_days == 1.0
    # homogeneous growth: every element stimulated on every day
    i_stim = labels.index(("stimulated_fraction", ""))
    assert np.all(values[:, i_stim] == 1.0)
    assert np.all(J[:, i_stim, :] == 0.0)
    rates = cfg.protocol.growth.rates_percent_per_day.stimulated
    comp = cfg.specimen.composition
    volume = math.pi * (cfg.specimen.diameter_mm / 2) ** 2 * cfg.specimen.height_mm
    m0_total = {"gag_mg": comp.gag.volume_fraction * comp.gag.true_density_mg_per_mm3 * volume,
                "col_mg": comp.col.volume_fraction * comp.col.true_density_mg_per_mm3 * volume}
    keys = doc["keys"]
    for j, (measure, sl) in enumerate(labels):
        if measure not in MASSES:
            continue
        c, key = (rates.pg, S_PG) if measure.startswith("gag") else (rates.col, S_COL)
        other = S_COL if key == S_PG else S_PG
        m0 = values[0, j]
        if sl == "total" and measure in m0_total:
            assert m0 == pytest.approx(m0_total[measure], rel=1e-9)         # the day-0 disk
        g = 1 + c / 100
        assert values[:, j] == pytest.approx(m0 * g ** days, rel=1e-9)
        exact = m0 * days * g ** np.maximum(days - 1, 0) / 100
        got = J[:, j, keys.index(key)]
        assert got[0] == 0.0
        np.testing.assert_allclose(got[1:], exact[1:], rtol=1e-4)
        for k in (U_PG, U_COL, other):                                     # no dependence at all
            assert np.all(np.abs(J[:, j, keys.index(k)]) <= 1e-12 * m0), (measure, sl, k)
    steps = {s["key"]: s for s in doc["differences"]["steps"]}
    assert steps[S_PG]["formula"] == "central" and steps[S_PG]["h"] == pytest.approx(1e-3 * rates.pg)


TAU = "protocol.growth.decay_days"
TINY_DECAY = {**TINY, "name": "tiny_decay_plan",
              "set": {**TINY["set"], "protocol.growth.rate_law": "time_decay", TAU: 5.0},
              "estimate": [S_PG, S_COL, TAU]}


@pytest.fixture(scope="module")
def decay_run(tmp_path_factory):
    return _plan_run(tmp_path_factory.mktemp("plan_decay"), TINY_DECAY)


def test_time_decay_jacobians_equal_the_closed_form(decay_run):
    """`rate_law: time_decay`, tau = 5 days, permeation trigger: m_d = m_0 prod_{t<d} (1 + c f_t / 100),
    f_t = exp(-t / tau), so d m_d / d c = m_d sum_{t<d} (f_t / 100) / (1 + c f_t / 100) and
    d m_d / d tau = m_d sum_{t<d} (c f_t t / (100 tau^2)) / (1 + c f_t / 100); the plan's central
    differences (h = 1e-3 c and 1e-3 tau) equal both to 1e-4 relative (day 1: no tau dependence, as
    increment 0 uses the table rate exactly)."""
    doc, plan = decay_run["doc"], decay_run["plan"]
    values, J = _jac(doc)
    days = np.array(doc["candidate_days"])
    labels = [(m["measure"], m["slice"]) for m in doc["measures"]]
    cfg = plan.cfg
    g = cfg.protocol.growth
    assert (g.rate_law, g.decay_days, g.increment, g.dt_days) == ("time_decay", 5.0, "taylor", 1.0)
    assert np.all(values[:, labels.index(("stimulated_fraction", ""))] == 1.0)
    keys, tau = doc["keys"], g.decay_days
    rates = g.rates_percent_per_day.stimulated
    for j, (measure, sl) in enumerate(labels):
        if measure not in MASSES:
            continue
        c, key = (rates.pg, S_PG) if measure.startswith("gag") else (rates.col, S_COL)
        other = S_COL if key == S_PG else S_PG
        m0 = values[0, j]
        for k, d in enumerate(days):
            t = np.arange(d)
            f = np.exp(-t / tau)
            md = m0 * np.prod(1 + c * f / 100)
            assert values[k, j] == pytest.approx(md, rel=1e-9), (measure, sl, d)
            dc = md * np.sum((f / 100) / (1 + c * f / 100))
            dtau = md * np.sum((c * f * t / (100 * tau ** 2)) / (1 + c * f / 100))
            got_c, got_tau = J[k, j, keys.index(key)], J[k, j, keys.index(TAU)]
            if d == 0:
                assert got_c == 0.0 and got_tau == 0.0
                continue
            assert got_c == pytest.approx(dc, rel=1e-4), (measure, sl, d)
            if d == 1:
                assert abs(got_tau) <= 1e-9 * abs(dc) * c / tau, (measure, sl, got_tau)
            else:
                assert got_tau == pytest.approx(dtau, rel=1e-4), (measure, sl, d, got_tau, dtau)
            assert abs(J[k, j, keys.index(other)]) <= 1e-12 * m0
    steps = {s["key"]: s for s in doc["differences"]["steps"]}
    assert steps[TAU]["formula"] == "central" and steps[TAU]["h"] == pytest.approx(1e-3 * tau)
    # with four harvest days both rates and tau are identifiable
    assert doc["identifiability"]["not_identifiable"] == [] and doc["identifiability"]["rank"] == 3


def test_unidentifiable_keys_are_named_and_get_no_standard_error(tiny_run):
    doc, table = tiny_run["doc"], tiny_run["csv"]
    ident = doc["identifiability"]
    assert ident["not_identifiable"] == [U_PG, U_COL]
    assert ident["rank"] == 2
    assert table[f"se.{U_PG}"].isna().all() and table[f"se.{U_COL}"].isna().all()
    assert np.isfinite(table[f"se.{S_PG}"]).all() and (table[f"se.{S_PG}"] > 0).all()
    for design in doc["designs"].values():
        assert design["standard_errors"][U_PG] is None and design["standard_errors"][U_COL] is None
    assert "not identifiable (no SE): " + ", ".join([U_PG, U_COL]) in tiny_run["output"]
    assert "rank 2 of 4" in doc["criterion"]["on"]


def test_cli_plan_table_and_the_optimum_beats_the_baselines(tiny_run):
    table, doc = tiny_run["csv"], tiny_run["doc"]
    keys = doc["keys"]
    assert list(table.columns) == ["design", "day", "n_specimens", *[f"se.{k}" for k in keys], "criterion"]
    assert list(dict.fromkeys(table["design"])) == ["optimal", "last_day", "equal"]   # no day 6 / 12: no paper
    assert any("design paper" in n for n in doc["notes"])
    for name, rows in table.groupby("design"):
        assert list(rows["day"]) == [0, 1, 2, 3]
        assert rows["n_specimens"].sum() == 7 and rows["n_specimens"].iloc[0] >= 2      # fixed controls
        assert rows["criterion"].nunique() == 1
    crit = table.groupby("design")["criterion"].first()
    assert (crit["optimal"] >= crit.drop("optimal") - 1e-12).all()                    # D: larger is better
    eq = table[table.design == "equal"]["n_specimens"].tolist()
    assert eq == [2, 1, 2, 2]              # 5 free disks: one per day, then the remainder on the latest days
    assert table[table.design == "last_day"]["n_specimens"].tolist() == [2, 0, 0, 5]
    assert (tiny_run["out"] / "plan.png").stat().st_size > 10_000
    for name in ("optimal", "last_day", "equal"):
        assert doc["designs"][name]["efficiency_vs_optimal"] <= 1 + 1e-12


def test_model_jacobians_allocation_matches_brute_force(tiny_run):
    """The chosen allocation on the model's Jacobians reaches the brute-force optimum, by
    enumeration and (limit lowered) by the exchange path, for D, A and se."""
    from cgfem.plan.compute import design_plan

    doc, plan = tiny_run["doc"], tiny_run["plan"]
    values, J = _jac(doc)
    sd = np.array([[m["sd"] for m in d["measures"]] for d in doc["days"]])
    keys = doc["keys"]
    ii = [keys.index(S_PG), keys.index(S_COL)]            # the identifiable keys (zero columns otherwise)
    Jw = J[:, :, ii] / sd[:, :, None]
    I_days = [Jw[k].T @ Jw[k] for k in range(len(Jw))]
    fixed = [plan.fixed[d] for d in plan.days]
    theta = np.array(plan.theta)[ii]
    jac = JacobianResult(plan.days, [m.label for m in plan.measures], values, J, [])
    for kind, ckey in (("D", None), ("A", None), ("se", S_COL)):
        p = copy.copy(plan)
        p.criterion, p.criterion_key = kind, ckey
        best, _ = brute_force(I_days, plan.specimens, fixed, kind, theta, 1 if ckey else None)
        for limit in (dz.ENUMERATION_LIMIT, 1):
            res = design_plan(p, jac, enumeration_limit=limit)
            assert res.optimum.method == ("enumeration" if limit > 1 else "exchange")
            got = crit_value(I_days, res.designs["optimal"].n, kind, theta, 1 if ckey else None)
            assert same_value(got, best, kind), (kind, limit, got, best)


# ------------------------------------------------------------------------------ design: pure numpy
@pytest.mark.parametrize("kind,key", [("D", None), ("A", None), ("se", 0), ("se", 2)])
@pytest.mark.parametrize("fixed", [(0, 0, 0, 0, 0), (3, 0, 0, 0, 0), (2, 1, 0, 0, 1)])
def test_enumeration_reaches_the_brute_force_optimum(kind, key, fixed):
    I_days = random_information(11, zero_day0=fixed[0] > 0)
    theta = np.array([2.0, 0.5, 3.0])
    N = 9
    d = dz.Designer(I_days, np.abs(theta), kind, key)
    opt = dz.optimal_allocation(d, N, np.array(fixed))
    assert opt.method == "enumeration" and opt.allocations == math.comb(N - sum(fixed) + 4, 4)
    assert all(a >= f for a, f in zip(opt.n, fixed)) and opt.n.sum() == N
    best, _ = brute_force(I_days, N, fixed, kind, theta, key)
    got = crit_value(I_days, opt.n, kind, theta, key)
    assert same_value(got, best, kind), (got, best)
    # the reported criterion: the same value (D: log det of the information of theta_i / |theta_i|)
    shift = 2 * np.log(np.abs(theta)).sum() if kind == "D" else 0.0
    assert d.value(opt.loss) == pytest.approx(got + shift, rel=1e-9)
    # the continuous optimum bounds every integer design
    assert opt.efficiency_vs_continuous <= 1 + 1e-9 and opt.efficiency_vs_bound <= opt.efficiency_vs_continuous + 1e-12
    assert opt.continuous_bound <= opt.continuous_loss + 1e-12 and opt.continuous_bound <= opt.loss + 1e-12


@pytest.mark.parametrize("kind,key", [("D", None), ("A", None), ("se", 1)])
@pytest.mark.parametrize("seed", [3, 4, 5])
def test_exchange_path_reaches_the_brute_force_optimum(kind, key, seed):
    """6 days, 14 disks, 2 fixed controls: 6188 allocations; the limit lowered to 100 forces the
    continuous optimum + efficient rounding + exchange."""
    I_days = random_information(seed, K=6, M=2, p=4)
    theta = np.array([1.0, 2.5, 0.4, 4.0])
    fixed = (2, 0, 0, 0, 0, 0)
    d = dz.Designer(I_days, theta, kind, key)
    opt = dz.optimal_allocation(d, 14, np.array(fixed), limit=100)
    assert opt.method == "exchange" and opt.allocations == math.comb(12 + 5, 5)
    best, _ = brute_force(I_days, 14, fixed, kind, theta, key)
    assert same_value(crit_value(I_days, opt.n, kind, theta, key), best, kind)
    assert opt.efficiency_vs_continuous <= 1 + 1e-9 and opt.efficiency_vs_continuous > 0.5


def test_reported_criterion_values():
    I_days = random_information(7, M=2, p=3)
    theta = np.array([2.0, -0.5, 3.0])
    n = np.array([1, 2, 0, 3, 2])
    M = sum(a * I for a, I in zip(n, I_days))
    C = np.linalg.inv(M)
    s = np.abs(theta)
    dD = dz.Designer(I_days, s, "D")
    assert dD.value(dD.loss(n)) == pytest.approx(np.linalg.slogdet(M)[1] + 2 * np.log(s).sum(), rel=1e-12)
    dA = dz.Designer(I_days, s, "A")
    assert dA.value(dA.loss(n)) == pytest.approx(np.sum(np.diag(C) / theta ** 2), rel=1e-10)
    dS = dz.Designer(I_days, s, "se", 1)
    assert dS.value(dS.loss(n)) == pytest.approx(math.sqrt(C[1, 1]), rel=1e-10)
    np.testing.assert_allclose(dS.standard_errors(n), np.sqrt(np.diag(C)), rtol=1e-10)
    np.testing.assert_allclose(dS.information(n), M, rtol=1e-12)
    # a singular design: every SE inf, D criterion -inf
    one = np.array([0, 0, 0, 0, 1])
    assert np.all(np.isinf(dS.standard_errors(one))) and dD.value(dD.loss(one)) == -math.inf


def test_identifiability_names_a_key_no_measure_depends_on_and_a_combination():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(4, 3, 4))
    J[:, :, 2] = 0.0                               # nothing depends on key 2
    ident = dz.identifiability(dz.day_information(J, np.ones((4, 3))), np.ones(4))
    assert ident.rank == 3 and ident.identifiable.tolist() == [True, True, False, True]
    d = dz.Designer(dz.day_information(J, np.ones((4, 3))), np.ones(4), "A")
    se = d.standard_errors(np.array([2, 2, 2, 2]))
    assert math.isnan(se[2]) and np.isfinite(se[[0, 1, 3]]).all()
    # the same SEs as the information of the identifiable keys alone (key 2 has a zero column)
    I3 = dz.day_information(J[:, :, [0, 1, 3]], np.ones((4, 3))).sum(axis=0) * 2
    np.testing.assert_allclose(se[[0, 1, 3]], np.sqrt(np.diag(np.linalg.inv(I3))), rtol=1e-9)
    # keys 0 and 1 enter only through their sum: neither is identifiable, key 3 still is
    J2 = rng.normal(size=(4, 3, 3))
    J2[:, :, 1] = J2[:, :, 0]
    ident2 = dz.identifiability(dz.day_information(J2, np.ones((4, 3))), np.ones(3))
    assert ident2.rank == 2 and ident2.identifiable.tolist() == [False, False, True]
    with pytest.raises(ValueError, match="not identifiable"):
        dz.Designer(dz.day_information(J2, np.ones((4, 3))), np.ones(3), "se", 0)


def test_design_plan_stops_when_nothing_or_the_se_key_is_not_identifiable(tiny_run):
    from cgfem.plan.compute import design_plan

    plan = tiny_run["plan"]
    values, J = _jac(tiny_run["doc"])
    zero = JacobianResult(plan.days, [m.label for m in plan.measures], values, 0 * J, [])
    with pytest.raises(InputError, match="^measures: expected measures that depend on at least one"):
        design_plan(plan, zero)
    p = copy.copy(plan)
    p.criterion, p.criterion_key = "se", U_PG
    with pytest.raises(InputError, match=f"^criterion: expected se:<an identifiable key>, got se:{U_PG}"):
        design_plan(p, JacobianResult(plan.days, [], values, J, []))


def test_compositions_baselines_and_rounding():
    c = dz.compositions(6, 4)
    assert c.shape == (math.comb(9, 3), 4) and (c.sum(axis=1) == 6).all() and len({tuple(r) for r in c}) == len(c)
    assert dz.compositions(3, 1).tolist() == [[3]]
    base, notes = dz.baseline_designs(list(range(0, 17, 2)), 30, np.array([4, 0, 0, 0, 0, 0, 0, 0, 0]))
    assert base["equal"].tolist() == [4, 3, 3, 3, 3, 3, 3, 4, 4]
    assert base["last_day"].tolist() == [4, 0, 0, 0, 0, 0, 0, 0, 26]
    assert base["paper"].tolist() == [10, 0, 0, 10, 0, 0, 10, 0, 0] and not notes
    base, notes = dz.baseline_designs([0, 2, 4], 5, np.array([1, 0, 0]))
    assert "paper" not in base and "days 0, 6 and 12" in notes[0]
    assert dz.efficient_rounding(np.array([0.25, 0.75]), 8).tolist() == [2, 6]
    r = dz.efficient_rounding(np.array([1 / 3, 1 / 3, 1 / 3, 0.0]), 10)
    assert r.sum() == 10 and r[3] == 0 and sorted(r[:3].tolist()) == [3, 3, 4]


def test_difference_steps_stay_inside_bounds_and_are_exact_on_quadratics():
    inf = math.inf
    steps = plan_steps(["a", "b", "c", "d"], [2.0, 0.0, 1.0, 5.0],
                       [(-100, inf, True, False), (0, 1, False, False), (0, 1.0005, False, True), (0, 5, False, False)])
    assert [s.formula for s in steps] == ["central", "one_sided_forward2", "one_sided_backward2", "one_sided_backward2"]
    assert steps[0].h == pytest.approx(2e-3) and steps[1].h == pytest.approx(1e-4)   # 0: typical = 0.1 x width
    for s in steps:
        f = lambda x: 3.0 * x ** 2 - 2.0 * x + 1.0       # noqa: E731
        f0 = np.array([f(s.theta)])
        fs = {o: np.array([f(s.theta + o * s.h)]) for o in s.offsets}
        assert derivative(f0, fs, s)[0] == pytest.approx(6 * s.theta - 2, rel=1e-9, abs=1e-9)
    fw = plan_steps(["a"], [5.0], [(0, 5, False, False)], "forward")
    assert fw[0].formula == "backward" and fw[0].offsets == (-1,)
    with pytest.raises(ConfigError, match=r"^estimate\[0\]: expected room for a difference step"):
        plan_steps(["a"], [1.0], [(1.0, 1.0, False, False)])


def test_a_failed_model_run_names_the_key_and_the_step(monkeypatch, tiny_run):
    from cgfem.plan import jacobian as jm

    plan = tiny_run["plan"]

    def fake_runs(jobs, base, workers, scheduler, log):
        out = [{"status": "done", "values": np.ones((4, 9)), "stimulated": np.ones(3),
                "stimulated_days": np.arange(3), "wall_s": 0.0} for _ in jobs]
        out[5] = {"status": "no_steady_state", "reason": "day 2: permeation: no steady state", "wall_s": 0.0}
        return out, 1

    monkeypatch.setattr(jm, "run_jobs", fake_runs)
    with pytest.raises(NumericalError) as exc:
        jm.compute_jacobian(plan, log=lambda m: None)
    msg = str(exc.value)
    assert msg.startswith(f"plan: the model run for estimate key {S_PG} at the step {S_PG} = 4.02402")
    assert "no_steady_state: day 2: permeation: no steady state" in msg


def test_a_toggled_trigger_falls_back_to_the_other_side(monkeypatch, tiny_run):
    from cgfem.plan import jacobian as jm

    plan = tiny_run["plan"]

    def fake_runs(jobs, base, workers, scheduler, log):
        out = []
        for j in jobs:
            v = 0.0 if j["key"] is None else j["value"]
            stim = np.ones(3)
            if j["key"] == S_PG and j["offset"] == 1:
                stim = np.array([1.0, 0.5, 1.0])                  # one layer toggled on day 1
                v = v + 1.0                                       # with a jump
            out.append({"status": "done", "values": np.full((4, 9), v), "stimulated": stim,
                        "stimulated_days": np.array([0, 1, 2]), "wall_s": 0.0})
        out[0]["values"] = np.full((4, 9), 0.0)
        return out, 1

    monkeypatch.setattr(jm, "run_jobs", fake_runs)
    jac = jm.compute_jacobian(plan, log=lambda m: None)
    # f = theta at the steps and 0 at the base: backward difference (0 - (c - h)) / h for S_PG
    k = plan.keys.index(S_PG)
    st = jac.steps[k]
    assert jac.J[0, 0, k] == pytest.approx((0 - (st.theta - st.h)) / st.h)
    assert any(n.startswith(f"{S_PG}: the +h run changed the stimulated state") and "day(s) 1" in n
               for n in jac.notes)


# ------------------------------------------------------------------------------ the plan file
def test_shipped_example_validates():
    p = load_plan(CONFIGS / "plan_shear_durations.yaml")
    assert p.spec.name == "plan_shear_durations" and p.criterion == "D" and p.specimens == 30
    assert p.days == list(range(0, 17, 2)) and p.fixed[0] == 4 and sum(p.fixed.values()) == 4
    assert p.keys == [U_PG, U_COL, S_PG, S_COL, "protocol.growth.decay_days"]
    assert p.cfg.protocol.growth.rate_law == "time_decay" and p.cfg.protocol.growth.decay_days == 20.0
    assert p.cfg.mesh.kind == "axisymmetric" and p.cfg.protocol.growth.trigger.kind == "tresca"
    assert p.cfg.protocol.growth.days == 16 and p.cfg.postgrowth.days == tuple(range(0, 17, 2))
    got = {(m.measure, m.slice) for m in p.measures}
    assert got >= {(m, s) for m in ("gag_per_wwi", "col_per_wwi") for s in ("total", "S", "D")}


def test_growth_runs_to_the_last_candidate_day_and_per_day_lists_are_cut():
    data = {**TINY, "set": {**TINY["set"], "protocol.growth.days": 5,
                            "protocol.permeation.velocity_um_per_s": [0.5, 0.4, 0.5, 0.4, 0.5, 0.3],
                            f"{RATES}.unstimulated.col": [0.4, 0.5, 0.6, 0.7, 0.8]},
            "candidate_days": [0, 2], "estimate": [S_PG, S_COL]}
    p = load_plan_dict(data)
    assert p.cfg.protocol.growth.days == 2 and p.cfg.postgrowth.days == (0, 2)
    assert p.cfg.protocol.permeation.velocity_um_per_s == (0.5, 0.4, 0.5)
    # per-increment rates (days values) are cut to the new number of increments
    assert p.cfg.protocol.growth.rates_percent_per_day.unstimulated.col == (0.4, 0.5)
    assert p.cfg.solver.threads == 1 and not p.cfg.output.vtu and not p.cfg.output.figures


def _bad(**changes):
    d = copy.deepcopy(TINY)
    for k, v in changes.items():
        if v is _DROP:
            d.pop(k)
        else:
            d[k] = v
    return d


_DROP = object()
M0 = TINY["measures"][0]
BAD = [
    (dict(name="a b"), "name: expected a safe folder name"),
    (dict(name=_DROP), "name: expected a value (this key is required)"),
    (dict(description=3), "description: expected a string, got 3"),
    (dict(base="nope.yaml"), "base: expected an existing run config"),
    (dict(set={"mesh.knd": "axisymmetric"}), "set.mesh.knd: expected a config key (did you mean mesh.kind?)"),
    (dict(set={**TINY["set"], "material.pg.alpha1_MPa": -1}), "set.material.pg.alpha1_MPa: expected a number > 0"),
    (dict(set=[1]), "set: expected a mapping"),
    (dict(estimate=[]), "estimate: expected at least 1 item(s)"),
    (dict(estimate=["protocol.growth.rates_percent_per_day.stimulated.pgg"]), "estimate[0]: "),
    (dict(estimate=["mesh.n_radial"]), "estimate[0]: expected a numeric (float) config key"),
    (dict(estimate=["material.pg"]), "estimate[0]: expected a numeric (float) config key, got a section"),
    (dict(estimate=[S_PG, S_PG]), "estimate[1]: expected each key once"),
    (dict(estimate=["protocol.growth.trigger.threshold_MPa"]), "estimate[0]: expected a key with a value in the config"),
    (dict(estimate=["protocol.growth.decay_days"]), "estimate[0]: expected a key with a value in the config, got null"),
    (dict(set={**TINY["set"], f"{RATES}.stimulated.pg": [4.0, 4.5, 5.0]}, estimate=[S_PG]),
     "estimate[0]: expected a key with one number in the config, got a list of 3 per-day values"),
    (dict(set={**TINY["set"], "protocol.growth.rate_law": "time_decay"}),
     "protocol.growth.decay_days: expected a number > 0 (the time constant, day) with rate_law = time_decay"),
    (dict(candidate_days=[0, 5]), "candidate_days: expected days in 0..protocol.growth.days = 3 (after set), got 5"),
    (dict(candidate_days=[0, 2, 2]), "candidate_days: expected distinct days"),
    (dict(candidate_days=[2, 0]), "candidate_days: expected days in increasing order"),
    (dict(candidate_days=[0, "two"]), "candidate_days[1]: expected an integer"),
    (dict(candidate_days=[]), "candidate_days: expected at least 1 item(s)"),
    (dict(measures=[{**M0, "measure": "gag_mgg"}]), "measures[0].measure: expected a slices.csv column with a slice"),
    (dict(measures=[{**M0, "slice": "X"}]), "measures[0].slice: expected one of S, M, D, total for gag_mg, got 'X'"),
    (dict(measures=[{"measure": "gag_per_wwi", "sd": 1}]),
     "measures[0].slice: expected one of S, M, D, total for gag_per_wwi, got an empty slice"),
    (dict(measures=[{"measure": "nothing", "sd": 1}]), "measures[0].measure: expected one of"),
    (dict(measures=[{**M0, "sd": -1}]), "measures[0].sd: expected a finite number > 0"),
    (dict(measures=[{**M0, "sd": "abc"}]), "measures[0].sd: expected a number > 0 (the measure's unit) or 'P%'"),
    (dict(measures=[{**M0, "sd": "0%"}]), "measures[0].sd: expected a percentage > 0, got '0%'"),
    (dict(measures=[{**M0, "sd": True}]), "measures[0].sd: expected a number > 0"),
    (dict(measures=[{"measure": "gag_mg", "slice": "S"}]), "measures[0].sd: expected a value (this key is required)"),
    (dict(measures=[M0, M0]), "measures[1]: expected each measure and slice once, got gag_mg[S] again"),
    (dict(measures=[{**M0, "unit": "mg"}]), "measures[0].unit: expected one of measure, slice, sd, got an unknown key"),
    (dict(measures=[]), "measures: expected at least 1 item(s)"),
    (dict(specimens=0), "specimens: expected a number >= 1, got 0"),
    (dict(specimens="ten"), "specimens: expected an integer, got 'ten'"),
    (dict(fixed={5: 1}), "fixed.5: expected a day among candidate_days (0, 1, 2, 3), got day 5"),
    (dict(fixed={0: 0}), "fixed.0: expected a number of disks >= 1, got 0"),
    (dict(fixed={0: 4, 1: 4}), "fixed: expected at most specimens = 7 disks in total, got 8"),
    (dict(fixed={"zero": 1}), "fixed.zero: expected an integer"),
    (dict(fixed={0: 1.5}), "fixed.0: expected an integer"),
    (dict(criterion="E"), "criterion: expected D, A or se:<estimated key>, got 'E'"),
    (dict(criterion="se:material.pg.alpha1_MPa"), "criterion: expected se:<one of the estimated keys>"),
    (dict(criterion="A", set={**TINY["set"], f"{RATES}.unstimulated.col": 0.0}),
     "criterion: expected D or se:<key> when an estimated key is 0"),
    (dict(difference="backward"), "difference: expected one of 'central' or 'forward', got 'backward'"),
    (dict(sample=3), "sample: expected one of name, description, base, set, estimate"),
]


@pytest.mark.parametrize("changes,expect", BAD, ids=[b[1].split(":")[0] + f"-{i}" for i, b in enumerate(BAD)])
def test_bad_plan_input_is_one_line_exit_2_nothing_written(tmp_path, changes, expect):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(_bad(**changes), sort_keys=False))
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["plan", str(path), "--out", str(out)])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1, res.output
    assert lines[0].startswith(f"error: {expect}"), lines[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["p.yaml"]


def test_plan_file_and_folder_problems(tmp_path):
    runner = CliRunner()
    res = runner.invoke(cli, ["plan", str(tmp_path / "none.yaml")])
    assert res.exit_code == 2 and "expected a plan file, got no such file" in res.output
    (tmp_path / "list.yaml").write_text("- 1\n")
    res = runner.invoke(cli, ["plan", str(tmp_path / "list.yaml")])
    assert res.exit_code == 2 and "expected a mapping of plan keys" in res.output
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(TINY, sort_keys=False))
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    res = runner.invoke(cli, ["plan", str(path), "--out", str(out)])
    assert res.exit_code == 2 and res.output.count("\n") == 1
    assert "exists and is not empty; choose another --out" in res.output
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    res = runner.invoke(cli, ["plan", str(path), "--out", str(tmp_path / "o"), "--workers", "1",
                              "--scheduler", "tcp://127.0.0.1:1"])
    assert res.exit_code == 2 and "--workers and --scheduler exclude each other" in res.output
