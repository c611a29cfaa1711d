"""Growth rates that change in time: per-increment rate lists and `rate_law: time_decay`.

* a constant per-increment list equals the scalar config bit for bit (every table and checkpoint
  array), on both discretisations;
* a 12-day Tresca-trigger schedule with the stimulated PG rate doubled on increments 0-5 and halved
  on 6-11 equals the independent 1D day loop of tests/reference/dayloop.py (the discrete equations
  of the linear FE, to solver tolerance), on the axisymmetric model and the 3D quarter disk;
* `time_decay` with tau = 1e12 equals `constant` to 1e-12 relative; under the permeation trigger
  (every element stimulated on every day) the GAG and COL masses follow the closed form of the
  default Taylor increment (Eq. 18, cgfem/growth/state.py `growth_increments`: J_g = 1 + c dt / 100
  per increment), m_d = m_0 prod_{t<d} (1 + c exp(-t dt / tau) dt / 100), to 1e-10;
* daily.csv's four rate columns hold the table rates of the increment that starts on each day
  (empty on the last day); a run folder written before these columns existed resumes to the same
  tables;
* `cgfem fit` recovers tau and the stimulated PG rate from synthetic multi-duration data within
  3 SE, for several seeds;
* bad input for every new key: one line naming the key (and the entry), exit 2, nothing written.
"""

from __future__ import annotations

import csv
import math
import shutil

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import cgfem
from cgfem.config import load_config_dict
from cgfem.errors import ConfigError, InputError
from cgfem.growth.laws import element_rates
from cgfem.growth.params import growth_params_from_config
from cgfem.protocol.checkpoints import checkpoint_path
from cgfem.protocol.runner import DAILY_COLUMNS, RATE_COLUMNS
from support import small_config
from test_schedules import _check_discrete, _run, _states, _strip
from test_verification_growth import config_loop_1d as _loop

RATES = "protocol.growth.rates_percent_per_day"
RATE_KEYS = [f"{RATES}.{s}.{c}" for s in ("unstimulated", "stimulated") for c in ("pg", "col")]
SHEAR = {"pg": 3.35, "col": 0.59}
TABLES = ("daily", "profiles", "cc", "slices", "release")


def _cfg(kind, days, trigger="tresca", post=(), rates=None, n_radial=None, **growth):
    g = {"days": days, "trigger": {"kind": trigger}, **growth}
    stim = {**(SHEAR if trigger == "tresca" else {}), **(rates or {}).get("stimulated", {})}
    g["rates_percent_per_day"] = {"stimulated": stim, "unstimulated": (rates or {}).get("unstimulated", {})}
    over = {"protocol": {"growth": g}, "postgrowth": {"days": list(post)},
            "output": {"vtu": False, "figures": False}}
    nr = n_radial or (3 if kind == "axisymmetric" else 2)
    return small_config(over, n_thickness=6, n_radial=nr, kind=kind)


def _rate_columns(daily):
    return np.array([[row[c] for c in RATE_COLUMNS] for row in daily], float)


# ================================================================== config, params (no model run)
def test_rates_take_a_number_or_one_value_per_increment():
    cfg = load_config_dict({"name": "r", "protocol": {"growth": {"days": 3, "rates_percent_per_day": {
        "stimulated": {"pg": [4, 5.5, 6]}, "unstimulated": {"col": [0.1, 0.2, 0.3]}}}}})
    r = cfg.protocol.growth.rates_percent_per_day
    assert r.stimulated.pg == (4.0, 5.5, 6.0) and r.stimulated.col == 0.53        # Table 1 fills in
    assert r.unstimulated.col == (0.1, 0.2, 0.3) and r.unstimulated.pg == 2.68
    # the trigger kind's Table 1 defaults still fill in what a list leaves out
    shear = load_config_dict({"name": "r", "protocol": {"growth": {"days": 2, "trigger": {"kind": "tresca"},
                                                                   "rates_percent_per_day": {"stimulated": {"pg": [1, 2]}}}}})
    assert shear.protocol.growth.rates_percent_per_day.stimulated.col == 0.59
    from cgfem.config.keys import bounds, key_type, per_day_marker

    for key in RATE_KEYS:
        assert key_type(key) == "per_day" and per_day_marker(key).values(12) == 12
        assert tuple(bounds(key)) == (-100.0, math.inf, True, False)
    assert per_day_marker("protocol.permeation.velocity_um_per_s").values(12) == 13
    assert key_type("protocol.growth.decay_days") == "float"
    assert tuple(bounds("protocol.growth.decay_days")) == (0.0, math.inf, True, False)


def test_table_rates_per_increment_and_time_law():
    """GrowthParams: entry t of a list, times exp(-t dt / tau); exactly the configured value on
    increment 0 and without the time law; element_rates picks the stimulated or unstimulated row."""
    days, tau, dt = 5, 3.0, 0.5
    pg = [4.0, 8.0, 2.0, 1.0, 6.0]
    cfg = load_config_dict({"name": "r", "protocol": {"growth": {
        "days": days, "dt_days": dt, "rate_law": "time_decay", "decay_days": tau,
        "rates_percent_per_day": {"stimulated": {"pg": pg}}}}})
    gp = growth_params_from_config(cfg)
    table = gp.rate_array(days)
    assert table.shape == (days, 2, 2)
    f = np.exp(-np.arange(days) * dt / tau)
    np.testing.assert_allclose(table[:, 1, 0], np.array(pg) * f, rtol=1e-15)
    np.testing.assert_allclose(table[:, 1, 1], 0.53 * f, rtol=1e-15)
    np.testing.assert_allclose(table[:, 0, 0], 2.68 * f, rtol=1e-15)
    np.testing.assert_allclose(table[:, 0, 1], 0.43 * f, rtol=1e-15)
    assert table[0, 1, 0] == 4.0 and gp.time_factor(0) == 1.0
    stim = np.array([True, False, True])
    cp, cc = element_rates(None, stim, gp, 2)
    np.testing.assert_array_equal(cp, [table[2, 1, 0], table[2, 0, 0], table[2, 1, 0]])
    np.testing.assert_array_equal(cc, [table[2, 1, 1], table[2, 0, 1], table[2, 1, 1]])
    const = growth_params_from_config(load_config_dict({"name": "r", "protocol": {"growth": {"days": days}}}))
    assert (const.rate_array(days) == np.array([[2.68, 0.43], [4.02, 0.53]])).all()


def test_fit_and_plan_take_a_scalar_rate_not_a_list():
    from cgfem.fit import check_params

    cfg = load_config_dict({"name": "r", "protocol": {"growth": {"days": 2, "rate_law": "time_decay",
                                                                 "decay_days": 20}}})
    assert check_params([RATE_KEYS[2], "protocol.growth.decay_days"], cfg) == [RATE_KEYS[2],
                                                                              "protocol.growth.decay_days"]
    listed = load_config_dict({"name": "r", "protocol": {"growth": {
        "days": 2, "rates_percent_per_day": {"stimulated": {"pg": [4, 5]}}}}})
    with pytest.raises(InputError, match=r"--param .*stimulated\.pg: expected a key with one number in the "
                                         r"config, got a list of 2 per-day values"):
        check_params([RATE_KEYS[2]], listed)
    with pytest.raises(InputError, match=r"--param protocol\.growth\.decay_days: expected a key with a value"):
        check_params(["protocol.growth.decay_days"], listed)


def test_resume_compares_rate_lists_on_the_finished_increments(tmp_path):
    from cgfem.io.rundir import check_resume, write_resolved_config

    short = _cfg("axisymmetric", 2, rates={"stimulated": {"pg": [4.0, 5.0]}})
    write_resolved_config(tmp_path, short)
    check_resume(tmp_path, _cfg("axisymmetric", 4, rates={"stimulated": {"pg": [4.0, 5.0, 1.0, 2.0]}}))
    check_resume(tmp_path, _cfg("axisymmetric", 1, rates={"stimulated": {"pg": [4.0]}}))
    with pytest.raises(InputError, match="stimulated.pg"):
        check_resume(tmp_path, _cfg("axisymmetric", 4, rates={"stimulated": {"pg": [4.0, 5.5, 1.0, 2.0]}}))
    with pytest.raises(InputError, match="decay_days|rate_law"):
        check_resume(tmp_path, _cfg("axisymmetric", 2, rates={"stimulated": {"pg": [4.0, 5.0]}},
                                    rate_law="time_decay", decay_days=10.0))


def test_validate_shows_the_resolved_rates(tmp_path):
    from cgfem_cli.main import cli

    path = tmp_path / "c.yaml"
    path.write_text("name: v\nprotocol:\n  growth:\n    days: 3\n    rate_law: time_decay\n    decay_days: 2\n"
                    "    rates_percent_per_day:\n      stimulated: {pg: [4, 6, 8]}\n")
    res = CliRunner().invoke(cli, ["validate", str(path)])
    assert res.exit_code == 0, res.output
    assert "pg: [4.0, 6.0, 8.0]" in res.output and "decay_days: 2.0" in res.output
    lines = res.output.splitlines()
    head = lines.index("# growth rates of increment t (day t -> t + 1), %/day x exp(-t dt / 2 day): "
                       "unstimulated PG, COL; stimulated PG, COL")
    for t in range(3):
        f = math.exp(-t / 2)
        want = ", ".join(f"{v:.6g}" for v in (2.68 * f, 0.43 * f, [4, 6, 8][t] * f, 0.53 * f))
        assert lines[head + 1 + t] == f"#   t = {t:2d}: {want}"
    plain = tmp_path / "p.yaml"
    plain.write_text("name: v\nprotocol:\n  growth:\n    days: 3\n")
    assert "growth rates of increment" not in CliRunner().invoke(cli, ["validate", str(plain)]).output


BAD = [
    ([f"{RATES}.stimulated.pg=[4, 4, 4]"], f"{RATES}.stimulated.pg: expected a number or a list of "
     "protocol.growth.days = 4 values (one per growth increment, day t -> t + 1), got 3 values"),
    ([f"{RATES}.stimulated.pg=[4, 4, 4, 4, 4]"], f"{RATES}.stimulated.pg: expected a number or a list of "
     "protocol.growth.days = 4 values"),
    ([f"{RATES}.stimulated.pg=[4, 4, 4, -150]"], f"{RATES}.stimulated.pg[3]: expected a number > -100, got -150"),
    ([f"{RATES}.stimulated.col=[0.5, x, 0.5, 0.5]"], f"{RATES}.stimulated.col[1]: expected a number > -100, "
     "got 'x'"),
    ([f"{RATES}.unstimulated.pg=[2, 2, .inf, 2]"], f"{RATES}.unstimulated.pg[2]: expected a finite number > -100, got inf"),
    ([f"{RATES}.unstimulated.col=[]"], f"{RATES}.unstimulated.col: expected a number > -100 or a list of "
     "protocol.growth.days such numbers (one per growth increment), got an empty list"),
    ([f"{RATES}.unstimulated.col=-100"], f"{RATES}.unstimulated.col: expected a number > -100 or a list"),
    ([f"{RATES}.unstimulated.col=[1, true, 1, 1]"], f"{RATES}.unstimulated.col[1]: expected a number > -100, "
     "got True"),
    (["protocol.growth.dt_days=2", f"{RATES}.stimulated.pg=[4, -60, 4, 4]"],
     f"{RATES}.stimulated.pg[1]: expected 1 + rate/100 * dt_days > 0 for increment 'taylor'"),
    (["protocol.growth.rate_law=time_decay"], "protocol.growth.decay_days: expected a number > 0 (the time "
     "constant, day) with rate_law = time_decay, got nothing"),
    (["protocol.growth.decay_days=20"], "protocol.growth.decay_days: expected only with rate_law = time_decay "
     "(one rate law at a time), got rate_law = constant"),
    (["protocol.growth.rate_law=matrix_feedback", "protocol.growth.decay_days=20"],
     "protocol.growth.decay_days: expected only with rate_law = time_decay (one rate law at a time), got "
     "rate_law = matrix_feedback"),
    (["protocol.growth.rate_law=time_decay", "protocol.growth.decay_days=0"],
     "protocol.growth.decay_days: expected a number > 0, got 0"),
    (["protocol.growth.rate_law=time_decay", "protocol.growth.decay_days=-5"],
     "protocol.growth.decay_days: expected a number > 0, got -5"),
    (["protocol.growth.rate_law=time_decay", "protocol.growth.decay_days=long"],
     "protocol.growth.decay_days: expected a number, got 'long'"),
    (["protocol.growth.rate_law=time_decay", "protocol.growth.decay_days=[10, 20]"],
     "protocol.growth.decay_days: expected a number"),
    (["protocol.growth.rate_law=time-decay", "protocol.growth.decay_days=20"],
     "protocol.growth.rate_law: expected one of 'constant', 'matrix_feedback' or 'time_decay'"),
]


@pytest.mark.parametrize("sets,line", BAD)
def test_bad_rate_input_is_one_line_exit_2(sets, line, tmp_path):
    from cgfem_cli.main import cli

    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text("name: bad\nprotocol:\n  growth:\n    days: 4\n")
    out = tmp_path / "out"
    args = ["run", str(cfgfile), "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    before = set(tmp_path.rglob("*"))
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {line}"), res.output
    assert set(tmp_path.rglob("*")) == before and not out.exists()


# ====================================================================== constant list == scalar
@pytest.mark.parametrize("kind", ["axisymmetric", "quarter_disk"])
def test_constant_rate_lists_equal_the_scalar_config_exactly(kind, tmp_path):
    """All four rates as constant lists: every table (incl. the rate columns) and every checkpoint
    array bit for bit equal to the scalar config's (Tresca trigger: stimulated and unstimulated
    elements on every day)."""
    days = 3
    a = _run(_cfg(kind, days, post=[days]), tmp_path / "scalar")
    lists = {s: {c: [v] * days for c, v in r.items()} for s, r in
             (("stimulated", SHEAR), ("unstimulated", {"pg": 2.68, "col": 0.43}))}
    cfg_b = _cfg(kind, days, post=[days], rates=lists)
    assert cfg_b.protocol.growth.rates_percent_per_day.unstimulated.pg == (2.68,) * days
    b = _run(cfg_b, tmp_path / "list")
    assert set(a) == set(b) == set(TABLES)
    for t in TABLES:
        assert _strip(a[t]) == _strip(b[t]), t
    stim = [r["stimulated_fraction"] for r in a["daily"]]
    assert all(0 < s < 1 for s in stim), stim
    for za, zb in zip(_states(_cfg(kind, days), tmp_path / "scalar"), _states(cfg_b, tmp_path / "list")):
        np.testing.assert_array_equal(za.x, zb.x)
        for k, v in za.growth.to_arrays().items():
            np.testing.assert_array_equal(zb.growth.to_arrays()[k], v, err_msg=k)


# ============================================================== a 12-day schedule against the 1D loop
DOUBLED_HALVED = [2 * SHEAR["pg"]] * 6 + [SHEAR["pg"] / 2] * 6     # increments 0-5 doubled, 6-11 halved


@pytest.fixture(scope="module", params=["axisymmetric", "quarter_disk"])
def schedule(request, tmp_path_factory):
    cfg = _cfg(request.param, 12, rates={"stimulated": {"pg": DOUBLED_HALVED}})
    path = tmp_path_factory.mktemp(f"rates_{request.param}")
    return cfg, _run(cfg, path), path


def test_rate_schedule_matches_the_discrete_1d_loop(schedule):
    """12 days, Tresca trigger, the stimulated PG rate doubled on increments 0-5 and halved on 6-11:
    the FE equals the discrete 1D day loop (same 6 layers, same linear elements) every day: pressure
    drop, supply stress, per-layer trigger pattern, stretch, pressure, and J_g and GAG of every
    element to 1e-13."""
    cfg, tables, path = schedule
    ref = _loop(cfg)
    _check_discrete(cfg, tables, path, ref)
    # non-trivial: drain rows stimulated, supply rows not, so the schedule changes the GAG profile
    assert all(0 < d.stim.sum() < d.stim.size for d in ref[:12])
    last = ref[-1]
    stim_days = np.sum([d.stim for d in ref[:12]], axis=0)
    assert stim_days.max() == 12 and stim_days.min() == 0
    row = int(np.argmax(stim_days))
    expected = np.prod([1 + c / 100 for c in DOUBLED_HALVED])
    assert last.Jp[row] == pytest.approx(expected, rel=1e-13)
    assert expected > (1 + SHEAR["pg"] / 100) ** 12                  # the schedule is not the constant rate
    # the daily rate columns: the increment's table rates, empty on the last day
    rates = _rate_columns(tables["daily"])
    np.testing.assert_allclose(rates[:12, 2], DOUBLED_HALVED, rtol=1e-12)
    np.testing.assert_allclose(rates[:12, [0, 1, 3]], np.tile([2.68, 0.43, 0.59], (12, 1)), rtol=1e-12)
    assert np.isnan(rates[12]).all()


# ================================================================================ the time law
def test_time_decay_with_a_huge_tau_equals_constant(tmp_path):
    """tau = 1e12 days: exp(-t/tau) = 1 - t 1e-12, so every table value equals the constant law's to
    1e-12 relative (Tresca trigger, in memory at full precision; the slice masses included); the rate
    columns themselves are c exp(-t / tau), 1 - 3e-12 times c on increment 3."""
    days = 4
    a = cgfem.evaluate(_cfg("axisymmetric", days, post=[days]))
    b = cgfem.evaluate(_cfg("axisymmetric", days, post=[days], rate_law="time_decay", decay_days=1e12))
    assert a.status == b.status == "done"
    for name, ta in a.tables.items():
        tb = b.tables[name]
        assert list(ta.columns) == list(tb.columns)
        for col in ta.columns:
            if col in ("wall_s", *RATE_COLUMNS) or not pd.api.types.is_numeric_dtype(ta[col]):
                continue
            va, vb = ta[col].to_numpy(float), tb[col].to_numpy(float)
            # relative to the value, or to the column's scale for values near 0 (a Tresca stress of
            # 1e-3 MPa beside 0.14 MPa carries the round-off of the larger one)
            scale = np.nanmax(np.abs(va)) if np.isfinite(va).any() else 0.0
            np.testing.assert_allclose(vb, va, rtol=1e-12, atol=1e-12 * scale, equal_nan=True,
                                       err_msg=f"{name}.{col}")
    # it is the time law that ran: the rates of the last increment differ, by 3e-12 relative
    ra, rb = a.tables["daily"][RATE_COLUMNS].to_numpy(), b.tables["daily"][RATE_COLUMNS].to_numpy()
    f = np.exp(-np.arange(days) / 1e12)
    np.testing.assert_allclose(rb[:days], ra[:days] * f[:, None], rtol=1e-15)
    # study outcomes carry the rate columns of the days where an increment starts
    from cgfem.study.outcomes import outcomes_from_tables

    out = outcomes_from_tables(b.tables)
    for col in RATE_COLUMNS:
        assert [f"day{d}.daily.{col}" in out for d in range(days + 1)] == [True] * days + [False]
    assert out[f"day{days - 1}.daily.rate_pg_stimulated_percent_per_day"] == rb[days - 1, 2]
    assert np.all(rb[days - 1] < ra[days - 1]) and np.allclose(rb[days - 1] / ra[days - 1], 1 - 3e-12, rtol=0,
                                                              atol=1e-15)


@pytest.mark.parametrize("kind,rates", [("axisymmetric", None),
                                        ("quarter_disk", {"stimulated": {"pg": [4.0, 6.0, 3.0, 5.0, 2.0]}})])
def test_time_decay_masses_follow_the_closed_form(kind, rates, tmp_path):
    """Permeation trigger: every element stimulated on every day (stimulated_fraction == 1), so every
    element grows alike, and with the Taylor increment m_d / m_0 = J_g,d = prod_{t<d} (1 + c_t
    exp(-t dt / tau) dt / 100) for GAG (c_t the stimulated PG rate of increment t) and COL; the
    masses, J_g, the slice totals and the daily rate columns follow it to 1e-10."""
    days, tau = 5, 3.0
    cfg = _cfg(kind, days, trigger="permeation_velocity", post=[days], rates=rates, rate_law="time_decay",
               decay_days=tau)
    g = cfg.protocol.growth
    assert g.increment == "taylor" and g.dt_days == 1.0
    tables = _run(cfg, tmp_path / "decay")
    assert [r["stimulated_fraction"] for r in tables["daily"]] == [1.0] * (days + 1)
    c_pg = np.array(rates["stimulated"]["pg"] if rates else [4.02] * days)
    c_col = np.full(days, 0.53)
    f = np.exp(-np.arange(days) / tau)
    J_pg = np.concatenate([[1.0], np.cumprod(1 + c_pg * f / 100)])
    J_col = np.concatenate([[1.0], np.cumprod(1 + c_col * f / 100)])
    comp = cfg.specimen.composition
    for d, st in enumerate(_states(cfg, tmp_path / "decay")):
        sg = st.growth
        np.testing.assert_allclose(sg.Jg_pg, J_pg[d], rtol=1e-10)
        np.testing.assert_allclose(sg.Jg_col, J_col[d], rtol=1e-10)
        np.testing.assert_allclose(sg.m_gag / sg.V0, comp.gag.volume_fraction
                                   * comp.gag.true_density_mg_per_mm3 * J_pg[d], rtol=1e-10)
        np.testing.assert_allclose(sg.m_col / sg.V0, comp.col.volume_fraction
                                   * comp.col.true_density_mg_per_mm3 * J_col[d], rtol=1e-10)
        np.testing.assert_array_equal(sg.stimulated_days, d)
    # the slice totals (10 significant digits; GAG/COL does not depend on the meshed volume)
    total = next(r for r in tables["slices"] if r["slice"] == "total")
    assert total["gag_mg"] / total["col_mg"] == pytest.approx(
        comp.gag.volume_fraction * comp.gag.true_density_mg_per_mm3 * J_pg[days]
        / (comp.col.volume_fraction * comp.col.true_density_mg_per_mm3 * J_col[days]), rel=1e-9)
    rates_t = _rate_columns(tables["daily"])
    np.testing.assert_allclose(rates_t[:days, 2], c_pg * f, rtol=1e-9)
    np.testing.assert_allclose(rates_t[:days, 3], c_col * f, rtol=1e-9)
    np.testing.assert_allclose(rates_t[:days, 0], 2.68 * f, rtol=1e-9)
    assert np.isnan(rates_t[days]).all()


# ============================================================= daily.csv and an older run folder
def test_a_run_folder_from_before_the_rate_columns_resumes(tmp_path):
    """daily.csv written without the four rate columns (as before they existed), the last checkpoint
    lost: --resume keeps the finished days and ends with the tables of an uninterrupted run."""
    from cgfem.io.rundir import write_resolved_config

    cfg = _cfg("axisymmetric", 3, rate_law="time_decay", decay_days=5.0)
    full = tmp_path / "full"
    full.mkdir()
    write_resolved_config(full, cfg)
    a = _run(cfg, full)
    assert list(a["daily"][0]) == DAILY_COLUMNS
    old = tmp_path / "old"
    shutil.copytree(full, old)
    daily = old / "tables" / "daily.csv"
    with daily.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    keep = [c for c in DAILY_COLUMNS if c not in RATE_COLUMNS]
    with daily.open("w", newline="") as fh:
        w = csv.DictWriter(fh, keep, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    assert "rate_pg" not in daily.read_text()
    checkpoint_path(old, 3).unlink()
    b = _run(cfg, old, resume=True)
    assert list(b["daily"][0]) == DAILY_COLUMNS
    skip = ("wall_s", "newton_iterations")
    strip = lambda rows: [{k: v for k, v in r.items() if k not in skip} for r in _strip(rows)]   # noqa: E731
    assert strip(b["daily"])[:3] == strip(a["daily"])[:3]
    for ra, rb in zip(a["daily"], b["daily"]):
        for k in ("pressure_drop_MPa", "supply_stress_zz_MPa"):
            assert rb[k] == pytest.approx(ra[k], rel=1e-7, abs=1e-12)
        for k in RATE_COLUMNS:
            assert repr(rb[k]) == repr(ra[k])


# ====================================================================== cgfem fit recovers tau
FIT_DAYS = (4, 8, 12, 16)
TAU, DECAY = "protocol.growth.decay_days", "time_decay"


@pytest.fixture(scope="module")
def tau_recovery():
    """Hidden tau = 8 days and stimulated PG rate 4.6 %/day; data: GAG/WWI and COL/WWI of the whole
    disk on days 4, 8, 12 and 16 (four durations, destructive: one disk each) with 1 % Gaussian
    noise of known SD; the fit starts at the config's tau = 20 days and Table 1's 4.02 %/day.
    CI-sized: 3 layers at 0.3 um/s (above the 0.25 um/s threshold: homogeneous growth, so the
    contents do not depend on the mesh), one confined-compression strain. Measured: tau = 7.64,
    7.08, 7.54 +- 0.82-0.92 days, c = 4.78, 4.98, 5.00 +- 0.31 %/day, about 32 model runs per fit."""
    from cgfem.fit import Measurement, Model, fit

    cfg = small_config({"protocol": {"growth": {"days": 16, "trigger": {"kind": "permeation_velocity"},
                                                "rate_law": DECAY, "decay_days": 20.0},
                                     "permeation": {"velocity_um_per_s": 0.3}},
                        "postgrowth": {"cc_strains": [0.15]},
                        "output": {"vtu": False, "figures": False}},
                       n_thickness=3, n_radial=2, kind="axisymmetric")
    keys = [TAU, RATES + ".stimulated.pg"]
    truth = np.array([8.0, 4.6])
    proto = [Measurement(0, d, m, "total", "slices", 0.0, 1.0) for d in FIT_DAYS
             for m in ("gag_per_wwi", "col_per_wwi")]
    y = Model(cfg, proto, keys)(truth)
    out = []
    for seed in (11, 12, 13):
        rng = np.random.default_rng(seed)
        sd = 0.01 * np.abs(y)
        data = [Measurement(i + 2, m.day, m.measure, m.slice, m.table, float(v + s * rng.standard_normal()),
                            float(s)) for i, (m, v, s) in enumerate(zip(proto, y, sd))]
        out.append((seed, fit(cfg, data, keys)))
    return truth, out


def test_fit_recovers_tau_and_the_stimulated_pg_rate(tau_recovery):
    truth, results = tau_recovery
    for seed, res in results:
        assert res.identifiable.all() and res.success, (seed, res.notes)
        for k, t, est, se in zip(res.keys, truth, res.estimate, res.standard_error):
            assert np.isfinite(se) and 0 < se < 0.5 * t, (seed, k, se)
            assert abs(est - t) <= 3 * se, (seed, k, est, t, se)
        assert 0.02 < res.reduced_chi2 < 5, res.reduced_chi2
        # the start was far: the fit moved tau by more than 10 SE
        assert abs(res.estimate[0] - 20.0) > 10 * res.standard_error[0]


def test_fit_of_tau_needs_the_time_law(tmp_path):
    """`cgfem fit --param protocol.growth.decay_days` on a config without the time law: one line, exit 2."""
    from cgfem_cli.main import cli

    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text("name: f\nprotocol:\n  growth:\n    days: 4\n")
    data = tmp_path / "data.csv"
    data.write_text("day,measure,slice,value,sd\n4,gag_per_wwi,total,0.03,0.001\n")
    out = tmp_path / "fit"
    res = CliRunner().invoke(cli, ["fit", str(data), str(cfgfile), "--param", TAU, "--out", str(out)])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: --param {TAU}: expected a key with a value in the "
                                                   "config, got null"), res.output
    assert not out.exists()


def test_schema_rejects_what_the_cli_rejects():
    """The same problems through load_config_dict name the same keys (library users)."""
    with pytest.raises(ConfigError) as exc:
        load_config_dict({"name": "x", "protocol": {"growth": {"days": 2, "rate_law": "time_decay",
                                                               "rates_percent_per_day": {"stimulated": {"pg": [1]}}}}})
    keys = sorted(m.split(":")[0] for m in exc.value.messages)
    assert keys == ["protocol.growth.decay_days", f"{RATES}.stimulated.pg"]
