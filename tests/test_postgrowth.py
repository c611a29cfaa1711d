"""Postgrowth experiments (docs/theory.md §5; paper Sec. 2.6, Figs. 5-6, 8-12): transfer to the CC chamber,
confined compression, release, slicing, and their tables.

Expected values are computed independently here: the day-0 material point (`cgfem.material`), the
homogeneous material point of a grown element solved with scipy, the growth state's stress-free map U,
the config's composition and densities, and hand sums of the checkpoint's masses. Units: mm, MPa, mg.
Tables hold full-disk masses and wet weights (4 x the quarter model).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from cgfem.constitutive.permeability import LAW_CODES, permeability_scalar
from cgfem.errors import InputError, NumericalError
from cgfem.growth.params import growth_params_from_config
from cgfem.growth.state import SpecimenGrowth, grow
from cgfem.material import homogeneous_cauchy, material_point
from cgfem.post import measures as pm
from cgfem.protocol import postgrowth as pg
from cgfem.protocol.permeation import drained_equilibrium
from cgfem.protocol.runner import DayState, checkpoint_path, load_checkpoint, save_checkpoint
from cgfem.protocol.specimen import build_specimen
from support import small_config

FULL = 4.0
CC_COLS = ["day", "slice", "strain", "stress_zz_MPa", "H_A_MPa", "void_ratio",
           "permeability_m2_per_Pa_s"]
SLICE_COLS = ["day", "slice", "H_A_15_MPa", "H_A_30_MPa", "H_A_45_MPa", "k0_m2_per_Pa_s", "M",
              "gag_mg", "col_mg", "ww_mg", "gag_per_wwi", "col_per_wwi", "gag_per_wwf",
              "col_per_wwf", "phi_pg", "phi_col"]
RELEASE_COLS = ["day", "height_mm", "diameter_mm", "edge_lift_um", "ww_mg", "wwi_mg", "phi_pg",
                "phi_col"]


# ----------------------------------------------------------------------------------------- helpers
def bioreactor_state(cfg, sp, sg, rho, x0=None):
    """Drained bioreactor equilibrium of a growth state: radius held, drain fixed, platen moved from
    the day-0 height to the precompression height (what the runner's checkpoints hold)."""
    x0 = np.zeros(sp.model.ndof) if x0 is None else x0
    x, _ = drained_equilibrium(sp, x0, sg.mechanics(rho), platen_from=cfg.specimen.height_mm,
                               platen_to=cfg.protocol.precompression.height_mm, name="test")
    return x


CSV_REL = 1e-9      # the CSV files keep 10 significant digits


def tables(run_dir):
    return {t: pd.read_csv(run_dir / "tables" / f"{t}.csv") for t in ("cc", "slices", "release")}


def precise(summary):
    """Full-precision tables from the rows `run_postgrowth_days` returns."""
    return {"cc": pd.DataFrame([r for d in summary for r in d["cc"]]),
            "slices": pd.DataFrame([r for d in summary for r in d["slices"]]),
            "release": pd.DataFrame([d["release"] for d in summary])}


def wet_density0(cfg):
    c = cfg.specimen.composition
    return sum(getattr(c, k).volume_fraction * getattr(c, k).true_density_mg_per_mm3
               for k in ("water", "col", "gag", "other"))


def rim_diameter_of_mesh(mesh):
    rim = mesh.nodes("outer")
    return 2.0 * np.hypot(mesh.p[0, rim], mesh.p[1, rim]).mean()


# ===================================================================== measures (pure functions)
@pytest.mark.parametrize("law", ["exponential", "holmes_mow"])
def test_permeability_law_matches_the_fe_kernel(law):
    k0, M, e0 = 2.46e-3, 8.88, 7.772
    for e in (3.1, 5.0, 7.772, 9.4):
        phi = 0.114
        k_kernel, _ = permeability_scalar((1 + e) * phi, phi, LAW_CODES[law], k0, M, e0)
        assert pm.permeability_law(e, law, k0, M, e0) == pytest.approx(k_kernel, rel=1e-13)


@pytest.mark.parametrize("law", ["exponential", "holmes_mow"])
def test_refit_is_the_closed_form_rereference(law):
    """Points of the same law, any void ratios: (k0', M') = (k(e0'), M (1+e0')/(1+e0)) for the
    exponential law and M ((1+e0')/(1+e0))^2 for Holmes-Mow (docs/theory.md §1 and §5.2)."""
    k0, M, e0 = 2.46e-3, 8.88, 7.772
    e = np.array([7.4, 6.1, 4.9, 3.7])
    k = pm.permeability_law(e, law, k0, M, e0)
    k0r, Mr = pm.refit_permeability(e, k, law, e[0])
    ratio = (1 + e[0]) / (1 + e0)
    assert k0r == pytest.approx(float(pm.permeability_law(e[0], law, k0, M, e0)), rel=1e-10)
    assert Mr == pytest.approx(M * ratio if law == "exponential" else M * ratio ** 2, rel=1e-10)
    assert (k0r, Mr) == pytest.approx(pm.rereferenced_constants(e[0], law, k0, M, e0), rel=1e-10)
    # at the day-0 void ratio the day-0 constants come back
    assert pm.refit_permeability(np.r_[e0, e[1:]], pm.permeability_law(np.r_[e0, e[1:]], law, k0, M, e0),
                                 law, e0) == pytest.approx((k0, M), rel=1e-12)


def test_slice_planes_names_and_strains():
    assert pm.slice_names(3) == ["S", "M", "D"]
    assert pm.slice_planes(12, 3) == [(8, 12), (4, 8), (0, 4)]
    with pytest.raises(ValueError):
        pm.slice_planes(10, 3)
    node_layer = np.repeat(np.arange(7), 2)
    z_ref = np.repeat(np.linspace(0, 0.3, 7), 2)
    z = z_ref.copy()
    z[node_layer >= 4] -= 0.01 * (node_layer[node_layer >= 4] - 3)       # only the top slice shortens
    eps = pm.slice_strains(z, z_ref, node_layer, pm.slice_planes(6, 3))
    assert eps == pytest.approx([0.02 / 0.1, 0.01 / 0.1, 0.0], abs=1e-14)
    assert np.isnan(pm.secant_modulus([0.0, -0.1], [0.0, 0.2])[0])
    assert pm.secant_modulus([0.0, -0.1], [0.0, 0.2])[1] == pytest.approx(0.5)


def test_edge_lift_sign_and_spherical_cap():
    """A plate bent to z = kappa r^2 / 2 (edges toward +z, the supply side): lift = kappa a^2 / 2 > 0."""
    from cgfem.mesh import quarter_disk

    m = quarter_disk(1.6, 0.29, 3, 4)
    kappa = 0.04
    r = np.hypot(m.p[0], m.p[1])
    z = m.p[2] + 0.5 * kappa * r ** 2
    rim_drain = np.intersect1d(m.nodes("outer"), m.nodes("drain"))
    axis = pg.axis_drain_node(m)
    assert pm.edge_lift(z, rim_drain, axis) == pytest.approx(0.5 * kappa * 1.6 ** 2, rel=1e-12)
    assert pm.edge_lift(m.p[2] - 0.5 * kappa * r ** 2, rim_drain, axis) < 0
    assert pm.mean_height(z, m.plane_nodes(0), m.plane_nodes(m.n_thickness)) == pytest.approx(0.29, rel=1e-12)


# ===================================================================== constraint sets
def _old_constraint_mask(model, p_fixed, supply_uz=True, rim_radial=True, drain_uz=True):
    """The constraint sets before the release option (rim_radial=True branch), kept for comparison."""
    m = model.mesh
    mask = np.zeros(model.ndof, dtype=bool)
    rim = set(m.nodes("outer").tolist())
    for name, comp in (("sym_x", 0), ("sym_y", 1)):
        for n in m.nodes(name):
            mask[4 * n + (1 if n in rim else comp)] = True
    mask[4 * m.nodes("outer")] = True
    if drain_uz:
        mask[4 * m.nodes("drain") + 2] = True
    if supply_uz:
        mask[4 * m.nodes("supply") + 2] = True
    if p_fixed == "all":
        mask[3::4] = True
    else:
        mask[4 * m.nodes(p_fixed) + 3] = True
    return mask


def test_existing_constraint_sets_unchanged():
    model = build_specimen(small_config()).model
    for kw in (dict(p_fixed="all"), dict(p_fixed="drain"), dict(p_fixed="all", supply_uz=False),
               dict(p_fixed="drain", supply_uz=False, drain_uz=False)):
        assert np.array_equal(model.constraint_mask(**kw), _old_constraint_mask(model, **kw)), kw


def test_free_swelling_constraints_remove_only_the_rigid_modes():
    """Symmetry planes (u_t at the rim nodes on them) + u_z of the axis drain node: the drained
    stiffness of the day-0 disk is positive definite; without the pin it has one zero mode (u_z)."""
    cfg = small_config()
    sp = build_specimen(cfg)
    rho = growth_params_from_config(cfg).rho
    gs = SpecimenGrowth.day0(growth_params_from_config(cfg), sp.model.bases.vol, sp.F0c).mechanics(rho)
    m = sp.mesh
    spec = sp.model.bc_spec("free_swelling")
    mask = sp.model.constraint_mask(**spec)
    on_rim_x = np.intersect1d(m.nodes("outer"), m.nodes("sym_x"))
    assert mask[4 * on_rim_x + 1].all() and not mask[4 * on_rim_x].any()       # u_t fixed, u_r free
    assert mask.reshape(-1, 4)[:, 2].sum() == 1 and mask[4 * spec["pin_axial_node"] + 2]
    for pin, zero_modes in ((spec["pin_axial_node"], 0), (None, 1)):
        dm = sp.model.dofmap(f"test_free_{pin}", **{**spec, "pin_axial_node": pin})
        K = sp.assembler.assemble(np.zeros(sp.model.ndof), dm, gs, steady=True).K.toarray()
        ev = np.linalg.eigvalsh(0.5 * (K + K.T))
        assert int((np.abs(ev) < 1e-9 * ev.max()).sum()) == zero_modes
        assert ev.min() > -1e-9 * ev.max()


# ===================================================================== day-0 specimen
@pytest.fixture(scope="module", params=["exponential", "holmes_mow"])
def day0(request, tmp_path_factory):
    cfg = small_config({"material": {"permeability": {"law": request.param}}})
    run_dir = tmp_path_factory.mktemp(f"day0_{request.param}")
    sp = build_specimen(cfg)
    rho = growth_params_from_config(cfg).rho
    sg = SpecimenGrowth.day0(growth_params_from_config(cfg), sp.model.bases.vol, sp.F0c)
    save_checkpoint(run_dir, DayState(0, bioreactor_state(cfg, sp, sg, rho), sg), cfg)
    summary = pg.run_postgrowth_days(cfg, run_dir, [0], sp=sp)
    return cfg, sp, run_dir, precise(summary), summary


def test_day0_csv_files_hold_the_results(day0):
    _, _, run_dir, t, _ = day0
    csv = tables(run_dir)
    for name in ("cc", "slices", "release"):
        pd.testing.assert_frame_equal(csv[name].drop(columns=["wall_s"], errors="ignore"),
                                      t[name].drop(columns=["wall_s"], errors="ignore"),
                                      rtol=CSV_REL, atol=1e-20, check_dtype=False)


def test_day0_tables_have_the_interface_columns(day0):
    cfg, sp, run_dir, _, _ = day0
    t = tables(run_dir)
    assert list(t["cc"].columns[:len(CC_COLS)]) == CC_COLS
    assert list(t["slices"].columns[:len(SLICE_COLS)]) == SLICE_COLS
    assert list(t["release"].columns[:len(RELEASE_COLS)]) == RELEASE_COLS
    assert sorted(t["cc"]["strain"].unique()) == [0.0, *cfg.postgrowth.cc_strains]
    assert list(t["slices"]["slice"]) == ["S", "M", "D", "total"]
    assert t["cc"].loc[t["cc"]["strain"] == 0, "H_A_MPa"].isna().all()


def test_day0_cc_equals_the_material_point(day0):
    """Every slice and the whole specimen: stress and H_A of `cgfem material` (1e-6 relative)."""
    cfg, _, _, t, _ = day0
    mp = material_point(cfg)
    cc = t["cc"]
    for eps, szz, ha in zip(mp["strain"], mp["stress_zz_MPa"], mp["H_A_MPa"]):
        rows = cc[np.isclose(cc["strain"], eps)]
        assert len(rows) == 4
        assert rows["stress_zz_MPa"].to_numpy() == pytest.approx(np.full(4, szz), rel=1e-6)
        assert rows["H_A_MPa"].to_numpy() == pytest.approx(np.full(4, ha), rel=1e-6)
        assert rows["slice_strain"].to_numpy() == pytest.approx(np.full(4, eps), rel=1e-9)
        col = pg.ha_column(eps)
        assert t["slices"][col].to_numpy() == pytest.approx(np.full(4, ha), rel=1e-6)


def test_day0_refit_returns_the_day0_constants(day0):
    cfg, sp, _, t, _ = day0
    perm = cfg.material.permeability
    s = t["slices"]
    assert s["k0_m2_per_Pa_s"].to_numpy() == pytest.approx(np.full(4, perm.k0_m2_per_Pa_s), rel=1e-10)
    assert s["M"].to_numpy() == pytest.approx(np.full(4, perm.M), rel=1e-10)
    zero = t["cc"][t["cc"]["strain"] == 0]
    assert zero["void_ratio"].to_numpy() == pytest.approx(np.full(4, sp.params.e0), rel=1e-10)


def test_day0_release_is_the_day0_disk(day0):
    cfg, sp, _, t, _ = day0
    r = t["release"].iloc[0]
    assert r["height_mm"] == pytest.approx(cfg.specimen.height_mm, rel=1e-9)
    assert r["cc_height_mm"] == pytest.approx(cfg.specimen.height_mm, rel=1e-9)
    assert r["diameter_mm"] == pytest.approx(rim_diameter_of_mesh(sp.mesh), rel=1e-9)
    assert r["diameter_mm"] == pytest.approx(cfg.specimen.diameter_mm, rel=1e-9)
    assert abs(r["edge_lift_um"]) < 1e-6
    assert r["ww_mg"] == pytest.approx(r["wwi_mg"], rel=1e-9)
    # the quarter mesh is a polygon inside the circle: full-disk WW = wet density x 4 x mesh volume
    assert r["wwi_mg"] == pytest.approx(wet_density0(cfg) * FULL * sp.model.bases.vol.sum(), rel=1e-12)
    c = cfg.specimen.composition
    assert (r["phi_pg"], r["phi_col"]) == pytest.approx((c.gag.volume_fraction, c.col.volume_fraction),
                                                        rel=1e-9)


def test_day0_slices_add_up_and_composition_is_unchanged(day0):
    cfg, _, _, t, _ = day0
    s = t["slices"].set_index("slice")
    for col in ("gag_mg", "col_mg", "ww_mg", "wwi_mg"):
        assert s.loc[["S", "M", "D"], col].sum() == pytest.approx(s.loc["total", col], rel=1e-12)
    c = cfg.specimen.composition
    rho_wet = wet_density0(cfg)
    gag = c.gag.volume_fraction * c.gag.true_density_mg_per_mm3 / rho_wet
    col = c.col.volume_fraction * c.col.true_density_mg_per_mm3 / rho_wet
    for key, v in (("gag_per_wwi", gag), ("gag_per_wwf", gag), ("col_per_wwi", col), ("col_per_wwf", col)):
        assert s[key].to_numpy() == pytest.approx(np.full(4, v), rel=1e-9)


def test_day0_released_vtu(day0):
    import meshio

    cfg, sp, run_dir, _, _ = day0
    m = meshio.read(run_dir / "vtu" / "released_day_000.vtu")
    assert m.points.shape[0] == sp.mesh.nnodes
    assert np.abs(m.point_data["displacement_mm"]).max() < 1e-9
    for name in ("phi_pg_norm", "phi_col_norm"):
        assert m.cell_data[name][0] == pytest.approx(np.ones(sp.mesh.nel), rel=1e-9)
    assert (run_dir / "vtu" / "released.pvd").exists()


def test_rerunning_a_day_replaces_its_rows(day0):
    cfg, sp, run_dir, _, _ = day0
    t = tables(run_dir)
    pg.run_postgrowth_days(cfg, run_dir, [0], sp=sp)
    t2 = tables(run_dir)
    for name in ("cc", "slices", "release"):
        assert len(t2[name]) == len(t[name])
        pd.testing.assert_frame_equal(t2[name].drop(columns=["wall_s"], errors="ignore"),
                                      t[name].drop(columns=["wall_s"], errors="ignore"),
                                      rtol=1e-9)


# ===================================================================== failures
def test_missing_checkpoint_is_input_error(tmp_path):
    with pytest.raises(InputError, match="no checkpoint for day 3"):
        pg.run_postgrowth_days(small_config(), tmp_path, [3])


def test_failed_solve_is_a_numerical_error_with_a_reason(tmp_path):
    cfg = small_config({"solver": {"newton": {"max_iter": 1},
                                   "stepping": {"initial_fraction": 0.5, "min_fraction": 0.3}}})
    sp = build_specimen(cfg)
    rho = growth_params_from_config(cfg).rho
    sg = SpecimenGrowth.day0(growth_params_from_config(cfg), sp.model.bases.vol, sp.F0c)
    x = bioreactor_state(small_config(), build_specimen(small_config()), sg, rho)
    save_checkpoint(tmp_path, DayState(0, x, sg), cfg)
    with pytest.raises(NumericalError) as exc:
        pg.run_postgrowth_days(cfg, tmp_path, [0], sp=sp)
    assert exc.value.day == 0 and exc.value.exit_code == 3
    assert "transfer" in str(exc.value) and "Newton failed" in str(exc.value)


def test_failure_on_a_later_day_keeps_the_finished_days(tmp_path, monkeypatch):
    cfg = small_config()
    sp = build_specimen(cfg)
    rho = growth_params_from_config(cfg).rho
    sg = SpecimenGrowth.day0(growth_params_from_config(cfg), sp.model.bases.vol, sp.F0c)
    x = bioreactor_state(cfg, sp, sg, rho)
    save_checkpoint(tmp_path, DayState(0, x, sg), cfg)
    save_checkpoint(tmp_path, DayState(1, x, sg), cfg)
    real = pg.postgrowth_day

    def failing(cfg, sp, state, rho=None, progress=None):
        if state.day == 1:
            raise NumericalError("pore collapse in the drain layer", step="confined compression 45%")
        return real(cfg, sp, state, rho, progress)

    monkeypatch.setattr(pg, "postgrowth_day", failing)
    with pytest.raises(NumericalError, match="day 1"):
        pg.run_postgrowth_days(cfg, tmp_path, [0, 1], sp=sp)
    t = tables(tmp_path)
    assert set(t["cc"]["day"]) == {0} and list(t["release"]["day"]) == [0]


# ===================================================================== permeation trigger (homogeneous)
@pytest.fixture(scope="module")
def perm_run(tmp_path_factory):
    """`cgfem run` path: 6 x 2 mesh, 2 growth days, permeation trigger (0.5 um/s > 0.25 um/s: every
    element stimulated every day), postgrowth on days 0 and 2."""
    from cgfem.protocol.runner import run_experiment

    cfg = small_config({"protocol": {"growth": {"days": 2, "trigger": {"kind": "permeation_velocity"}}},
                        "postgrowth": {"days": [0, 2]}}, n_thickness=6, n_radial=2)
    run_dir = tmp_path_factory.mktemp("perm")
    run_experiment(cfg, run_dir, quiet=True)
    sp = build_specimen(cfg)
    state = load_checkpoint(checkpoint_path(run_dir, 2), sp.model.nel, sp.model.ndof)
    csv = tables(run_dir)
    # the same days again from the checkpoints (`cgfem postgrow`), at full precision
    from cgfem.protocol.runner import run_postgrowth

    t = precise(run_postgrowth(cfg, run_dir, [0, 2]))
    for name in ("cc", "slices", "release"):
        pd.testing.assert_frame_equal(csv[name].drop(columns=["wall_s"], errors="ignore"),
                                      t[name].drop(columns=["wall_s"], errors="ignore"),
                                      rtol=CSV_REL, atol=1e-20, check_dtype=False)
    return cfg, sp, state, t


def test_permeation_growth_is_homogeneous(perm_run):
    _, _, state, _ = perm_run
    U = state.growth.U
    assert np.abs(U - U[0]).max() < 1e-12
    assert np.abs(U[0] - np.diag(np.diag(U[0]))).max() < 1e-12
    assert (state.growth.stimulated_days == 2).all()


def test_permeation_release_is_the_free_growth_of_one_element(perm_run):
    cfg, sp, state, t = perm_run
    U = state.growth.U[0]
    rel = t["release"].set_index("day")
    h0, d0 = rel.loc[0, "height_mm"], rel.loc[0, "diameter_mm"]
    assert rel.loc[2, "height_mm"] / h0 == pytest.approx(U[2, 2], rel=1e-9)
    assert rel.loc[2, "diameter_mm"] / d0 == pytest.approx(U[0, 0], rel=1e-9)
    assert rel.loc[2, "diameter_mm"] / rim_diameter_of_mesh(sp.mesh) == pytest.approx(U[0, 0], rel=1e-9)
    assert abs(rel.loc[2, "edge_lift_um"]) < 0.1
    # wet weight: every element at V0 det U
    rho = growth_params_from_config(cfg).rho
    sg = state.growth
    Vs = sg.solid_volume(rho)
    ww = FULL * (rho.water * (sg.V0 * np.linalg.det(U) - Vs) + sg.m_gag + sg.m_col + sg.m_other).sum()
    assert rel.loc[2, "ww_mg"] == pytest.approx(ww, rel=1e-9)


def test_permeation_slice_content_and_concentration_by_hand(perm_run):
    cfg, sp, state, t = perm_run
    rho = growth_params_from_config(cfg).rho
    sg = state.growth
    U = sg.U[0]
    S = sp.mesh.layer >= sp.mesh.n_thickness - sp.mesh.n_thickness // 3     # supply-side third
    gag, col = FULL * sg.m_gag[S].sum(), FULL * sg.m_col[S].sum()
    wwi = FULL * wet_density0(cfg) * sg.V0[S].sum()
    wwf = FULL * (rho.water * (sg.V0[S] * np.linalg.det(U) - sg.solid_volume(rho)[S])
                  + sg.m_gag[S] + sg.m_col[S] + sg.m_other[S]).sum()
    row = t["slices"].set_index(["day", "slice"]).loc[(2, "S")]
    assert (row["gag_mg"], row["col_mg"], row["ww_mg"]) == pytest.approx((gag, col, wwf), rel=1e-9)
    assert row["gag_per_wwi"] == pytest.approx(gag / wwi, rel=1e-9)
    assert row["col_per_wwi"] == pytest.approx(col / wwi, rel=1e-9)
    assert row["gag_per_wwf"] == pytest.approx(gag / wwf, rel=1e-9)
    assert row["col_per_wwf"] == pytest.approx(col / wwf, rel=1e-9)
    assert row["phi_pg"] == pytest.approx(sg.m_gag[S].sum() / rho.gag / (sg.V0[S].sum() * np.linalg.det(U)),
                                          rel=1e-9)
    # content grows by the Table 1 stimulated rates (1 + c dt)^2
    r = cfg.protocol.growth.rates_percent_per_day.stimulated
    day0 = t["slices"].set_index(["day", "slice"]).loc[(0, "S")]
    assert row["gag_per_wwi"] / day0["gag_per_wwi"] == pytest.approx((1 + r.pg / 100) ** 2, rel=1e-12)
    assert row["col_per_wwi"] / day0["col_per_wwi"] == pytest.approx((1 + r.col / 100) ** 2, rel=1e-12)


def test_permeation_cc_equals_the_grown_material_point(perm_run):
    """Homogeneous grown element: transfer = diag(1, 1, lam_t) with T_zz = 0, then
    diag(1, 1, lam_t (1 - eps)); H_A, void ratio and the re-referenced (k0, M) in closed form."""
    cfg, sp, state, t = perm_run
    rho = growth_params_from_config(cfg).rho
    gs = state.growth.mechanics(rho)
    prm = sp.params
    Tzz = lambda lam: homogeneous_cauchy(prm, np.diag([1.0, 1.0, lam]), gs.Hp[0], gs.Hc[0])[2, 2]
    lam_t = brentq(Tzz, 0.9, 1.3, xtol=1e-15)
    rel = t["release"].set_index("day")
    assert rel.loc[2, "cc_height_mm"] == pytest.approx(cfg.specimen.height_mm * lam_t, rel=1e-9)
    cc = t["cc"][t["cc"]["day"] == 2]
    phi = gs.phi_s_ref[0]
    for eps in cfg.postgrowth.cc_strains:
        rows = cc[np.isclose(cc["strain"], eps)]
        ha = abs(Tzz(lam_t * (1 - eps))) / eps
        assert rows["H_A_MPa"].to_numpy() == pytest.approx(np.full(4, ha), rel=1e-6)
        e = lam_t * (1 - eps) / phi - 1
        assert rows["void_ratio"].to_numpy() == pytest.approx(np.full(4, e), rel=1e-9)
    e_ref = lam_t / phi - 1
    k0r, Mr = pm.rereferenced_constants(e_ref, prm.law, prm.k0_mm2_per_MPa_s, prm.M, prm.e0)
    s = t["slices"][t["slices"]["day"] == 2]
    assert s["k0_m2_per_Pa_s"].to_numpy() == pytest.approx(np.full(4, k0r * 1e-12), rel=1e-9)
    assert s["M"].to_numpy() == pytest.approx(np.full(4, prm.M * (1 + e_ref) / (1 + prm.e0)), rel=1e-9)
    assert s["M"].to_numpy() == pytest.approx(np.full(4, Mr), rel=1e-12)
    # growth stiffens and tightens the tissue (Fig. 8)
    day0 = t["slices"][t["slices"]["day"] == 0]
    assert (s["H_A_15_MPa"].to_numpy() > day0["H_A_15_MPa"].to_numpy()).all()
    assert (s["k0_m2_per_Pa_s"].to_numpy() < day0["k0_m2_per_Pa_s"].to_numpy()).all()


# ===================================================================== drain-side growth (bending)
@pytest.fixture(scope="module")
def drain_grown():
    """Four increments with only the two drain-side layers of six stimulated (shear-trigger-like)."""
    cfg = small_config({"protocol": {"growth": {"trigger": {"kind": "tresca"},
                                                 "rates_percent_per_day": {"stimulated": {"pg": 3.35, "col": 0.59}}}}},
                       n_thickness=6, n_radial=3)
    sp = build_specimen(cfg)
    rho = growth_params_from_config(cfg).rho
    sg = SpecimenGrowth.day0(growth_params_from_config(cfg), sp.model.bases.vol, sp.F0c)
    x = bioreactor_state(cfg, sp, sg, rho)
    stim = sp.mesh.layer < 2
    for _ in range(4):
        sg, _ = grow(sg, stim, growth_params_from_config(cfg), sp.params)
        h = cfg.protocol.precompression.height_mm
        x, _ = drained_equilibrium(sp, x, sg.mechanics(rho), platen_from=h, platen_to=h, name="re-eq")
    res = pg.postgrowth_day(cfg, sp, DayState(4, x, sg), rho)
    return cfg, sp, res


def test_drain_side_growth_curves_the_edges_toward_the_supply(drain_grown):
    _, _, res = drain_grown
    assert res.release_row["edge_lift_um"] > 1.0


def test_drain_slice_is_stiffest_and_tightest(drain_grown):
    _, _, res = drain_grown
    s = {r["slice"]: r for r in res.slice_rows}
    assert s["D"]["H_A_15_MPa"] > s["M"]["H_A_15_MPa"]
    assert s["D"]["k0_m2_per_Pa_s"] < s["S"]["k0_m2_per_Pa_s"]
    assert s["D"]["gag_per_wwi"] > s["S"]["gag_per_wwi"]
    for key in ("gag_mg", "col_mg", "ww_mg", "wwi_mg"):
        assert s["S"][key] + s["M"][key] + s["D"][key] == pytest.approx(s["total"][key], rel=1e-12)


def test_slice_stress_is_the_platen_stress_in_cc(drain_grown):
    """Frictionless confined compression: every horizontal section carries the platen force, so the
    volume-weighted slice means of T_zz equal the platen stress (to the mesh's discretisation)."""
    _, _, res = drain_grown
    for eps in (0.15, 0.30, 0.45):
        rows = [r for r in res.cc_rows if r["strain"] == eps]
        total = [r for r in rows if r["slice"] == "total"][0]["stress_zz_MPa"]
        for r in rows:
            assert r["stress_zz_MPa"] == pytest.approx(total, rel=1e-3)


# ===================================================================== slow: 12 days
def _run(tmp_path, trig, nt, nr, rates):
    from cgfem.protocol.runner import run_experiment

    cfg = small_config({"protocol": {"growth": {"days": 12, "trigger": {"kind": trig},
                                                "rates_percent_per_day": {"stimulated": rates}}},
                        "postgrowth": {"days": [0, 12]}}, n_thickness=nt, n_radial=nr)
    run_experiment(cfg, tmp_path, quiet=True)
    return tables(tmp_path)


@pytest.mark.slow
def test_permeation_12_days_matches_one_freely_grown_element(tmp_path):
    """Every element is stimulated on all 12 days, so the specimen is one homogeneous element grown
    12 times. Oracle: the independent reference material (tests/reference/material_1d.py) with
    H^p = I/g_p, H^c = F0c/g_c, g = ((1 + c dt)^12)^(1/3) (Table 1 rates from the config)."""
    from scipy.optimize import brentq, fsolve

    from reference.material_1d import Material1D

    t = _run(tmp_path, "permeation_velocity", 6, 3, {"pg": 4.02, "col": 0.53})
    s = t["slices"].set_index(["day", "slice"])
    r = t["release"].set_index("day")
    tot, tot0 = s.loc[(12, "total")], s.loc[(0, "total")]
    cp, cc = 0.0402, 0.0053                     # the stimulated rates passed to _run, per day
    Jp, Jc = (1 + cp) ** 12, (1 + cc) ** 12
    mat = Material1D()
    F0c = np.asarray(mat.prestretch())                   # diagonal (c1, c1, c3)
    Hp, Hc = np.full(3, Jp ** (-1 / 3)), F0c * Jc ** (-1 / 3)
    # free growth: T_rr = T_zz = 0 for F = diag(f_r, f_r, f_z)
    fr, fz = fsolve(lambda x: [mat.stress_diag(x[1], Hp, Hc, lam_r=x[0])[i] for i in (0, 2)],
                    [1.05, 1.06], xtol=1e-13)
    assert r.loc[12, "height_mm"] / r.loc[0, "height_mm"] == pytest.approx(fz, rel=1e-6)
    assert r.loc[12, "diameter_mm"] / r.loc[0, "diameter_mm"] == pytest.approx(fr, rel=1e-6)
    # transfer (radius held, axial stress free), then confined compression of the grown element
    Tzz = lambda lam: mat.stress_diag(lam, Hp, Hc, lam_r=1.0)[2]          # noqa: E731
    lam_t = brentq(Tzz, 0.9, 1.3, xtol=1e-15)
    for eps in (0.15, 0.30, 0.45):
        ha = abs(Tzz(lam_t * (1 - eps))) / eps
        assert tot[f"H_A_{round(eps * 100)}_MPa"] == pytest.approx(ha, rel=1e-5)
    # masses and wet weights: content x J_g, concentration x J_g WW0/WW
    comp = {"water": (0.886, 1.0), "col": (0.064, 1.439), "gag": (0.014, 1.852), "other": (0.036, 1.351)}
    m0 = {k: f * rho for k, (f, rho) in comp.items() if k != "water"}       # mg per mm^3 of day 0
    m12 = {"gag": m0["gag"] * Jp, "col": m0["col"] * Jc, "other": m0["other"]}
    Vs = sum(m12[k] / comp[k][1] for k in m12)
    ww0 = sum(f * rho for f, rho in comp.values())
    ww12 = 1.0 * (fr * fr * fz - Vs) + sum(m12.values())
    assert r.loc[12, "ww_mg"] / r.loc[0, "ww_mg"] == pytest.approx(ww12 / ww0, rel=1e-6)
    assert tot["gag_per_wwi"] / tot0["gag_per_wwi"] == pytest.approx(Jp, rel=1e-9)
    assert tot["gag_per_wwf"] / tot0["gag_per_wwf"] == pytest.approx(Jp * ww0 / ww12, rel=1e-6)
    assert tot["k0_m2_per_Pa_s"] < tot0["k0_m2_per_Pa_s"]
    assert abs(r.loc[12, "edge_lift_um"]) < 0.1


@pytest.mark.slow
def test_shear_trigger_12_days_qualitative(tmp_path):
    """Sec. 3: drain slice stiffest, S and M equal, edges curve toward the supply side by tens of um,
    M re-referenced below the day-0 value; the permeation trigger grows taller and wider."""
    t = _run(tmp_path, "tresca", 12, 6, {"pg": 3.35, "col": 0.59})
    s = t["slices"].set_index(["day", "slice"])
    r = t["release"].set_index("day")
    for col in ("H_A_15_MPa", "H_A_30_MPa", "H_A_45_MPa"):
        assert s.loc[(12, "D"), col] > s.loc[(12, "M"), col]
        assert s.loc[(12, "M"), col] == pytest.approx(s.loc[(12, "S"), col], rel=0.02)
        assert s.loc[(12, "total"), col] > s.loc[(0, "total"), col]
    assert s.loc[(12, "total"), "H_A_30_MPa"] < s.loc[(12, "total"), "H_A_15_MPa"]     # softening
    assert 10.0 < r.loc[12, "edge_lift_um"] < 100.0
    # re-referenced to a denser state: M' = M (1 + e0')/(1 + e0) < M, D slice (densest) lowest
    assert s.loc[(12, "total"), "M"] < s.loc[(0, "total"), "M"]
    assert s.loc[(12, "D"), "M"] < s.loc[(12, "S"), "M"]
    assert s.loc[(12, "total"), "k0_m2_per_Pa_s"] < s.loc[(0, "total"), "k0_m2_per_Pa_s"]
    assert r.loc[12, "height_mm"] < 0.29 * 1.065 and r.loc[12, "diameter_mm"] < 3.2 * 1.049
