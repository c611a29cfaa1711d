"""The axisymmetric model (`mesh.kind: axisymmetric`): tangent, geometry, equality with the 3D quarter
disk on every radially confined quantity, mesh convergence against the independent 1D solution,
and its files (VTU, resume)."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from reference import oned
from reference.material_1d import Material1D
from support import limited_threads, small_config

from cgfem.io.tables import read_csv_rows
from cgfem.protocol.permeation import drained_equilibrium, permeate_steady, supply_pressure
from cgfem.protocol.runner import run_experiment
from cgfem.protocol.specimen import build_specimen, centroid_fields, day0_growth_state
from cgfem.state import GrowthState

H0, H_PLATEN = 0.29, 0.25
R0 = 1.6


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Small meshes: threads only add synchronisation cost on a busy 2-core machine."""
    with limited_threads(1):
        yield


def axi_config(overrides=None, **mesh):
    return small_config(overrides, kind="axisymmetric", **mesh)


# ===================================================================== kernels and geometry
@pytest.mark.parametrize("steady", [True, False])
def test_axi_tangent_matches_central_differences(steady):
    """The exact tangent of the axisymmetric residual (solid, pressure, hoop and supply-face terms)
    against central differences, in a grown residually stressed state with radial motion."""
    rng = np.random.default_rng(3)
    sp = build_specimen(axi_config(n_thickness=3, n_radial=3))
    m = sp.model
    gs = day0_growth_state(sp)
    gs = GrowthState(gs.Hp / 1.02, gs.Hc / 1.005, gs.phi_s_ref * 1.05)
    dm = m.dofmap("fd", p_fixed="drain", supply_uz=False, rim_radial=False)
    x = np.zeros(m.ndof)
    u, p = m.split(x)
    X = m.mesh.p
    u[:, 0] = 0.02 * rng.standard_normal(m.nnodes) * 0.29 * X[0] / R0   # u_r = 0 on the axis
    u[:, 2] = 0.02 * rng.standard_normal(m.nnodes) * 0.29 - 0.1 * X[2]
    p[:] = 0.05 * rng.standard_normal(m.nnodes)
    Jn = np.linalg.det(m.deformation(x)) * 1.01
    kw = dict(steady=steady, velocity=5e-4, Jn=Jn, dt=7.0, current_area=True)
    ev = sp.assembler.assemble(x, dm, gs, **kw)
    assert ev.ok
    K = ev.K.toarray()
    h = 1e-7
    Kfd = np.empty_like(K)
    for j, d in enumerate(dm.free):
        e = np.zeros(m.ndof)
        e[d] = h
        Rp = sp.assembler.assemble(x + e, dm, gs, with_tangent=False, **kw).R
        Rm = sp.assembler.assemble(x - e, dm, gs, with_tangent=False, **kw).R
        Kfd[:, j] = (Rp - Rm) / (2 * h)
    err = np.abs(K - Kfd).max() / np.abs(K).max()
    assert err < 1e-6, err


def test_axi_geometry_is_the_whole_disk():
    sp = build_specimen(axi_config(n_thickness=3, n_radial=5))
    m = sp.model
    assert m.bases.vol.sum() == pytest.approx(np.pi * R0 ** 2 * H0, rel=1e-12)
    assert m.face_area("supply") == pytest.approx(np.pi * R0 ** 2, rel=1e-12)
    assert m.column_weights().sum() == pytest.approx(np.pi * R0 ** 2, rel=1e-12)
    assert m.specimen_scale == 1.0
    # a uniform radial expansion u_r = eps R: F = diag(1 + eps, 1 + eps, 1) exactly
    x = np.zeros(m.ndof)
    m.split(x)[0][:, 0] = 0.01 * m.mesh.p[0]
    F = m.deformation(x)
    assert np.allclose(F, np.diag([1.01, 1.01, 1.0]), atol=1e-13)
    # current volume of that state: (1.01)^2 of the reference, exact with 2x2 Gauss
    V = np.einsum("eq,eq->", np.linalg.det(F), m.bases.dV)
    assert V == pytest.approx(1.01 ** 2 * np.pi * R0 ** 2 * H0, rel=1e-12)


def test_axi_constraints_axis_and_wall():
    sp = build_specimen(axi_config())
    m = sp.model
    axis, rim = m.mesh.nodes("axis"), m.mesh.nodes("outer")
    for name in ("bioreactor_drained", "permeation", "cc_transfer", "free_swelling"):
        mask = m.constraint_mask(**m.bc_spec(name))
        assert mask[1::4].all()                            # no torsion
        assert mask[4 * axis].all()                        # u_r = 0 on the axis
        assert mask[4 * rim].all() == (name != "free_swelling")
    spec = m.bc_spec("free_swelling")
    mask = m.constraint_mask(**spec)
    assert mask.reshape(-1, 4)[:, 2].sum() == 1 and spec["pin_axial_node"] in axis


def test_azimuthal_average_equals_radial_frame_when_confined():
    """At an in-plane isotropic stretch the fibre frame's azimuth is irrelevant: the averaged
    families give the nine families' stress exactly; at an anisotropic stretch they differ."""
    from cgfem.constitutive import kernels as ck
    from cgfem.constitutive.params import material_params_from_config
    from cgfem.fem.axisymmetric import azimuthal_average_params

    prm = material_params_from_config(axi_config())
    avg = azimuthal_average_params(prm, 12)
    assert avg.fib_dir.shape == (108, 3) and avg.fib_mod.sum() == pytest.approx(prm.fib_mod.sum())
    Hp, Hc = np.eye(3)[None], np.diag([1.06, 1.06, 1.09])[None]

    def cauchy(p, F):
        T = np.empty((1, 1, 3, 3))
        ck.solid_cauchy(np.asarray(F, float)[None, None], Hp, Hc, p.alpha1, p.alpha2, p.mu, p.fib_dir,
                        p.fib_mod, T, np.zeros((1, 1), np.int8))
        return T[0, 0]

    for F in (np.diag([1.0, 1.0, 0.86]), np.diag([1.03, 1.03, 1.1])):
        assert np.allclose(cauchy(avg, F), cauchy(prm, F), rtol=0, atol=1e-13)
    F = np.diag([1.05, 0.98, 0.9])
    assert np.abs(cauchy(avg, F) - cauchy(prm, F)).max() > 1e-4


# ===================================================================== the same physics as 3D
def _run(cfg, tmp: Path) -> dict:
    run_experiment(cfg, tmp, quiet=True)
    return {n: read_csv_rows(tmp / "tables" / f"{n}.csv")
            for n in ("daily", "profiles", "cc", "slices", "release")}


SKIP = {"wall_s", "newton_iterations"}
EXTENSIVE = {"gag_mg", "col_mg", "ww_mg", "wwi_mg"}       # scale with the mesh's volume
#: slices.csv columns measured on the released (free-swelling, not radially confined) specimen
RELEASED = {"ww_mg", "gag_per_wwf", "col_per_wwf", "phi_pg", "phi_col"}


def _assert_tables_equal(ax, qd, names, vol_ratio, rtol=1e-6):
    """Every column of the confined tables to rtol of the column's magnitude; extensive columns
    after scaling by the meshes' volume ratio (the 3D O-grid is a polygon inside the circle)."""
    worst = {}
    for name in names:
        a, b = ax[name], qd[name]
        assert len(a) == len(b) > 0, name
        cols = [k for k in a[0] if k not in SKIP and isinstance(a[0][k], float)
                and not (name == "slices" and k in RELEASED)]
        for k in cols:
            va = np.array([r[k] for r in a], float)
            vb = np.array([r[k] for r in b], float)
            if k in EXTENSIVE:
                va = va / vol_ratio
            ok = np.isfinite(vb)
            assert np.array_equal(ok, np.isfinite(va)), (name, k)
            scale = max(np.abs(vb[ok]).max(), 1e-300) if ok.any() else 1.0
            err = float(np.abs(va[ok] - vb[ok]).max() / scale) if ok.any() else 0.0
            worst[f"{name}.{k}"] = err
            assert err < rtol, (name, k, err)
        for k in a[0]:
            if isinstance(a[0][k], str):
                assert [r[k] for r in a] == [r[k] for r in b], (name, k)
    return worst


def _protocol(trigger: str, days: int, pg_days):
    trig = ({"kind": "tresca", "threshold_MPa": 0.07} if trigger == "tresca"
            else {"kind": "permeation_velocity", "threshold_um_per_s": 0.25})
    return {"protocol": {"permeation": {"mode": "steady"}, "growth": {"days": days, "trigger": trig}},
            "postgrowth": {"days": list(pg_days)}, "output": {"vtu": False, "figures": False}}


def _equal_3d(trigger, days, pg_days, tmp_path):
    over = _protocol(trigger, days, pg_days)
    qd_cfg = small_config(over, n_thickness=6, n_radial=3)
    ax_cfg = axi_config(over, n_thickness=6, n_radial=3)
    qd = _run(qd_cfg, tmp_path / "qd")
    ax = _run(ax_cfg, tmp_path / "ax")
    vol = (build_specimen(ax_cfg).model.bases.vol.sum()
           / (build_specimen(qd_cfg).model.bases.vol.sum() * 4.0))
    return _assert_tables_equal(ax, qd, ("daily", "profiles", "cc", "slices"), vol)


@pytest.mark.parametrize("trigger", ["tresca", "permeation_velocity"])
def test_axi_equals_quarter_disk_12_days(trigger, tmp_path):
    """Both paper triggers, 12 days, postgrowth on days 6 and 12, the same 6 layers: daily,
    profiles, cc and the CC / composition columns of slices agree to 1e-6 of each column."""
    worst = _equal_3d(trigger, 12, [6, 12], tmp_path)
    assert max(worst.values()) < 1e-6


# ===================================================================== convergence to 1D
@functools.lru_cache(maxsize=None)
def _ref():
    return oned.solve_permeation(0.5e-3, material=Material1D(law="exponential"), n_layers=1,
                                 h=H_PLATEN, H0=H0)


def _axi_error(nt: int) -> float:
    sp = build_specimen(axi_config(n_thickness=nt, n_radial=2))
    gs = day0_growth_state(sp)
    x, _ = drained_equilibrium(sp, np.zeros(sp.model.ndof), gs, platen_from=H0,
                               platen_to=H_PLATEN, name="precompression")
    x, _ = permeate_steady(sp, x, gs, 0.5e-3)
    cf = centroid_fields(sp, x, gs)
    L = sp.mesh.layer
    lam = np.array([cf.F[L == i, 2, 2].mean() for i in range(nt)])
    ref = _ref()
    Zc = (np.arange(nt) + 0.5) * H0 / nt
    dp_err = abs(supply_pressure(sp, x) - ref.pressure_drop) / ref.pressure_drop
    return dp_err, float(np.abs(lam - ref.lam(Zc)).max())


def _orders(layers):
    errs = [_axi_error(n) for n in layers]
    orders = [[math.log(a[i] / b[i]) / math.log(2.0) for i in range(2)]
              for a, b in zip(errs[:-1], errs[1:])]
    return errs, orders


def test_axi_convergence_12_to_96_layers():
    errs, orders = _orders([12, 24, 48, 96])
    assert errs[2][0] < 0.01 and errs[3][0] < errs[2][0]
    for o in orders:
        assert 1.8 < o[0] < 3.2, orders


# ===================================================================== files, resume, input
def test_axi_run_writes_meridian_vtu_and_resumes_identically(tmp_path):
    import meshio

    over = _protocol("tresca", 2, [2])
    over["output"] = {"vtu": True, "figures": False}
    cfg = axi_config(over, n_thickness=6, n_radial=4)
    full = _run(cfg, tmp_path / "full")
    m = meshio.read(tmp_path / "full" / "vtu" / "day_002.vtu")
    assert m.cells[0].type == "quad" and m.cells[0].data.shape == (24, 4)
    assert np.allclose(m.points[:, 1], 0.0) and m.points[:, 0].max() == pytest.approx(R0)
    assert "pressure_MPa" in m.point_data and "tresca_MPa" in m.cell_data
    r = meshio.read(tmp_path / "full" / "vtu" / "released_day_002.vtu")
    assert r.cells[0].type == "quad"
    # interrupted after day 1: drop the last checkpoint, resume
    part = tmp_path / "part"
    run_experiment(cfg, part, quiet=True)
    (part / "checkpoints" / "day_002.npz").unlink()
    run_experiment(cfg, part, resume=True, quiet=True)
    again = {n: read_csv_rows(part / "tables" / f"{n}.csv") for n in ("daily", "slices")}
    for n in ("daily", "slices"):
        for ra, rb in zip(full[n], again[n]):     # repr: the last day's empty rate fields are NaN == NaN
            assert {k: repr(v) for k, v in ra.items() if k not in SKIP} == \
                   {k: repr(v) for k, v in rb.items() if k not in SKIP}


@pytest.mark.parametrize("sets, key", [
    (["mesh.kind=cylinder"], "mesh.kind"),
    (["mesh.kind=axisymmetric", "mesh.n_radial=1"], "mesh.n_radial"),
    (["mesh.kind=axisymmetric", "mesh.fiber_frame=helical"], "mesh.fiber_frame"),
    (["mesh.kind=axisymmetric", "mesh.azimuth_samples=1"], "mesh.azimuth_samples"),
    (["mesh.fiber_frame=azimuthal_average"], "mesh.fiber_frame"),  # an axisymmetric option on 3D
    (["mesh.azimuth_samples=6"], "mesh.azimuth_samples"),
    (["mesh.kind=axisymmetric", "mesh.n_thickness=4"], "mesh.n_thickness"),   # not a multiple of 3
])
def test_axi_bad_mesh_input_is_one_line_exit_2(sets, key, tmp_path):
    from click.testing import CliRunner

    from cgfem_cli.main import cli

    cfg = Path(__file__).resolve().parents[1] / "configs" / "smoke.yaml"
    out = tmp_path / "never"
    args = ["run", str(cfg), "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2, res.output
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {key}:"), res.output
    assert not out.exists()
