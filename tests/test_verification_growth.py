"""FE-level verification of the growth experiment (docs/verification_growth.md; checkpoints and resume).

Every test runs the real day loop, `run_experiment(cfg, run_dir, quiet=True, postgrowth=False)`,
and reads `tables/daily.csv`, `tables/profiles.csv` and `checkpoints/day_NNN.npz`.

The oracle is an independent 1D growth-and-permeation day loop written here on top of the
reference material of tests/reference (nothing from `cgfem` enters it). A radially confined column
(outer radius held, frictionless platens, drain fixed) with rows of equal growth is exactly 1D
(uniaxial strain, u_r = 0), so the 3D FE must reproduce it. Two 1D permeation solvers are used:

* `exact`: the steady permeation ODE of tests/reference/oned.py (`solve_permeation`, exact within
  each row; trigger at the exact row centroid). The FE differs from it by its discretisation error
  (linear u, p elements: one stretch per element), second order in the layer thickness.
* `discrete`: the same per-row material, with the equations the trilinear FE reduces to for a 1D
  state, written out here: per element e (constant stretch lam_e, linear p, Z from the drain)
      Darcy          p_top - p_bot = v lam_e dZ / k(lam_e)               (uniform Darcy flux v)
      equilibrium    T_zz(lam_e) - (p_bot + p_top)/2 = C                   (Galerkin, uniform C)
      platen         sum_e lam_e dZ = h
  The FE must agree with it to solver tolerance; it separates FE bugs (tight) from the
  discretisation error (measured against `exact`, see docs/verification_growth.md).

Day loop (docs/guide-run.md, "What a run does"): permeation steady state of days 0..N; after days 0..N-1 the trigger
(at the row centroid) selects the Table 1 rates of each row, J_g^alpha *= 1 + c^alpha dt
(Eq. 18), H^p = I / J_g^p^(1/3), H^c = F0c / J_g^c^(1/3), phi_s_ref = sum_alpha phi_alpha J_g^alpha
(Others constant). The drained re-equilibration needs no separate 1D step: the 1D material is
elastic, so the next steady state depends only on the grown rows (we check the FE drained state
against `equilibrium_1d` separately).
"""

from __future__ import annotations

import csv
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from cgfem.errors import InputError
from cgfem.growth.params import growth_params_from_config
from cgfem.io.rundir import check_resume, write_resolved_config
from cgfem.mesh import quarter_disk
from cgfem.protocol.runner import checkpoint_path, load_checkpoint, run_experiment
from reference import oned
from reference.dayloop import Day1D, schedule_loop_1d
from reference.material_1d import Material1D
from support import limited_threads, small_config

SHEAR = {"pg": 3.35, "col": 0.59}     # Table 1 stimulated rates of the shear trigger (config input)


# ======================================================================= the independent 1D loop
def material_1d(cfg) -> Material1D:
    """The reference material with the configured constants (asserted equal to its defaults, so a
    config change cannot silently desynchronise the oracle)."""
    m, c, k = Material1D(), cfg.material, cfg.material.permeability
    assert (m.alpha1, m.alpha2, m.mu, m.gamma1, m.gamma2, m.gamma3, m.delta) == (
        c.pg.alpha1_MPa, c.pg.alpha2, c.col.mu_MPa, c.col.gamma1_MPa, c.col.gamma2_MPa,
        c.col.gamma3_MPa, c.col.delta_MPa)
    assert (m.phi12_deg, m.phi13_deg, m.phi23_deg) == (c.col.phi12_deg, c.col.phi13_deg,
                                                       c.col.phi23_deg)
    assert m.k0 == pytest.approx(k.k0_m2_per_Pa_s * 1e12, rel=1e-14) and m.M == k.M
    assert m.law == k.law
    assert m.phi_s0 == pytest.approx(1 - cfg.specimen.composition.water.volume_fraction, abs=1e-15)
    return m


def config_loop_1d(cfg, scheme: str = "discrete") -> list[Day1D]:
    """The independent 1D day loop (`reference.dayloop.schedule_loop_1d`) of a config: its rows
    (cfg.mesh.n_thickness), per-day velocity and platen height (a number or one value per day),
    per-increment rates and time law; scheme "discrete" (the 1D equations of the linear FE) or
    "exact" (the exact 1D solution)."""
    g, comp = cfg.protocol.growth, cfg.specimen.composition
    per = lambda v: list(v) if isinstance(v, tuple) else [v] * (g.days + 1)   # noqa: E731
    r = g.rates_percent_per_day
    return schedule_loop_1d(
        material_1d(cfg), n=cfg.mesh.n_thickness, days=g.days, dt=g.dt_days,
        v_um_per_s=per(cfg.protocol.permeation.velocity_um_per_s),
        h_mm=per(cfg.protocol.precompression.height_mm), H0=cfg.specimen.height_mm,
        phi={"gag": comp.gag.volume_fraction, "col": comp.col.volume_fraction,
             "other": comp.other.volume_fraction},
        rates={"stimulated": (r.stimulated.pg, r.stimulated.col),
               "unstimulated": (r.unstimulated.pg, r.unstimulated.col)},
        trigger=g.trigger.kind, threshold=g.trigger.threshold, scheme=scheme,
        decay_days=g.decay_days)


def growth_loop_1d(cfg, scheme: str) -> list[Day1D]:
    """The 1D day loop (module docstring) of a constant-protocol config with the Taylor increment
    and, for the shear trigger, the Tresca difference; scheme "exact" or "discrete"."""
    g = cfg.protocol.growth
    assert g.increment == "taylor"
    if g.trigger.kind == "tresca":
        assert g.trigger.tresca == "difference"
    return config_loop_1d(cfg, "exact" if scheme == "exact" else "discrete")


# ============================================================================== FE helpers
def read_table(path: Path) -> list[dict]:
    """Rows as floats; empty fields (the growth-rate columns of the last day) are left out."""
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]


@dataclass
class FERun:
    cfg: object
    run_dir: Path
    daily: list
    profiles: dict            # day -> list of rows, layer 1 (drain) first
    checkpoints: dict         # day -> DayState
    mesh: object


def run_experiment_t(cfg, run_dir, threads=1, **kw):
    with limited_threads(threads):
        return run_experiment(cfg, run_dir, quiet=True, postgrowth=False, **kw)


def run_fe(cfg, run_dir: Path, threads=1) -> FERun:
    run_dir.mkdir(parents=True, exist_ok=True)
    run_experiment_t(cfg, run_dir, threads)
    mesh = quarter_disk(cfg.specimen.diameter_mm / 2, cfg.specimen.height_mm,
                        cfg.mesh.n_thickness, cfg.mesh.n_radial)
    ndof = 4 * mesh.nnodes
    daily = read_table(run_dir / "tables" / "daily.csv")
    prof = {}
    for r in read_table(run_dir / "tables" / "profiles.csv"):
        prof.setdefault(int(r["day"]), []).append(r)
    for rows in prof.values():
        rows.sort(key=lambda r: r["layer"])
    cps = {d: load_checkpoint(checkpoint_path(run_dir, d), mesh.nel, ndof)
           for d in range(cfg.protocol.growth.days + 1)}
    return FERun(cfg, run_dir, daily, prof, cps, mesh)


def column_config(n_thickness, days, trigger, stim_rates=None, n_radial=2, **trig):
    g = {"days": days, "trigger": {"kind": trigger, **trig}}
    if stim_rates:
        g["rates_percent_per_day"] = {"stimulated": stim_rates}
    return small_config({"protocol": {"growth": g}, "output": {"vtu": False}},
                        n_thickness=n_thickness, n_radial=n_radial)


def per_layer(values, layer, n):
    """(n, k) values of the elements of each layer (k elements per layer)."""
    return np.stack([values[layer == L] for L in range(n)])


def check_fe_matches_discrete(fe: FERun, ref: list[Day1D], rtol=1e-7):
    """FE tables/checkpoints against the discrete 1D loop: every day, every layer, every element."""
    cfg = fe.cfg
    comp = cfg.specimen.composition
    assert [int(r["day"]) for r in fe.daily] == [d.day for d in ref]
    for r, d in zip(fe.daily, ref):
        # pressure drop, supply solid stress (tolerance: the FE Newton tolerance, ~1e-9 MPa)
        assert r["pressure_drop_MPa"] == pytest.approx(d.dp, rel=rtol), d.day
        assert r["supply_stress_zz_MPa"] == pytest.approx(d.supply_stress, abs=1e-8), d.day
        assert r["max_tresca_MPa"] == pytest.approx(d.tresca.max(), rel=rtol), d.day
        # (tables hold 10 significant digits)
        assert r["stimulated_fraction"] == pytest.approx(d.stim.mean(), abs=1e-9), d.day
        prof = fe.profiles[d.day]
        np.testing.assert_array_equal([p["stimulated_fraction"] for p in prof], d.stim.astype(float))
        np.testing.assert_allclose([p["stretch_zz"] for p in prof], d.lam, rtol=rtol)
        np.testing.assert_allclose([p["tresca_MPa"] for p in prof], d.tresca, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose([p["pressure_MPa"] for p in prof], d.p, rtol=rtol, atol=1e-9)
        np.testing.assert_allclose([p["z_mm"] for p in prof], d.z, rtol=rtol)
        np.testing.assert_allclose([p["flux_um_per_s"] for p in prof],
                                   cfg.protocol.permeation.velocity_um_per_s, rtol=1e-6)
        # masses and growth ratios of every element of each layer after `day` increments
        sg = fe.checkpoints[d.day].growth
        check_masses(sg, fe.mesh, d, comp)


def check_masses(sg, mesh, d: Day1D, comp):
    n = d.Jp.size
    lay = mesh.layer
    np.testing.assert_allclose(per_layer(sg.Jg_pg, lay, n), np.repeat(d.Jp[:, None], (lay == 0).sum(), 1),
                               rtol=1e-13)
    np.testing.assert_allclose(per_layer(sg.Jg_col, lay, n), np.repeat(d.Jc[:, None], (lay == 0).sum(), 1),
                               rtol=1e-13)
    rho_gag = sg.m_gag / sg.V0         # mg per reference mm^3
    np.testing.assert_allclose(
        per_layer(rho_gag, lay, n),
        np.repeat((comp.gag.volume_fraction * comp.gag.true_density_mg_per_mm3 * d.Jp)[:, None],
                  (lay == 0).sum(), 1), rtol=1e-13)
    np.testing.assert_allclose(
        per_layer(sg.m_col / sg.V0, lay, n),
        np.repeat((comp.col.volume_fraction * comp.col.true_density_mg_per_mm3 * d.Jc)[:, None],
                  (lay == 0).sum(), 1), rtol=1e-13)
    np.testing.assert_allclose(sg.m_other / sg.V0,
                               comp.other.volume_fraction * comp.other.true_density_mg_per_mm3,
                               rtol=1e-13)


def check_drained_states(fe: FERun, ref: list[Day1D]):
    """The checkpoints hold the drained bioreactor state with `day` increments (re-equilibration
    after growth, day 0: precompression). For piecewise-homogeneous rows without flow the linear
    FE is exact, so it must equal `equilibrium_1d` of the same rows: node-plane heights, p = 0,
    no radial displacement."""
    cfg = fe.cfg
    h, H0 = cfg.protocol.precompression.height_mm, cfg.specimen.height_mm
    mat = material_1d(cfg)
    m = fe.mesh
    for d in ref:
        x = fe.checkpoints[d.day].x.reshape(-1, 4)
        eq = oned.equilibrium_1d(h, d.rows, H0=H0, material=mat)
        z = m.p[2] + x[:, 2]
        np.testing.assert_allclose(z, eq.z_bounds[m.node_layer], rtol=0, atol=1e-10)
        np.testing.assert_allclose(x[:, :2], 0.0, atol=1e-10)     # u_r = 0 (confined column)
        np.testing.assert_allclose(x[:, 3], 0.0, atol=1e-12)      # drained
        if d.day > 0:   # growth changed the drained state (the test could fail)
            assert np.abs(eq.lam - h / H0).max() > 1e-4 or np.ptp(d.Jp) == 0


# ===================================================== 5. permeation trigger: uniform growth
@pytest.fixture(scope="module")
def perm_run(tmp_path_factory):
    cfg = column_config(6, 3, "permeation_velocity", n_radial=3)
    return run_fe(cfg, tmp_path_factory.mktemp("perm"), threads=None)


def test_permeation_trigger_grows_every_element_identically(perm_run):
    """Uniform Darcy flux -> every element stimulated every day -> identical masses and J_g in
    every element; GAG, COL masses = day-0 mass x (1 + c/100)^day (c from the config)."""
    fe = perm_run
    cfg = fe.cfg
    comp, g = cfg.specimen.composition, cfg.protocol.growth
    cp, cc = g.rates_percent_per_day.stimulated.pg, g.rates_percent_per_day.stimulated.col
    assert fe.mesh.nel == 6 * (fe.mesh.layer == 0).sum() and (fe.mesh.layer == 0).sum() > 3
    for d, row in enumerate(fe.daily):
        assert row["stimulated_fraction"] == 1.0
        flux = [p["flux_um_per_s"] for p in fe.profiles[d]]
        np.testing.assert_allclose(flux, cfg.protocol.permeation.velocity_um_per_s, rtol=1e-6)
        np.testing.assert_array_equal([p["stimulated_fraction"] for p in fe.profiles[d]], 1.0)
        sg = fe.checkpoints[d].growth
        # e.g. day 3: GAG x 1.0402^3 = 1.1255, COL x 1.0053^3 = 1.0160
        np.testing.assert_allclose(sg.Jg_pg, (1 + cp / 100) ** d, rtol=1e-13)
        np.testing.assert_allclose(sg.Jg_col, (1 + cc / 100) ** d, rtol=1e-13)
        np.testing.assert_allclose(sg.m_gag / sg.V0, comp.gag.volume_fraction
                                   * comp.gag.true_density_mg_per_mm3 * (1 + cp / 100) ** d, rtol=1e-13)
        np.testing.assert_allclose(sg.m_col / sg.V0, comp.col.volume_fraction
                                   * comp.col.true_density_mg_per_mm3 * (1 + cc / 100) ** d, rtol=1e-13)
        np.testing.assert_array_equal(sg.stimulated_days, d)
        # identical constituent maps in every element (the FE sees a homogeneous material)
        gs = sg.mechanics(growth_params_from_config(cfg).rho)
        assert np.ptp(gs.Hp, axis=0).max() < 1e-14 and np.ptp(gs.Hc, axis=0).max() < 1e-14
    # sensible daily pressure drop: rises every day (deposited solid lowers the void ratio)
    dp = [r["pressure_drop_MPa"] for r in fe.daily]
    assert all(b > a for a, b in zip(dp, dp[1:]))
    # the supply face stays in (small) compression
    assert all(r["supply_stress_zz_MPa"] < 0 for r in fe.daily)


def test_permeation_trigger_matches_1d(perm_run):
    """The same run against the discrete 1D loop (tight) and the exact 1D ODE (discretisation
    error of 6 linear layers: 16.7 % on day 0, growing with the drain-side compaction to 25.4 %
    on day 3 (docs/verification_growth.md); the 12/24-layer slow tests show it is discretisation)."""
    fe = perm_run
    disc = growth_loop_1d(fe.cfg, "discrete")
    check_fe_matches_discrete(fe, disc)
    check_drained_states(fe, disc)
    ex = growth_loop_1d(fe.cfg, "exact")
    for r, d in zip(fe.daily, ex):
        assert d.stim.all()
        err = r["pressure_drop_MPa"] / d.dp - 1
        assert 0.10 < err < 0.30, (d.day, err)


# ======================================================== 6. confined column, Tresca trigger
@pytest.fixture(scope="module")
def tresca6(tmp_path_factory):
    cfg = column_config(6, 3, "tresca", SHEAR)
    return run_fe(cfg, tmp_path_factory.mktemp("tresca6"))


def test_tresca_column_matches_discrete_1d(tresca6):
    """3D confined column (6 layers x 3 elements), Tresca trigger, shear rates, 3 days: daily
    pressure drop, supply stress, per-layer stimulated pattern, stretch, pressure, Tresca, heights,
    masses and J_g of every element equal the discrete 1D loop to solver tolerance."""
    fe = tresca6
    disc = growth_loop_1d(fe.cfg, "discrete")
    check_fe_matches_discrete(fe, disc)
    check_drained_states(fe, disc)
    # non-trivial: growth is non-uniform (only the drain row is stimulated) and Delta p rises
    assert all(0 < d.stim.sum() < d.stim.size for d in disc)
    assert np.ptp(disc[-1].Jp) > 0.01
    assert disc[-1].dp > disc[0].dp * 1.1


def test_tresca_column_vs_exact_1d(tresca6):
    """The same run against the exact 1D ODE (row-centroid trigger). Tolerances from the measured
    discretisation error of 6 linear layers (docs/verification_growth.md): Delta p 16.7 % (day 0,
    homogeneous) growing to 21.0 % on day 3, row Tresca within 0.04 MPa (drain row 0.028-0.033,
    the steepest gradient; other rows < 0.006); the trigger pattern is
    the same because no row is within that margin of the threshold (checked), so the masses agree
    exactly."""
    fe = tresca6
    ex = growth_loop_1d(fe.cfg, "exact")
    thr = fe.cfg.protocol.growth.trigger.threshold_MPa
    for r, d in zip(fe.daily, ex):
        err = r["pressure_drop_MPa"] / d.dp - 1
        assert 0.12 < err < 0.25, (d.day, err)
        tr_fe = np.array([p["tresca_MPa"] for p in fe.profiles[d.day]])
        assert np.abs(tr_fe - d.tresca).max() < 0.04
        margin = np.abs(d.tresca - thr)
        assert margin.min() > 0.005
        stim_fe = np.array([p["stimulated_fraction"] for p in fe.profiles[d.day]]) == 1.0
        np.testing.assert_array_equal(stim_fe, d.stim)
        check_masses(fe.checkpoints[d.day].growth, fe.mesh, d, fe.cfg.specimen.composition)


# ====================================================================== 7. checkpoint / resume
@pytest.fixture(scope="module")
def resumed(tresca6, tmp_path_factory):
    """The uninterrupted 3-day run (tresca6) and one stopped after day 1 and resumed with
    days = 3 (protocol.growth.days may change on --resume)."""
    cfg3 = tresca6.cfg
    cfg1 = column_config(6, 1, "tresca", SHEAR)
    b = tmp_path_factory.mktemp("resume") / "interrupted"
    b.mkdir()
    write_resolved_config(b, cfg1)
    run_experiment_t(cfg1, b)
    check_resume(b, cfg3)
    run_experiment_t(cfg3, b, resume=True)
    return cfg3, tresca6.run_dir, b


def _tables(run_dir):
    return {t: read_table(run_dir / "tables" / f"{t}.csv") for t in ("daily", "profiles")}


def test_resume_gives_the_uninterrupted_tables(resumed):
    """Same rows, same days, values equal to the Newton tolerance (the resumed day is solved from
    the checkpoint instead of from yesterday's state); checkpoints equal."""
    cfg, a, b = resumed
    ta, tb = _tables(a), _tables(b)
    skip = {"wall_s", "newton_iterations"}
    for name in ta:
        assert len(ta[name]) == len(tb[name]) > 0
        for ra, rb in zip(ta[name], tb[name]):
            assert ra.keys() == rb.keys()
            for k in ra:
                if k in ("day", "layer", "stimulated_fraction"):
                    assert ra[k] == rb[k], (name, k)
                elif k not in skip:
                    assert rb[k] == pytest.approx(ra[k], rel=1e-7, abs=1e-12), (name, k, ra["day"])
    assert [r["day"] for r in tb["daily"]] == [0, 1, 2, 3]
    nel = quarter_disk(1.6, 0.29, 6, 2).nel
    for d in range(4):
        za = load_checkpoint(checkpoint_path(a, d), nel, _ndof(a, d))
        zb = load_checkpoint(checkpoint_path(b, d), nel, _ndof(b, d))
        assert za.day == zb.day == d
        for k, va in za.growth.to_arrays().items():
            np.testing.assert_allclose(zb.growth.to_arrays()[k], va, rtol=1e-12, atol=0, err_msg=k)
        np.testing.assert_allclose(zb.x, za.x, rtol=0, atol=1e-10)


def _ndof(run_dir, day):
    with np.load(checkpoint_path(run_dir, day), allow_pickle=False) as z:
        return z["x"].size


def test_resume_tables_are_identical(resumed):
    cfg, a, b = resumed
    ta, tb = _tables(a), _tables(b)
    for name in ta:
        for ra, rb in zip(ta[name], tb[name]):
            assert {k: v for k, v in ra.items() if k != "wall_s"} == \
                   {k: v for k, v in rb.items() if k != "wall_s"}


def test_resume_after_a_lost_day_does_not_duplicate_rows(resumed, tmp_path):
    """A run killed after checkpoint day_002 whose tables (here) already hold rows beyond it:
    resume from day_002 drops the table rows of days >= 2 and recomputes them exactly once."""
    cfg, a, _ = resumed
    c = tmp_path / "lost"
    shutil.copytree(a, c)
    checkpoint_path(c, 3).unlink()
    run_experiment_t(cfg, c, resume=True)
    tc, ta = _tables(c), _tables(a)
    assert [r["day"] for r in tc["daily"]] == [0, 1, 2, 3]
    key = lambda t: [(r["day"], r["layer"]) for r in t["profiles"]]     # noqa: E731
    assert key(tc) == key(ta)
    for ra, rc in zip(ta["daily"], tc["daily"]):
        assert rc["pressure_drop_MPa"] == pytest.approx(ra["pressure_drop_MPa"], rel=1e-7)
    assert checkpoint_path(c, 3).exists()


def test_checkpoints_hold_plain_arrays(resumed):
    """np.load(allow_pickle=False) reads every checkpoint; all entries are numeric arrays (or the
    config hash string) and the growth state round-trips."""
    cfg, a, _ = resumed
    for d in range(4):
        with np.load(checkpoint_path(a, d), allow_pickle=False) as z:
            assert int(z["day"]) == d
            for k in z.files:
                assert z[k].dtype.kind in "fiub" or (k == "config_hash" and z[k].dtype.kind == "U"), k
            assert {"x", "growth_U", "growth_F0p", "growth_F0c", "growth_m_gag", "growth_m_col",
                    "growth_m_other", "growth_V0", "growth_Jg_pg", "growth_Jg_col"} <= set(z.files)


def test_resume_refuses_a_changed_growth_law(resumed, tmp_path):
    cfg, a, _ = resumed
    c = tmp_path / "changed"
    c.mkdir()
    write_resolved_config(c, cfg)
    other = column_config(6, 3, "tresca", {"pg": 4.02, "col": 0.53})
    with pytest.raises(InputError, match="rates_percent_per_day"):
        check_resume(c, other)


# ================================================================= slow: finer columns, 12 days
@pytest.fixture(scope="module")
def tresca_fine(tmp_path_factory):
    runs = {}
    for n in (12, 24):
        cfg = column_config(n, 12, "tresca", SHEAR)
        runs[n] = run_fe(cfg, tmp_path_factory.mktemp(f"tresca{n}"))
    return runs


@pytest.mark.slow
def test_tresca_column_12_days_matches_discrete_1d(tresca_fine):
    """12 and 24 layers, 12 days, paper threshold: the FE equals the discrete 1D loop every day."""
    for n, fe in tresca_fine.items():
        disc = growth_loop_1d(fe.cfg, "discrete")
        check_fe_matches_discrete(fe, disc)
        check_drained_states(fe, disc)


@pytest.mark.slow
def test_tresca_column_12_days_converges_to_exact_1d(tresca_fine):
    """FE vs exact 1D: Delta p error per day below 3.5 % (12 layers) and 0.75 % (24 layers), and
    second-order convergence (error ratio > 3 every day; measured 4.3-4.5). Trigger pattern: rows
    far from the threshold agree; a row whose Tresca hovers at the threshold (12 layers: row 3,
    0.069-0.071 MPa, switched on and off by its own growth) may toggle on different days, but is
    stimulated on as many days within +-1."""
    errs = {}
    for n, fe in tresca_fine.items():
        ex = growth_loop_1d(fe.cfg, "exact")
        thr = fe.cfg.protocol.growth.trigger.threshold_MPa
        errs[n] = np.array([r["pressure_drop_MPa"] / d.dp - 1 for r, d in zip(fe.daily, ex)])
        stim_fe = np.array([[p["stimulated_fraction"] == 1.0 for p in fe.profiles[d.day]] for d in ex])
        stim_ex = np.array([d.stim for d in ex])
        tr_fe = np.array([[p["tresca_MPa"] for p in fe.profiles[d.day]] for d in ex])
        tr_ex = np.array([d.tresca for d in ex])
        dtr = np.abs(tr_fe - tr_ex).max()
        far = (np.abs(tr_ex - thr) > 2 * dtr) & (np.abs(tr_fe - thr) > 2 * dtr)
        np.testing.assert_array_equal(stim_fe[far], stim_ex[far])
        # growth days (0..11) per row
        np.testing.assert_allclose(stim_fe[:-1].sum(0), stim_ex[:-1].sum(0), atol=1)
        # the stimulated zone is at the drain and stationary: rows 1-2 always, the upper half never
        assert stim_fe[:, : n // 6].all() and not stim_fe[:, n // 2:].any()
    assert np.abs(errs[12]).max() < 0.035
    assert np.abs(errs[24]).max() < 0.0075
    assert np.all(errs[12] / errs[24] > 3.0)


@pytest.mark.slow
def test_permeation_trigger_12_days(tmp_path):
    """Permeation trigger, 12 layers, 12 days: identical elements all along, the discrete 1D loop
    every day, masses x (1 + c/100)^12 at the end."""
    cfg = column_config(12, 12, "permeation_velocity", n_radial=3)
    fe = run_fe(cfg, tmp_path / "perm12", threads=None)
    disc = growth_loop_1d(cfg, "discrete")
    check_fe_matches_discrete(fe, disc)
    assert all(r["stimulated_fraction"] == 1.0 for r in fe.daily)
    cp = cfg.protocol.growth.rates_percent_per_day.stimulated.pg
    np.testing.assert_allclose(fe.checkpoints[12].growth.Jg_pg, (1 + cp / 100) ** 12, rtol=1e-13)
