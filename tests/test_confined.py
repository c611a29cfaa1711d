"""The confined steps through the exact column (cgfem/protocol/confined.py) give the answers of the
model's Newton path they replace, and the mesh-converged capacity verdicts (cgfem/protocol/capacity.py).

* the mapped column state of every radially confined step solves the model's discrete equations to
  round-off (both discretisations);
* the daily, profiles, cc, slices and release tables of the column route equal those of the model
  Newton path (`predictor.ROUTE = False`) to solver tolerance, for both triggers and both mesh kinds
  on CI-sized meshes and for the shipped shear study case; a laterally non-uniform specimen falls
  back to the model Newton (the same tables bit for bit);
* per-layer growth equals per-element growth; the column's pressure-controlled capacity equals the
  model's; refined columns converge to the exact 1D capacity (tests/reference/oned.py);
* a disk with a steady state at 24 and 48 but not at 12 layers is a mesh verdict, not
  no_steady_state, and refine_on_capacity reruns it to done.
"""

from __future__ import annotations

import json
import math
from contextlib import contextmanager

import numpy as np
import pandas as pd
import pytest
from reference import oned
from reference.material_1d import Material1D
from support import limited_threads, small_config

import cgfem
from cgfem.errors import ConfigError, MeshLimitError
from cgfem.protocol import confined, predictor
from cgfem.protocol import permeation as pm
from cgfem.protocol.specimen import build_specimen, day0_growth_state
from cgfem.state import GrowthState

V = 5e-4
#: relative tolerance of the equality tests (of each column's largest value): the Newton path stops
#: at its rtol 1e-8 (relative to the first residual) in every confined step; the column route is
#: converged to round-off. Measured worst differences: daily 7e-10 .. 6e-9, profiles 2e-9 .. 6e-9,
#: cc, slices, release below 1e-13 (the transfer state of the Newton path is polished to 1e-12).
RTOL = {"daily": 1e-7, "profiles": 1e-7, "cc": 1e-9, "slices": 1e-9, "release": 1e-9}
#: absolute floors of columns that vanish (edge lift of homogeneous growth, um; strain at 0 %)
ATOL = {"edge_lift_um": 1e-9, "slice_strain": 1e-12}
SKIP = {"wall_s", "newton_iterations"}      # solver effort and machine time, not answers


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with limited_threads(1):
        yield


@contextmanager
def route(on: bool):
    old = predictor.ROUTE
    predictor.ROUTE = on
    try:
        yield
    finally:
        predictor.ROUTE = old


def worst_differences(a: dict, b: dict) -> dict:
    """Per table: (largest |a - b| / (largest |b| of the column) over the columns, column)."""
    out = {}
    for name in a:
        x, y = a[name], b[name]
        assert list(x.columns) == list(y.columns) and len(x) == len(y), name
        worst = (0.0, "")
        for c in x.columns:
            if not pd.api.types.is_numeric_dtype(y[c]):
                assert list(x[c]) == list(y[c]), (name, c)
                continue
            if c in SKIP or len(x) == 0:
                continue
            u, w = x[c].to_numpy(float), y[c].to_numpy(float)
            assert np.array_equal(np.isnan(u), np.isnan(w)), (name, c)
            if np.isnan(w).all():
                continue
            d = np.nanmax(np.abs(u - w))
            d = max(d - ATOL.get(c, 0.0), 0.0) / max(np.nanmax(np.abs(w)), 1e-300)
            worst = max(worst, (float(d), c))
        out[name] = worst
    return out


def both_paths(cfg):
    with route(True):
        fast = cgfem.evaluate(cfg)
    with route(False):
        ref = cgfem.evaluate(cfg)
    assert fast.status == ref.status == "done", (fast.reason, ref.reason)
    return fast, ref


def ci_config(kind, trigger, days=3, **mesh):
    trig = {"kind": trigger}
    if trigger == "permeation_velocity":
        trig["threshold_um_per_s"] = 0.25      # every element stimulated (uniform flux 0.5 um/s)
    over = {"protocol": {"growth": {"days": days, "trigger": trig}},
            "postgrowth": {"days": [0, days]}, "output": {"vtu": False, "figures": False}}
    return small_config(over, kind=kind, **{"n_thickness": 6, "n_radial": 3, **mesh})


# ------------------------------------------------------------------------------ exactness
@pytest.mark.parametrize("kind", ["axisymmetric", "quarter_disk"])
def test_mapped_column_states_solve_the_model_equations(kind):
    sp = build_specimen(small_config(kind=kind, n_thickness=6, n_radial=3))
    gs = day0_growth_state(sp)
    m = sp.model
    # a layered growth state (every layer its own, laterally uniform)
    g = 1.0 + 0.02 * np.arange(6)[m.mesh.layer]
    gs = GrowthState(gs.Hp / g[:, None, None], gs.Hc / np.sqrt(g)[:, None, None], gs.phi_s_ref * g)
    x0 = np.zeros(m.ndof)
    with route(True):
        xd, st = confined.drained_equilibrium(sp, x0, gs, platen_from=0.29, platen_to=0.25, name="pre")
        assert st.extra.get("route") == "column" and st.factorizations == 0
        xs, st = confined.permeate_steady(sp, xd, gs, V)
        assert st.extra.get("route") == "column"
        xt, _ = confined.transfer(sp, xd, gs, m.bc("bioreactor_drained"), m.bc("cc_transfer"),
                                  name="transfer")
        xc, _ = confined.compress(sp, xt, gs, m.bc("bioreactor_drained"), 0.2, name="cc")
    sc = sp.scales(V)
    for x, dm, v in ((xd, m.bc("bioreactor_drained"), 0.0), (xs, m.bc("permeation"), V),
                     (xt, m.bc("cc_transfer"), 0.0), (xc, m.bc("bioreactor_drained"), 0.0)):
        ev = sp.assembler.assemble(x, dm, gs, steady=True, velocity=v, with_tangent=False)
        is_p = dm.is_pressure
        assert np.abs(ev.R[~is_p]).max() < 1e-12 * sc.force
        if is_p.any():
            assert np.abs(ev.R[is_p]).max() < 1e-12 * sc.flow
    # table fields from the layers equal the model's evaluation of the mapped state
    from cgfem.protocol.fields import platen_stress
    from cgfem.protocol.specimen import centroid_fields

    for x in (xs, xc):
        a, b = confined.centroid_fields(sp, x, gs), centroid_fields(sp, x, gs)
        for f in ("F", "J", "T", "principal", "p", "w", "k", "phi_s", "centroid"):
            u, w = getattr(a, f), getattr(b, f)
            assert np.abs(u - w).max() <= 1e-12 * max(np.abs(w).max(), 1e-30), f
        assert math.isclose(confined.platen_stress(sp, x, gs), platen_stress(sp, x, gs),
                            rel_tol=1e-11, abs_tol=1e-15)
        assert np.allclose(confined.element_volumes(sp, x, gs), m.element_volumes(x),
                           rtol=1e-13, atol=0)


def test_anisotropic_layers_are_not_exact_on_the_meridian_model():
    """With gamma1 != gamma2 the in-plane stress is not isotropic: the laterally uniform state does
    not satisfy the hoop equilibrium of the axisymmetric model, and the route steps aside."""
    cfg = small_config({"material": {"col": {"gamma1_MPa": 0.8}}}, kind="axisymmetric",
                       n_thickness=3, n_radial=3)
    sp = build_specimen(cfg)
    gs = day0_growth_state(sp)
    with route(True):
        x, st = confined.drained_equilibrium(sp, np.zeros(sp.model.ndof), gs, platen_from=0.29,
                                             platen_to=0.25, name="pre")
    assert st.extra.get("route") != "column"
    u, _ = sp.model.split(x)
    assert np.abs(u[:, 0]).max() > 1e-8          # the radial displacement the column cannot have


# ------------------------------------------------------------------------------ equality of tables
@pytest.mark.parametrize("kind", ["axisymmetric", "quarter_disk"])
@pytest.mark.parametrize("trigger", ["tresca", "permeation_velocity"])
def test_column_route_tables_equal_newton_path(kind, trigger):
    fast, ref = both_paths(ci_config(kind, trigger))
    worst = worst_differences(fast.tables, ref.tables)
    for name, (d, col) in worst.items():
        assert d <= RTOL[name], (name, col, d)
    routed = [s for s in fast.info["steps"] if s.get("extra", {}).get("route") == "column"]
    assert len(routed) >= 2 * 3 + 1                      # every permeation and re-equilibration
    assert fast.info["dofmaps"].get("permeation", {}).get("factorizations", 0) == 0


def test_shipped_shear_case_equals_newton_path():
    from cgfem.study.spec import load_study

    cfg = load_study("configs/study_power_shear.yaml").cases[0].cfg
    fast, ref = both_paths(cfg)
    worst = worst_differences(fast.tables, ref.tables)
    for name, (d, col) in worst.items():
        assert d <= RTOL[name], (name, col, d)


def test_transient_mode_through_the_column_equals_newton_path():
    over = {"protocol": {"growth": {"days": 1}, "permeation": {"mode": "transient", "ramp_s": 200}},
            "postgrowth": {"days": []}, "output": {"vtu": False, "figures": False}}
    fast, ref = both_paths(small_config(over, kind="axisymmetric", n_thickness=6, n_radial=3))
    worst = worst_differences(fast.tables, ref.tables)
    assert worst["daily"][0] <= 1e-7 and worst["profiles"][0] <= 1e-7, worst


def test_nonuniform_specimen_falls_back_to_the_model_newton(monkeypatch):
    """Growth stimulated in the inner half of the drain layer only: the layers are no longer
    laterally uniform, every confined step after the first growth is the model's Newton (the column
    only its predictor) and the tables are those of the Newton path (day 0, still uniform, went
    through the column)."""
    from cgfem.protocol import runner

    real = runner.stimulated_mask

    def inner_drain(trigger, cf):
        r = np.hypot(cf.centroid[:, 0], cf.centroid[:, 1])
        return real(trigger, cf) | ((cf.centroid[:, 2] < 0.05) & (r < 0.8))

    monkeypatch.setattr(runner, "stimulated_mask", inner_drain)
    cfg = ci_config("axisymmetric", "tresca", days=2)
    fast, ref = both_paths(cfg)
    for name, (d, col) in worst_differences(fast.tables, ref.tables).items():
        assert d <= RTOL[name], (name, col, d)
    assert fast.tables["release"]["edge_lift_um"].abs().max() > 1.0      # not homogeneous
    later = [s for s in fast.info["steps"] if s.get("day", 0) >= 1 and s["name"] != "precompression"]
    assert later and all(s.get("extra", {}).get("route") != "column" for s in later)


def test_growth_per_layer_equals_growth_per_element():
    from cgfem.growth.params import growth_params_from_config
    from cgfem.growth.state import SpecimenGrowth, grow

    cfg = small_config(kind="axisymmetric", n_thickness=6, n_radial=4)
    sp = build_specimen(cfg)
    gp = growth_params_from_config(cfg)
    sg = SpecimenGrowth.day0(gp, sp.model.element_volumes(), sp.F0c)
    stim = sp.mesh.layer < 2
    for _ in range(2):
        a, ra = confined.grow(sp, sg, stim, gp, sp.params)
        b, rb = grow(sg, stim, gp, sp.params)
        for f in ("U", "F0p", "F0c", "m_gag", "m_col", "m_other", "V0", "Jg_pg", "Jg_col"):
            u, w = getattr(a, f), getattr(b, f)
            assert np.abs(u - w).max() <= 1e-14 * np.abs(w).max(), f
        assert np.array_equal(a.stimulated_days, b.stimulated_days)
        assert ra.iterations_max == rb.iterations_max and ra.failed == rb.failed == 0
        sg, stim = b, sp.mesh.layer < 3


# ------------------------------------------------------------------------------ capacity
def _day0(law="exponential", n=12, **material):
    over = {"material": {"permeability": {"law": law, **material}}}
    sp = build_specimen(small_config(over, kind="axisymmetric", n_thickness=n, n_radial=2))
    gs = day0_growth_state(sp)
    with route(True):
        x, _ = confined.drained_equilibrium(sp, np.zeros(sp.model.ndof), gs, platen_from=0.29,
                                            platen_to=0.25, name="pre")
    return sp, gs, x


@pytest.mark.parametrize("law", ["exponential", "holmes_mow"])
def test_column_capacity_equals_the_discrete_1d_capacity(law):
    """The column's pressure-controlled continuation on a 6-layer day-0 disk against the largest
    steady flux of the independent discrete 1D model of the same cells
    (tests/reference/dayloop.discrete_capacity): the fold of the flux with Eq. (6), the closing of
    the drain-side pores with the exponential law. The model's own continuation (the reference path)
    lands below it: it refines only on the high-pressure side of its best point and stops at the
    first fall of the flux (with the exponential law on 6 layers a local peak at 0.52 um/s, the
    capacity 1.50 um/s where the pores close)."""
    from reference.dayloop import discrete_capacity

    sp, gs, x = _day0(law, n=6)
    with route(True):
        fc = pm.flux_capacity(sp, x, gs, 10e-3)
    with route(False):
        ref = pm.flux_capacity(sp, x, gs, 10e-3)
    mat = Material1D(law=law)
    exact = discrete_capacity(oned.day0_rows(6, mat), 0.25, 0.29, mat)
    assert math.isclose(fc.max_flux_mm_per_s, exact, rel_tol=1e-5), (fc.max_flux_mm_per_s, exact)
    assert ("decreases" if law == "holmes_mow" else "pores close") in fc.reason
    assert ref.max_flux_mm_per_s <= fc.max_flux_mm_per_s * (1 + 1e-9)
    if law == "holmes_mow":
        assert ref.max_flux_mm_per_s >= 0.98 * fc.max_flux_mm_per_s


@pytest.mark.parametrize("law", ["exponential", "holmes_mow"])
def test_refined_columns_converge_to_the_exact_1d_capacity(law):
    """The mesh-converged capacity of the day-0 disk against the largest steady flux of the exact 1D
    model (tests/reference/oned.py: the flux at which the drain-side pores close, or the fold)."""
    from cgfem.protocol.capacity import capacity_convergence

    sp, gs, x = _day0(law)
    col = predictor.column_for(sp, gs)
    conv = capacity_convergence(col, col.restrict(x)[0], V)
    assert conv.is_converged and conv.layers >= 96
    exact = oned.max_steady_velocity(material=Material1D(law=law), n_layers=12)
    assert abs(conv.converged / exact - 1) < 0.01, (conv.levels, exact)
    assert abs(conv.levels[0][2] / exact - 1) > 0.05          # 12 layers are far from it


def _mesh_limited(n=12, days=1, pg=()):
    over = {"material": {"permeability": {"k0_m2_per_Pa_s": 1.0e-15}},
            # contact_check off: this impermeable disk's supply platen stress turns tensile at
            # 0.5 um/s (a contact_lost verdict); the capacity is what these tests are about
            "protocol": {"growth": {"days": days}, "contact_check": False}, "postgrowth": {"days": list(pg)},
            "output": {"vtu": False, "figures": False}}
    return small_config(over, kind="axisymmetric", n_thickness=n, n_radial=3)


def test_mesh_limit_is_reported_as_a_mesh_verdict():
    """k0 = 1e-15 m^2/(Pa s) on day 0 at 0.5 um/s: 12 layers carry at most 0.48 um/s, 24 and 48
    layers more than 0.5 (the column capacities of 12, 24, 48 layers)."""
    r = cgfem.evaluate(_mesh_limited())
    assert r.status == "failed" and r.reason.startswith("day 0: mesh: this mesh carries at most 0.48")
    assert "no steady state" not in r.reason and "(converged)" in r.reason
    assert isinstance(r.error, MeshLimitError) and r.error.n_thickness == 24
    assert r.error.capacity_mesh < V <= r.error.capacity_converged
    assert "mesh.n_thickness = 24 represents it" in r.reason
    fine = cgfem.evaluate(_mesh_limited(n=48, days=0))
    assert fine.status == "done"                    # a steady state at 48 layers
    assert cgfem.evaluate(_mesh_limited(n=24, days=0)).status == "done"


def test_refine_on_capacity_reruns_the_case_to_done(tmp_path):
    from cgfem.config import dump_config
    from cgfem.study.execute import run_case

    cfg = _mesh_limited(days=1, pg=[1])
    out = run_case(str(tmp_path / "a"), dump_config(cfg), refine=True)
    assert out["status"] == "done" and out["mesh_n_thickness"] == 24, out
    info = json.loads((tmp_path / "a" / "case.json").read_text())
    assert info["mesh_n_thickness"] == 24
    assert "n_thickness: 24" in (tmp_path / "a" / "config.resolved.yaml").read_text()
    assert len(pd.read_csv(tmp_path / "a" / "tables" / "profiles.csv").query("day == 0")) == 24
    plain = run_case(str(tmp_path / "b"), dump_config(cfg), refine=False)
    assert plain["status"] == "failed" and plain["reason"].startswith("day 0: mesh:")
    assert plain["mesh_n_thickness"] == 12


def test_no_steady_state_means_the_converged_capacity_is_below_the_velocity():
    over = {"material": {"permeability": {"k0_m2_per_Pa_s": 3.0e-16}},
            "protocol": {"growth": {"days": 0}}, "postgrowth": {"days": []},
            "output": {"vtu": False, "figures": False}}
    r = cgfem.evaluate(small_config(over, kind="axisymmetric", n_thickness=12, n_radial=2))
    assert r.status == "no_steady_state", r.reason
    assert "converged:" in r.reason and "this mesh:" in r.reason
    conv = float(r.reason.split("carries is ")[1].split(" um/s")[0])
    mesh = float(r.reason.split("this mesh: ")[1].split(" um/s")[0])
    assert mesh < conv < 0.5


def test_refine_on_capacity_is_checked():
    from cgfem.study.spec import load_study_dict

    data = {"name": "s", "base": "paper_shear.yaml", "design": "monte_carlo", "samples": 2,
            "vary": [{"key": "material.pg.alpha1_MPa", "distribution": "lognormal", "mean": 0.046,
                      "cv": 0.2}], "refine_on_capacity": "yes"}
    with pytest.raises(ConfigError) as e:
        load_study_dict(data, "configs")
    assert str(e.value).startswith("refine_on_capacity:") and "\n" not in str(e.value)
    assert load_study_dict({**data, "refine_on_capacity": True}, "configs").spec.refine_on_capacity
