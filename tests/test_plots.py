"""Figures 7-12 from synthetic tables and a tiny synthetic released-specimen VTU (cgfem.figures, cgfem plot)."""

import struct
import subprocess
import sys
from pathlib import Path

import click
import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from cgfem.errors import InputError
from cgfem import figures as plots
from cgfem.figures import sections
from cgfem_cli.plot_cmd import plot

ALL = ["fig7_profiles", "fig7_pressure_drop", "fig8_cc", "fig10_biochem", "fig9_geometry", "fig11_pg", "fig12_col"]
SLICES = ["total", "S", "M", "D"]


def png_size(path: Path) -> tuple[int, int]:
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def assert_figure(path: Path, name: str) -> None:
    path = Path(path)
    assert path.is_file() and path.name == f"{name}.png"
    assert path.stat().st_size > 10_000  # drawn, not blank
    w, h = plots.FIGSIZE[name]
    assert png_size(path) == (round(w * plots.DPI), round(h * plots.DPI))


# --------------------------------------------------------------------------- synthetic inputs
def daily_table(days=range(5)):
    return pd.DataFrame([dict(day=d, pressure_drop_MPa=0.29 + 0.02 * d, supply_stress_zz_MPa=-0.009 - 0.002 * d,
                              max_tresca_MPa=0.15, stimulated_fraction=0.25, max_compressive_strain=0.44,
                              newton_iterations=3, wall_s=1.0) for d in days])


def profiles_table(days=range(5), layers=6):
    rows = []
    for d in days:
        for i in range(1, layers + 1):
            z = 0.25 * (i - 0.5) / layers
            rows.append(dict(day=d, layer=i, z_mm=z, pressure_MPa=(0.29 + 0.02 * d) * (z / 0.25) ** 0.3,
                             tresca_MPa=0.15 * np.exp(-12 * z), stress_rr_MPa=-0.05, stress_tt_MPa=-0.05,
                             stress_zz_MPa=-0.1, stretch_zz=0.8, flux_um_per_s=0.5,
                             permeability_m2_per_Pa_s=3e-16, stimulated_fraction=float(i <= 2), phi_s=0.15))
    return pd.DataFrame(rows)


def slices_table(days=(0, 12)):
    rows = []
    for d in days:
        for s, f in zip(SLICES, (1.0, 0.97, 0.97, 1.06)):
            g = 1 + 0.4 * f * d / 12
            rows.append(dict(day=d, slice=s, H_A_15_MPa=0.20 * g, H_A_30_MPa=0.17 * g, H_A_45_MPa=0.26 * g,
                             k0_m2_per_Pa_s=2.46e-15 / g, M=8.88 - 0.1 * d / 12, gag_mg=0.1 * g, col_mg=0.3,
                             ww_mg=2.3, gag_per_wwi=0.0246 * g, col_per_wwi=0.0875 * (1 + 0.06 * d / 12),
                             gag_per_wwf=0.0246 * g / (1 + 0.02 * d), col_per_wwf=0.0875 / (1 + 0.02 * d),
                             phi_pg=0.014 * g, phi_col=0.064))
    return pd.DataFrame(rows)


def release_table(days=(0, 12)):
    return pd.DataFrame([dict(day=d, height_mm=0.29 * (1 + 0.009 * d), diameter_mm=3.2 * (1 + 0.004 * d),
                              edge_lift_um=4.0 * d, ww_mg=2.3 * (1 + 0.02 * d), wwi_mg=2.3, phi_pg=0.014,
                              phi_col=0.064) for d in days])


def released_mesh(nx=4, ny=2, nz=3, radius=1.6, height=0.29):
    """A tiny box of hexahedra (VTK order) with y = 0 as its symmetry plane, bent like a grown disk."""
    import meshio

    xs, ys, zs = np.linspace(0, radius, nx + 1), np.linspace(0, radius / 2, ny + 1), np.linspace(0, height, nz + 1)
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    nid = np.arange(len(pts)).reshape(nx + 1, ny + 1, nz + 1)
    hexes = [[nid[i, j, k], nid[i + 1, j, k], nid[i + 1, j + 1, k], nid[i, j + 1, k],
              nid[i, j, k + 1], nid[i + 1, j, k + 1], nid[i + 1, j + 1, k + 1], nid[i, j + 1, k + 1]]
             for i in range(nx) for j in range(ny) for k in range(nz)]
    hexes = np.array(hexes)
    zc = pts[hexes].mean(axis=1)[:, 2]
    u = np.column_stack([0.03 * pts[:, 0], 0.03 * pts[:, 1], 0.1 * pts[:, 2] + 0.047 * (pts[:, 0] / radius) ** 2])
    return meshio.Mesh(pts, [("hexahedron", hexes)], point_data={"displacement_mm": u},
                       cell_data={"phi_pg_norm": [1.6 - zc], "phi_col_norm": [1.15 - 0.3 * zc],
                                  "layer": [np.ones(len(hexes), dtype=np.int32)]})


def config_dict(kind="tresca"):
    return {"name": "t", "specimen": {"diameter_mm": 3.2, "height_mm": 0.29, "composition": {
        "water": {"volume_fraction": 0.886, "true_density_mg_per_mm3": 1.0},
        "col": {"volume_fraction": 0.064, "true_density_mg_per_mm3": 1.439},
        "gag": {"volume_fraction": 0.014, "true_density_mg_per_mm3": 1.852},
        "other": {"volume_fraction": 0.036, "true_density_mg_per_mm3": 1.351}}},
        "material": {"permeability": {"k0_m2_per_Pa_s": 2.46e-15, "M": 8.88}},
        "protocol": {"precompression": {"height_mm": 0.25},
                     "growth": {"trigger": {"kind": kind, "threshold_MPa": 0.07, "tresca": "difference"}}}}


def make_run(root: Path, tables=("daily", "profiles", "slices", "release"), vtu_days=(12,), config=True,
             release_days=(0, 12)) -> Path:
    (root / "tables").mkdir(parents=True, exist_ok=True)
    makers = {"daily": daily_table, "profiles": profiles_table, "slices": slices_table,
              "release": lambda: release_table(release_days)}
    for name in tables:
        makers[name]().to_csv(root / "tables" / f"{name}.csv", index=False)
    if config:
        (root / "config.resolved.yaml").write_text(yaml.safe_dump(config_dict()))
    for d in vtu_days:
        (root / "vtu").mkdir(exist_ok=True)
        released_mesh().write(root / "vtu" / f"released_day_{d:03d}.vtu")
    return root


# --------------------------------------------------------------------------- the figure functions
def test_each_figure_function(tmp_path):
    trig = config_dict()["protocol"]["growth"]["trigger"]
    ref = plots.day0_reference(config_dict())
    mesh = released_mesh()
    drawn = {
        "fig7_profiles": plots.fig7_profiles(profiles_table(), tmp_path / "fig7_profiles.png", trigger=trig,
                                             daily=daily_table(), supply_z_mm=0.25),
        "fig7_pressure_drop": plots.fig7_pressure_drop(daily_table(), tmp_path / "fig7_pressure_drop.png"),
        "fig8_cc": plots.fig8_cc(slices_table((0, 6, 12)), tmp_path / "fig8_cc.png", k0_day0=2.46e-15),
        "fig9_geometry": plots.fig9_geometry(release_table((6, 12)), tmp_path / "fig9_geometry.png", day0=ref),
        "fig10_biochem": plots.fig10_biochem(slices_table((12,)), tmp_path / "fig10_biochem.png", reference=ref),
        "fig11_pg": plots.fig11_pg(mesh, tmp_path / "fig11_pg.png", day=12),
        "fig12_col": plots.fig12_col(mesh, tmp_path / "fig12_col.png", day=12, scale=1.0, scale_part="nonuniform",
                                     z_stretch=4.0, mirror=False),
    }
    for name, path in drawn.items():
        assert_figure(path, name)


def test_figures_without_optional_inputs(tmp_path):
    """No trigger, no face values, no M column, no day-0 reference: still drawn."""
    assert_figure(plots.fig7_profiles(profiles_table(days=[3]), tmp_path / "fig7_profiles.png"), "fig7_profiles")
    sl = slices_table().drop(columns=["M"])
    assert_figure(plots.fig8_cc(sl, tmp_path / "fig8_cc.png"), "fig8_cc")
    assert_figure(plots.fig10_biochem(slices_table((12,)), tmp_path / "fig10_biochem.png"), "fig10_biochem")


def test_day0_reference_from_config():
    ref = plots.day0_reference(config_dict())
    wet = 0.886 * 1.0 + 0.064 * 1.439 + 0.014 * 1.852 + 0.036 * 1.351
    assert ref["gag_per_ww"] == pytest.approx(0.014 * 1.852 / wet)
    assert ref["col_per_ww"] == pytest.approx(0.064 * 1.439 / wet)
    assert (ref["height_mm"], ref["diameter_mm"], ref["edge_lift_um"]) == (0.29, 3.2, 0.0)
    assert plots.day0_reference(None) == {}


def test_fig9_needs_a_day0_reference(tmp_path):
    with pytest.raises(InputError, match="day-0"):
        plots.fig9_geometry(release_table((12,)), tmp_path / "f.png")
    with pytest.raises(InputError, match="grown"):
        plots.fig9_geometry(release_table((0,)), tmp_path / "f.png")
    # a day-0 row is the reference when present (config not needed)
    assert_figure(plots.fig9_geometry(release_table((0, 12)), tmp_path / "fig9_geometry.png"), "fig9_geometry")


def test_missing_columns_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="H_A_<pct>_MPa"):
        plots.fig8_cc(slices_table().drop(columns=["H_A_15_MPa", "H_A_30_MPa", "H_A_45_MPa"]), tmp_path / "f.png")
    with pytest.raises(InputError, match="pressure_MPa"):
        plots.fig7_profiles(profiles_table().drop(columns=["pressure_MPa"]), tmp_path / "f.png")
    with pytest.raises(InputError, match="displacement_mm"):
        mesh = released_mesh()
        del mesh.point_data["displacement_mm"]
        plots.fig11_pg(mesh, tmp_path / "f.png")
    assert not any(tmp_path.iterdir())


def test_released_section_is_the_y0_plane():
    mesh = released_mesh(nx=4, ny=2, nz=3)
    faces, values, pts, u = plots.released_section(mesh, "phi_pg_norm")
    assert faces.shape == (4 * 3, 4)
    assert np.all(pts[faces][:, :, 1] == 0.0)
    # each face is a proper (non self-intersecting) quad: positive shoelace area = cell width x height
    xz = pts[faces][:, :, [0, 2]]
    x, z = xz[:, :, 0], xz[:, :, 1]
    area = 0.5 * np.abs(np.sum(x * np.roll(z, -1, 1) - np.roll(x, -1, 1) * z, axis=1))
    assert area == pytest.approx(np.full(12, 0.4 * 0.29 / 3))
    assert values.shape == (12,)


def test_released_section_of_quads_equals_that_of_hexahedra():
    """An axisymmetric released VTU (the meridian's quads in y = 0) and a quarter-disk one (hexahedra)
    with the same section are read alike: the same faces (node ids, ordered around each face), values,
    points and displacements."""
    import meshio

    hexes = released_mesh(nx=4, ny=2, nz=3)
    faces, values, pts, u = plots.released_section(hexes, "phi_pg_norm")
    perm = np.random.default_rng(3).permutation(len(faces))
    quads = meshio.Mesh(hexes.points, [("quad", faces[perm][:, ::-1])], point_data=hexes.point_data,
                        cell_data={"phi_pg_norm": [values[perm]]})
    qf, qv, qp, qu = plots.released_section(quads, "phi_pg_norm")
    np.testing.assert_array_equal(qf, faces[perm])
    np.testing.assert_array_equal(qv, values[perm])
    np.testing.assert_array_equal(qp, pts)
    np.testing.assert_array_equal(qu, u)


def test_nonuniform_scaling_keeps_a_uniform_stretch_true():
    """An affine (uniform) deformation has no non-uniform part: any scale draws the true deformed section."""
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0, 1.6, 50), np.zeros(50), rng.uniform(0, 0.29, 50)])
    u = np.column_stack([0.04 * X[:, 0], np.zeros(50), 0.1 * X[:, 2] + 0.01])
    xy = sections._section_coordinates(X, u, 5.0, "nonuniform")
    assert xy == pytest.approx((X + u)[:, [0, 2]])
    assert sections._section_coordinates(X, u, 5.0, "displacement") == pytest.approx((X + 5 * u)[:, [0, 2]])


# --------------------------------------------------------------------------- the run folder
def test_plot_run_draws_every_figure(tmp_path):
    run = make_run(tmp_path / "run")
    result = plots.plot_run(run)
    assert [p.stem for p in result] == ALL
    assert result.skipped == []
    for path in result:
        assert path.parent == run / "figures"
        assert_figure(path, path.stem)


def test_plot_run_skips_missing_tables(tmp_path):
    run = make_run(tmp_path / "run", tables=("profiles",), vtu_days=(), config=False)
    out = tmp_path / "figs"
    result = plots.plot_run(run, out_dir=out)
    assert [p.name for p in result] == ["fig7_profiles.png"]
    assert sorted(p.name for p in out.iterdir()) == ["fig7_profiles.png"]
    notes = " | ".join(result.skipped)
    for missing in ("daily.csv", "slices.csv", "release.csv", "released_day_NNN.vtu", "config.resolved.yaml"):
        assert missing in notes
    # an empty run folder: nothing drawn, nothing raised
    (tmp_path / "empty").mkdir()
    assert list(plots.plot_run(tmp_path / "empty")) == []


def test_plot_run_release_without_day0_uses_the_config(tmp_path):
    run = make_run(tmp_path / "run", tables=("release",), vtu_days=(), release_days=(6, 12))
    assert [p.stem for p in plots.plot_run(run)] == ["fig9_geometry"]
    nocfg = make_run(tmp_path / "nocfg", tables=("release",), vtu_days=(), config=False, release_days=(12,))
    result = plots.plot_run(nocfg)
    assert list(result) == [] and any("no day-0 geometry" in n for n in result.skipped)


def test_plot_run_day_option(tmp_path):
    run = make_run(tmp_path / "run", vtu_days=(6, 12))
    result = plots.plot_run(run, out_dir=tmp_path / "d12", day=12)
    assert [p.stem for p in result] == ALL
    result = plots.plot_run(run, out_dir=tmp_path / "d6", day=6)  # released VTU of day 6 only
    assert [p.stem for p in result] == ["fig7_profiles", "fig7_pressure_drop", "fig11_pg", "fig12_col"]
    assert any("no day 6" in n for n in result.skipped) and any("on day 6" in n for n in result.skipped)


def test_corrupt_table_is_an_input_error(tmp_path):
    run = make_run(tmp_path / "run", tables=("daily",), vtu_days=())
    (run / "tables" / "profiles.csv").write_text("day,layer\n1,2\n3,4,5,6,7\n")
    with pytest.raises(InputError, match="corrupt"):
        plots.plot_run(run)
    with pytest.raises(InputError, match="not found"):
        plots.plot_run(tmp_path / "nowhere")


def test_importing_does_not_load_matplotlib():
    code = "import sys, cgfem.figures, cgfem_cli.plot_cmd; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# --------------------------------------------------------------------------- the click command
@pytest.fixture
def group():
    @click.group()
    def throwaway():
        pass

    throwaway.add_command(plot)
    return throwaway


def test_cli_plot(tmp_path, group):
    run = make_run(tmp_path / "run")
    res = CliRunner().invoke(group, ["plot", str(run)])
    assert res.exit_code == 0, res.output
    assert res.output.count("wrote ") == len(ALL)
    assert sorted(p.stem for p in (run / "figures").iterdir()) == sorted(ALL)
    small = make_run(tmp_path / "small", tables=("daily",), vtu_days=(6, 12))
    out = tmp_path / "elsewhere"
    res = CliRunner().invoke(group, ["plot", str(small), "--out", str(out), "--day", "12", "--scale", "2",
                                     "--scale-part", "nonuniform", "-q"])
    assert res.exit_code == 0 and res.output == ""
    assert sorted(p.stem for p in out.glob("*.png")) == ["fig11_pg", "fig12_col", "fig7_pressure_drop"]


def test_cli_plot_notes_and_errors(tmp_path, group):
    run = make_run(tmp_path / "run", tables=("daily",), vtu_days=(), config=False)
    res = CliRunner().invoke(group, ["plot", str(run)])
    assert res.exit_code == 0
    assert "wrote" in res.output and "skipped fig7_profiles: no tables/profiles.csv" in res.output
    (tmp_path / "empty").mkdir()
    res = CliRunner().invoke(group, ["plot", str(tmp_path / "empty")])
    assert res.exit_code == 2 and "error:" in res.output and "nothing to draw" in res.output
    res = CliRunner().invoke(group, ["plot", str(tmp_path / "nowhere")])
    assert res.exit_code == 2 and "error:" in res.output
    res = CliRunner().invoke(group, ["plot", "--help"])
    assert res.exit_code == 0 and "--day" in res.output and "--out" in res.output
