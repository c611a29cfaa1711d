"""Growth laws beyond the constant Table 1 rates and collagen remodeling (cgfem.growth.laws).

* matrix feedback, c = c_table (rho_a(day 0) / rho_a)^n with rho_a = mass per stress-free element
  volume: n = 0 equals `constant` exactly; with the permeation trigger (homogeneous growth) the
  mass history equals the closed-form recursion of the rate law (tests/reference/dayloop.py, det U
  from an independent material-point growth solve) to 1e-10, on both discretisations;
* remodeling: r = 0 is today's computation (the very same material objects); a homogeneous
  specimen grown with r > 0: the stress-free map, the released (free) specimen and the confined
  compression stresses equal a material-point calculation with the scaled collagen constants;
* checkpoints resume exactly with feedback and remodeling.
"""

from __future__ import annotations

import numpy as np
import pytest

from cgfem.protocol.specimen import build_specimen
from reference import dayloop
from support import small_config
from test_schedules import _run, _states, _strip
from test_verification_growth import material_1d

TABLES = ("daily", "profiles", "cc", "slices", "release")


def _cfg(kind, days, trigger="permeation_velocity", post=(), growth=None, col=None, n_radial=None,
         velocity=0.5):
    g = {"days": days, "trigger": {"kind": trigger}, **(growth or {})}
    if trigger == "tresca":
        g["rates_percent_per_day"] = {"stimulated": {"pg": 3.35, "col": 0.59}}
    over = {"protocol": {"growth": g, "permeation": {"velocity_um_per_s": velocity}},
            "postgrowth": {"days": list(post)},
            "output": {"vtu": False, "figures": False}}
    if col:
        over["material"] = {"col": col}
    return small_config(over, n_thickness=6, n_radial=n_radial or (3 if kind == "axisymmetric" else 2),
                        kind=kind)


# =============================================================================== feedback
def test_feedback_exponent_zero_equals_constant_exactly(tmp_path):
    """n = 0: (rho_0/rho)^0 = 1, so the matrix-feedback law is the constant law bit for bit
    (Tresca trigger: non-homogeneous growth; every table and checkpoint array)."""
    a_cfg = _cfg("axisymmetric", 3, "tresca", post=[3])
    b_cfg = _cfg("axisymmetric", 3, "tresca", post=[3],
                 growth={"rate_law": "matrix_feedback", "feedback_exponent": 0})
    a, b = _run(a_cfg, tmp_path / "a"), _run(b_cfg, tmp_path / "b")
    for t in TABLES:
        assert _strip(a[t]) == _strip(b[t]), t
    for sa, sb in zip(_states(a_cfg, tmp_path / "a"), _states(b_cfg, tmp_path / "b")):
        np.testing.assert_array_equal(sa.x, sb.x)
        for k, v in sa.growth.to_arrays().items():
            np.testing.assert_array_equal(sb.growth.to_arrays()[k], v, err_msg=k)


@pytest.mark.parametrize("kind,n_exp,days", [("axisymmetric", 2.0, 6), ("quarter_disk", 1.0, 3)])
def test_feedback_homogeneous_matches_closed_form(kind, n_exp, days, tmp_path):
    """Permeation trigger: every element stimulated every day, so every element follows
    m_{k+1} = m_k (1 + c_table (rho_0/rho_k)^n dt), rho_k = m_k / (V0 det U_k). The FE masses per
    day-0 volume and the stress-free volumes equal the recursion of tests/reference/dayloop.py
    (det U_k from its own material-point growth solve) to 1e-10; the law's bookkeeping with the FE's
    own det U to 1e-13; and feedback slows the growth (rho rises)."""
    cfg = _cfg(kind, days, growth={"rate_law": "matrix_feedback", "feedback_exponent": n_exp})
    _run(cfg, tmp_path / "fb")
    states = _states(cfg, tmp_path / "fb")
    comp, r = cfg.specimen.composition, cfg.protocol.growth.rates_percent_per_day.stimulated
    rho0 = (comp.gag.volume_fraction * comp.gag.true_density_mg_per_mm3,
            comp.col.volume_fraction * comp.col.true_density_mg_per_mm3)
    m_ref, detU_ref = dayloop.feedback_masses(material_1d(cfg), days=days, dt=1.0,
                                              rates=(r.pg, r.col), n_exp=n_exp, rho0=rho0)
    worst = 0.0
    for k, st in enumerate(states):
        sg = st.growth
        assert np.all(sg.stimulated_days == k)
        detU = np.linalg.det(sg.U)
        for j, m in enumerate((sg.m_gag, sg.m_col)):
            err = np.abs(m / sg.V0 / m_ref[k, j] - 1).max()
            worst = max(worst, err)
            assert err < 1e-10, (k, j, err)
        np.testing.assert_allclose(detU, detU_ref[k], rtol=1e-10)
        if k + 1 < len(states):                            # the law with the FE's own volumes
            nxt = states[k + 1].growth
            for m, m1, c, rho in ((sg.m_gag, nxt.m_gag, r.pg, rho0[0]), (sg.m_col, nxt.m_col, r.col, rho0[1])):
                expect = m * (1 + c / 100 * (rho * sg.V0 * detU / m) ** n_exp)
                np.testing.assert_allclose(m1, expect, rtol=1e-13)
    # the feedback lowers the rates: less GAG than the constant law's (1 + c)^days
    assert m_ref[-1, 0] < rho0[0] * (1 + r.pg / 100) ** days * (1 - 1e-3)


# =============================================================================== remodeling
def test_remodeling_zero_is_todays_material():
    """r = 0 keeps the day-0 material objects themselves on every day (no rescaled copy)."""
    from cgfem.growth.laws import collagen_factor, material_for_day
    from cgfem.growth.params import growth_params_from_config
    from cgfem.protocol.material_day import apply_material_day

    cfg = _cfg("axisymmetric", 3)
    gp = growth_params_from_config(cfg)
    sp = build_specimen(cfg)
    p0, a0, f0 = sp.params, sp.assembler.params, sp.free_assembler.params
    for d in range(4):
        assert collagen_factor(gp, d) == 1.0
        assert material_for_day(p0, gp, d) is p0
        assert apply_material_day(sp, gp, d) == 1.0
        assert sp.params is p0 and sp.assembler.params is a0 and sp.free_assembler.params is f0
    gp_r = growth_params_from_config(_cfg("axisymmetric", 3, col={"remodeling_percent_per_day": 5}))
    assert apply_material_day(sp, gp_r, 2) == pytest.approx(0.95 ** 2, rel=1e-15)
    assert sp.params.mu == pytest.approx(p0.mu * 0.95 ** 2, rel=1e-15)
    np.testing.assert_allclose(sp.free_assembler.params.fib_mod, f0.fib_mod * 0.95 ** 2, rtol=1e-15)
    assert sp.params.alpha1 == p0.alpha1
    apply_material_day(sp, gp, 2)
    assert sp.params is p0


@pytest.mark.parametrize("kind", ["axisymmetric", "quarter_disk"])
def test_remodeling_matches_material_point(kind, tmp_path):
    """Trigger none (homogeneous unstimulated growth), r = 4 %/day, 3 days, postgrowth on day 3
    (0.3 um/s: on 6 layers the weakened specimen has no steady state at 0.5 um/s from day 2 on).
    Material point (tests/reference, scaled constants s^3 = 0.96^3, H^p = I/g_p, H^c = F0c/g_c):
    the FE stress-free map U = diag(a, a, b) of the state-free solve T^p + T^c = 0 (1e-10); the
    released (free, stress-free) specimen's height and diameter ratios b and a (1e-9); the confined
    compression: transfer to lam_t with T_zz = 0, then T_zz(lam_t (1 - eps)) (1e-8 MPa); the
    weakened network swells the free element (a, b larger than with r = 0)."""
    r, days = 4.0, 3
    cfg = _cfg(kind, days, "none", post=[days], col={"remodeling_percent_per_day": r}, velocity=0.3)
    tables = _run(cfg, tmp_path / "rm")
    st = _states(cfg, tmp_path / "rm")[days]
    g = cfg.protocol.growth.rates_percent_per_day.unstimulated
    gp, gc = np.cbrt((1 + g.pg / 100) ** days), np.cbrt((1 + g.col / 100) ** days)
    mat0 = material_1d(cfg)
    F0c = mat0.prestretch()
    Hp, Hc = (1 / gp,) * 3, tuple(c / gc for c in F0c)
    mat = dayloop.remodeled(mat0, (1 - r / 100) ** days)
    a, b = dayloop.stress_free_stretch(mat, Hp, Hc)
    a0, b0 = dayloop.stress_free_stretch(mat0, Hp, Hc)
    assert a > a0 * (1 + 1e-3) and b > b0 * (1 + 1e-3)
    U = st.growth.U
    np.testing.assert_allclose(U[:, 0, 0], a, rtol=1e-10)
    np.testing.assert_allclose(U[:, 2, 2], b, rtol=1e-10)
    np.testing.assert_allclose(U - np.diag([a, a, b])[None], 0.0, atol=1e-10)
    rel = tables["release"][0]
    assert rel["height_mm"] == pytest.approx(b * cfg.specimen.height_mm, rel=1e-9)
    assert rel["diameter_mm"] / cfg.specimen.diameter_mm == pytest.approx(a, rel=1e-9)
    assert abs(rel["edge_lift_um"]) < 1e-6
    # confined compression of the grown, remodeled element (radius held at the day-0 radius)
    from scipy.optimize import brentq

    Tzz = lambda lz: mat.stress_diag(lz, Hp, Hc, lam_r=1.0)[2]          # noqa: E731
    lam_t = brentq(Tzz, 0.8, 1.5, xtol=1e-15)
    assert tables["cc"][0]["strain"] == 0.0
    for row in tables["cc"]:
        if row["slice"] != "total":
            continue
        eps = row["strain"]
        assert row["stress_zz_MPa"] == pytest.approx(Tzz(lam_t * (1 - eps)), abs=1e-8), eps


def test_resume_with_feedback_and_remodeling(tmp_path):
    """Tresca trigger (non-homogeneous), matrix feedback n = 1.5 and remodeling 2 %/day: a run
    stopped after day 1 and resumed to day 3 has the checkpoints and tables of the uninterrupted
    run (the day index alone decides the collagen scale; the feedback needs only the growth state)."""
    from cgfem.io.rundir import check_resume, write_resolved_config

    kw = dict(growth={"rate_law": "matrix_feedback", "feedback_exponent": 1.5},
              col={"remodeling_percent_per_day": 2.0})
    full = _cfg("axisymmetric", 3, "tresca", **kw)
    a = _run(full, tmp_path / "a")
    short = _cfg("axisymmetric", 1, "tresca", **kw)
    b = tmp_path / "b"
    b.mkdir()
    write_resolved_config(b, short)
    _run(short, b)
    check_resume(b, full)
    tb = _run(full, b, resume=True)
    for ra, rb in zip(a["daily"], tb["daily"]):
        for k in ("pressure_drop_MPa", "supply_stress_zz_MPa", "max_tresca_MPa", "stimulated_fraction"):
            assert rb[k] == pytest.approx(ra[k], rel=1e-7, abs=1e-12), (k, ra["day"])
    for sa, sb in zip(_states(full, tmp_path / "a"), _states(full, b)):
        for k, v in sa.growth.to_arrays().items():
            np.testing.assert_allclose(sb.growth.to_arrays()[k], v, rtol=1e-12, atol=0, err_msg=k)
