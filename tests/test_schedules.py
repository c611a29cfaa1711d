"""Per-day protocol schedules: `protocol.permeation.velocity_um_per_s` and
`protocol.precompression.height_mm` as lists of protocol.growth.days + 1 values.

* a constant list equals the scalar config exactly (every table, every checkpoint array);
* a 12-day schedule that halves the velocity on day 6 (Tresca trigger) against the independent 1D day
  loop of tests/reference/dayloop.py, on both discretisations: the discrete 1D equations of the
  linear FE to solver tolerance, the exact 1D ODE within the measured 6-layer discretisation error;
* a rest day (velocity 0) and platen moves between days against the same loop;
* resume with a schedule; bad input is one line naming the key, exit 2.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from cgfem.io.tables import read_csv_rows
from cgfem.protocol.checkpoints import checkpoint_path, load_checkpoint
from cgfem.protocol.runner import run_experiment
from cgfem.protocol.specimen import build_specimen
from support import limited_threads, small_config
from test_verification_growth import config_loop_1d as _loop

SHEAR = {"pg": 3.35, "col": 0.59}
TABLES = ("daily", "profiles", "cc", "slices", "release")


def _cfg(kind, days, velocity, height=0.25, trigger="tresca", n_radial=None, post=(), **extra):
    g = {"days": days, "trigger": {"kind": trigger}, **extra}
    if trigger == "tresca":
        g["rates_percent_per_day"] = {"stimulated": SHEAR}
    over = {"protocol": {"growth": g, "permeation": {"velocity_um_per_s": velocity},
                         "precompression": {"height_mm": height}},
            "postgrowth": {"days": list(post)}, "output": {"vtu": False, "figures": False}}
    nr = n_radial or (3 if kind == "axisymmetric" else 2)
    return small_config(over, n_thickness=6, n_radial=nr, kind=kind)


def _run(cfg, path, **kw):
    """Run cfg into path on one thread; its tables as rows."""
    with limited_threads(1):
        run_experiment(cfg, path, quiet=True, postgrowth=bool(cfg.postgrowth.days), **kw)
    return {t: read_csv_rows(path / "tables" / f"{t}.csv") for t in TABLES
            if (path / "tables" / f"{t}.csv").exists()}


def _states(cfg, path):
    """The checkpoint of every day of the run in path."""
    sp = build_specimen(cfg)
    return [load_checkpoint(checkpoint_path(path, d), sp.model.nel, sp.model.ndof)
            for d in range(cfg.protocol.growth.days + 1)]


def _strip(rows):
    """Rows without wall times, values as repr (so that NaN == NaN, and 0.1 != 0.1 + 1e-17)."""
    return [{k: repr(v) for k, v in r.items() if k != "wall_s"} for r in rows]


# ============================================================== constant list == scalar, exactly
@pytest.mark.parametrize("kind", ["axisymmetric", "quarter_disk"])
def test_constant_list_equals_scalar_exactly(kind, tmp_path):
    days = 3
    a = _run(_cfg(kind, days, 0.5, 0.25, post=[days]), tmp_path / "scalar")
    b = _run(_cfg(kind, days, [0.5] * (days + 1), [0.25] * (days + 1), post=[days]), tmp_path / "list")
    assert set(a) == set(b) == set(TABLES)
    for t in TABLES:
        assert _strip(a[t]) == _strip(b[t]), t
    assert [r["velocity_um_per_s"] for r in b["daily"]] == [0.5] * (days + 1)
    assert [r["platen_height_mm"] for r in b["daily"]] == [0.25] * (days + 1)
    sp = build_specimen(_cfg(kind, days, 0.5))
    for d in range(days + 1):
        za = load_checkpoint(checkpoint_path(tmp_path / "scalar", d), sp.model.nel, sp.model.ndof)
        zb = load_checkpoint(checkpoint_path(tmp_path / "list", d), sp.model.nel, sp.model.ndof)
        np.testing.assert_array_equal(za.x, zb.x)
        for k, v in za.growth.to_arrays().items():
            np.testing.assert_array_equal(zb.growth.to_arrays()[k], v, err_msg=k)


# ======================================================= the independent 1D loop with schedules
def _profiles(tables):
    prof = {}
    for r in tables["profiles"]:
        prof.setdefault(int(r["day"]), []).append(r)
    return {d: sorted(rows, key=lambda r: r["layer"]) for d, rows in prof.items()}


def _check_discrete(cfg, tables, run_dir, ref, rtol=1e-7):
    """FE tables and checkpoint masses against the discrete 1D loop, every day and layer."""
    prof = _profiles(tables)
    sp = build_specimen(cfg)
    layer, n = sp.mesh.layer, cfg.mesh.n_thickness
    comp = cfg.specimen.composition
    assert [int(r["day"]) for r in tables["daily"]] == [d.day for d in ref]
    for row, d in zip(tables["daily"], ref):
        assert row["velocity_um_per_s"] == d.v_um_per_s and row["platen_height_mm"] == d.h_mm
        if d.v_um_per_s == 0:
            assert row["pressure_drop_MPa"] == 0.0 and d.dp == 0.0
        else:
            assert row["pressure_drop_MPa"] == pytest.approx(d.dp, rel=rtol), d.day
        assert row["supply_stress_zz_MPa"] == pytest.approx(d.supply_stress, abs=1e-8), d.day
        assert row["max_tresca_MPa"] == pytest.approx(d.tresca.max(), rel=1e-6), d.day
        p = prof[d.day]
        np.testing.assert_array_equal([q["stimulated_fraction"] for q in p], d.stim.astype(float))
        np.testing.assert_allclose([q["stretch_zz"] for q in p], d.lam, rtol=rtol)
        np.testing.assert_allclose([q["pressure_MPa"] for q in p], d.p, rtol=rtol, atol=1e-9)
        np.testing.assert_allclose([q["flux_um_per_s"] for q in p], d.v_um_per_s, rtol=1e-6, atol=1e-9)
        sg = load_checkpoint(checkpoint_path(run_dir, d.day), sp.model.nel, sp.model.ndof).growth
        for L in range(n):
            e = layer == L
            np.testing.assert_allclose(sg.Jg_pg[e], d.Jp[L], rtol=1e-13)
            np.testing.assert_allclose(sg.Jg_col[e], d.Jc[L], rtol=1e-13)
            np.testing.assert_allclose(sg.m_gag[e] / sg.V0[e], comp.gag.volume_fraction
                                       * comp.gag.true_density_mg_per_mm3 * d.Jp[L], rtol=1e-13)


HALVED = [0.5] * 6 + [0.25] * 7        # days 0..5 at 0.5 um/s, days 6..12 at 0.25 um/s


@pytest.fixture(scope="module", params=["axisymmetric",
                                        pytest.param("quarter_disk", marks=pytest.mark.slow)])
def halved(request, tmp_path_factory):
    cfg = _cfg(request.param, 12, HALVED)
    path = tmp_path_factory.mktemp(f"halved_{request.param}")
    return cfg, _run(cfg, path), path


def test_halved_velocity_matches_discrete_1d(halved):
    """12 days, Tresca trigger, the velocity halved on day 6: the FE equals the discrete 1D day loop
    (same 6 layers, same linear elements) every day to the Newton tolerance; halving the flux
    switches the stimulated drain rows off (the drain-side shear falls with the pressure gradient)."""
    cfg, tables, path = halved
    ref = _loop(cfg, "discrete")
    _check_discrete(cfg, tables, path, ref)
    assert any(d.stim.any() for d in ref[:6])
    dp = [r["pressure_drop_MPa"] for r in tables["daily"]]
    assert dp[6] < 0.6 * dp[5]                                   # the flux halves on day 6


def test_halved_velocity_vs_exact_1d(halved):
    """The same runs against the exact 1D ODE: the pressure-drop error of 6 linear layers is the
    one the existing growth verification measures (docs/verification_growth.md: 16.7 % on day 0,
    growing with the drain compaction); at half the flux the drain layer is less compacted and the
    error much smaller. The trigger pattern agrees where no row is within the FE-vs-exact Tresca
    difference of the threshold."""
    cfg, tables, _ = halved
    ex = _loop(cfg, "exact")
    prof = _profiles(tables)
    thr = cfg.protocol.growth.trigger.threshold
    errs = np.array([r["pressure_drop_MPa"] / d.dp - 1 for r, d in zip(tables["daily"], ex)])
    # measured (6 layers): +16.7 .. +21.8 % on days 0-5 at 0.5 um/s, -0.21 .. -0.17 % on days 6-12
    assert np.all((errs[:6] > 0.10) & (errs[:6] < 0.30)), errs
    assert np.abs(errs[6:]).max() < 0.01, errs
    for d in ex:
        tr = np.array([q["tresca_MPa"] for q in prof[d.day]])
        far = np.abs(d.tresca - thr) > 0.04
        stim = np.array([q["stimulated_fraction"] for q in prof[d.day]]) == 1.0
        np.testing.assert_array_equal(stim[far], d.stim[far])
        assert np.abs(tr - d.tresca).max() < 0.04


def test_rest_day_and_platen_moves_match_discrete_1d(tmp_path):
    """A rest day (velocity 0: no flow, zero flux, zero pressure drop, the trigger reads the drained
    state), a lower platen on days 2-3 and a higher one on day 4 (each a drained step before that
    day's permeation), Tresca trigger: FE = discrete 1D loop; the checkpoints hold the drained state
    at the next day's platen height."""
    v = [0.5, 0.0, 0.5, 0.35, 0.5]
    h = [0.25, 0.25, 0.24, 0.24, 0.245]
    cfg = _cfg("axisymmetric", 4, v, h)
    tables = _run(cfg, tmp_path / "rest")
    ref = _loop(cfg, "discrete")
    _check_discrete(cfg, tables, tmp_path / "rest", ref)
    assert not ref[1].stim.any() and ref[0].stim.any()
    sp = build_specimen(cfg)
    sup = sp.mesh.nodes("supply")
    for d in range(5):
        st = load_checkpoint(checkpoint_path(tmp_path / "rest", d), sp.model.nel, sp.model.ndof)
        u, p = sp.model.split(st.x)
        np.testing.assert_allclose(sp.mesh.p[2][sup] + u[sup, 2], h[d], atol=1e-12)
        assert np.all(p == 0)


def test_resume_with_a_schedule(tmp_path):
    """Stopped after day 2 (a 3-value list), resumed with days = 4 and a 5-value list that extends it:
    the same tables as the uninterrupted run; a list that changes a finished day is refused."""
    from cgfem.errors import InputError
    from cgfem.io.rundir import check_resume, write_resolved_config

    v = [0.5, 0.25, 0.5, 0.0, 0.4]
    full = _cfg("axisymmetric", 4, v)
    a = _run(full, tmp_path / "a")
    short = _cfg("axisymmetric", 2, v[:3])
    b = tmp_path / "b"
    b.mkdir()
    write_resolved_config(b, short)
    _run(short, b)
    check_resume(b, full)
    with limited_threads(1):
        run_experiment(full, b, resume=True, quiet=True, postgrowth=False)
    tb = read_csv_rows(b / "tables" / "daily.csv")
    assert [r["day"] for r in tb] == [0, 1, 2, 3, 4]
    for ra, rb in zip(a["daily"], tb):
        for k in ("pressure_drop_MPa", "supply_stress_zz_MPa", "max_tresca_MPa"):
            assert rb[k] == pytest.approx(ra[k], rel=1e-7, abs=1e-12), (k, ra["day"])
        assert rb["velocity_um_per_s"] == ra["velocity_um_per_s"]
    with pytest.raises(InputError, match="velocity_um_per_s"):
        check_resume(b, _cfg("axisymmetric", 4, [0.5, 0.3, 0.5, 0.0, 0.4]))


# ========================================================================== bad input, exit 2
@pytest.mark.parametrize("sets,key", [
    (["protocol.permeation.velocity_um_per_s=[0.5, 0.5]"], "protocol.permeation.velocity_um_per_s"),
    (["protocol.permeation.velocity_um_per_s=[0.5, -0.1, 0.5]"], "protocol.permeation.velocity_um_per_s"),
    (["protocol.permeation.velocity_um_per_s=[0.5, x, 0.5]"], "protocol.permeation.velocity_um_per_s"),
    (["protocol.precompression.height_mm=[0.25, 0.25]"], "protocol.precompression.height_mm"),
    (["protocol.precompression.height_mm=[0.25, 0, 0.25]"], "protocol.precompression.height_mm"),
    (["protocol.precompression.height_mm=[0.25, 0.3, 0.25]"], "protocol.precompression.height_mm"),
    (["protocol.growth.rate_law=linear"], "protocol.growth.rate_law"),
    (["protocol.growth.rate_law=matrix_feedback", "protocol.growth.feedback_exponent=-1"],
     "protocol.growth.feedback_exponent"),
    (["protocol.growth.feedback_exponent=2"], "protocol.growth.feedback_exponent"),
    (["material.col.remodeling_percent_per_day=-1"], "material.col.remodeling_percent_per_day"),
    (["material.col.remodeling_percent_per_day=100"], "material.col.remodeling_percent_per_day"),
])
def test_bad_new_keys_are_one_line_exit_2(sets, key, tmp_path):
    from cgfem_cli.main import cli

    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text("name: bad\nprotocol:\n  growth:\n    days: 2\n")
    out = tmp_path / "out"
    args = ["run", str(cfgfile), "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {key}: expected"), res.output
    assert not out.exists()
