"""The four postgrowth experiments (paper Sec. 2.6, Figs. 5-6, 8-12) on a day's checkpoint.

For growth day d, `checkpoints/day_{d:03d}.npz` holds the specimen with d growth increments, drained
in the bioreactor (radius held at the chamber wall, drain u_z = 0, supply platen at the
precompression height). Then, all drained (p = 0, equilibrium points only, as the paper):

1. transfer to the CC chamber: radius still held, drain u_z = 0, supply face free axially; the
   platen reaction is applied as a dead load and reduced to zero by continuation. The mean
   supply-face node height is the CC reference height h_ref;
2. confined compression: supply face flat at h_ref (1 - eps) for each postgrowth.cc_strains eps
   (continuation from the transferred state, one offset after the other); per slice (S, M, D) and
   total: stress_zz, the slice's own strain from its nodal heights, secant H_A, average void
   ratio, permeability of the run's law with the day-0 constants; (k0, M) refitted with the same law
   re-referenced at the transferred (0 %) void ratio;
3. release: from the transferred state, every constraint except the symmetry planes and u_z of the
   drain node on the axis is removed (reactions as dead loads reduced to zero): free-swelling height,
   diameter, edge lift, wet weight, PG and COL volume fractions;
4. slicing of the released specimen: GAG and COL masses, wet weights, content (/ slice day-0 wet
   weight WWI) and concentration (/ slice final wet weight WWF), volume fractions.

Tables hold FULL-DISK values for masses and wet weights (4 x the quarter model); ratios, heights,
diameters and stresses do not depend on that. Rows of a day are replaced when the day is re-run.
See docs/theory.md §5 for the definitions and the reasons behind them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cgfem.errors import InputError, NumericalError
from cgfem.growth.params import growth_params_from_config
from cgfem.growth.state import Densities, SpecimenGrowth
from cgfem.post import measures as pm
from cgfem.protocol.material_day import apply_material_day
from cgfem.protocol.postgrowth_solves import _current, compress, unload
from cgfem.protocol.postgrowth_tables import (CC_COLUMNS, RELEASE_COLUMNS, SLICE_TAIL,  # noqa: F401
                                              ha_column, write_day_tables, write_released_vtu)

K_CODE_TO_SI = 1e-12       # mm^2/(MPa s) -> m^2/(Pa s)


def axis_drain_node(mesh) -> int:
    """The drain-face node on the disk axis (x = y = 0)."""
    return mesh.axis_drain_node()


@dataclass
class PostgrowthResult:
    day: int
    h_ref_mm: float
    cc_rows: list
    slice_rows: list
    release_row: dict
    x_transfer: np.ndarray
    x_cc: list
    x_released: np.ndarray
    element: dict = field(default_factory=dict)     # per-element released fields (quarter model)
    timings: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)


def _cc_point(sp, x, gs, dm, Vs, groups, n, planes, z_ref, h_ref, strain):
    """Stress, strain, void ratio and permeability per slice (+ total, last) of one CC state."""
    from cgfem.protocol.specimen import centroid_fields

    mesh, model, prm = sp.mesh, sp.model, sp.params
    sup = mesh.nodes("supply")
    ev = sp.assembler.assemble(x, dm, gs, steady=True, with_tangent=False)
    total_szz = model.axial_force(ev.R_full, "supply") / model.face_area("supply")
    cf = centroid_fields(sp, x, gs)
    V = model.element_volumes(x)
    szz = pm.weighted_mean(cf.T[:, 2, 2], V, groups, n)
    szz[-1] = total_szz
    z = _current(sp, x)[:, 2]
    eps = np.append(pm.slice_strains(z, z_ref, model.node_layer, planes), 1.0 - z[sup].mean() / h_ref)
    if strain == 0.0:
        eps[:] = 0.0
    e = pm.void_ratio(pm.with_total(pm.group_sum(V, groups, n)), pm.with_total(pm.group_sum(Vs, groups, n)))
    k = pm.permeability_law(e, prm.law, prm.k0_mm2_per_MPa_s, prm.M, prm.e0)
    return dict(strain=strain, stress=szz, slice_strain=eps, H_A=pm.secant_modulus(szz, eps),
                e=e, k=k)


def postgrowth_day(cfg, sp, state, rho: Densities | None = None, progress=None) -> PostgrowthResult:
    """Transfer, confined compression, release and slicing of one checkpoint state (no files)."""
    t_all = time.perf_counter()
    gp = growth_params_from_config(cfg)
    rho = rho or gp.rho
    apply_material_day(sp, gp, state.day)      # collagen remodeling: the network of day d
    mesh, model, prm = sp.mesh, sp.model, sp.params
    sg: SpecimenGrowth = state.growth
    gs = sg.mechanics(rho)
    n = cfg.postgrowth.n_slices
    names = pm.slice_names(n) + ["total"]
    groups = (mesh.n_thickness - 1 - mesh.layer) // (mesh.n_thickness // n)   # 0 = S
    planes = pm.slice_planes(mesh.n_thickness, n)
    Vs = sg.solid_volume(rho)
    day = state.day
    report = (lambda step: (lambda lam, r: progress.status(day, step, f"{lam:.0%}"))) \
        if progress is not None else (lambda step: None)
    timings, stats = {}, {}

    # 1. transfer to the CC chamber
    x = state.x.copy()
    model.set_pressure(x, 0.0)
    dm_b = model.bc("bioreactor_drained")
    dm_t = model.bc("cc_transfer")
    x_t, st = unload(sp, x, gs, dm_b, dm_t, name="transfer", progress=report("transfer"))
    timings["transfer_s"], stats["transfer"] = st["wall_s"], st
    z_t = _current(sp, x_t)[:, 2]
    h_ref = float(z_t[mesh.nodes("supply")].mean())

    # 2. confined compression
    t0 = time.perf_counter()
    points = [_cc_point(sp, x_t, gs, dm_t, Vs, groups, n, planes, z_t, h_ref, 0.0)]
    x_cc, xc = [], x_t
    for eps in cfg.postgrowth.cc_strains:
        step = f"confined compression {eps:.0%}"
        xc, st = compress(sp, xc, gs, dm_b, h_ref * (1.0 - eps), name=step, progress=report(step))
        stats[step] = st
        x_cc.append(xc)
        points.append(_cc_point(sp, xc, gs, dm_b, Vs, groups, n, planes, z_t, h_ref, float(eps)))
    timings["cc_s"] = time.perf_counter() - t0
    e_all = np.array([p["e"] for p in points])          # (n_strains + 1, n + 1)
    k_all = np.array([p["k"] for p in points])
    refit = [pm.refit_permeability(e_all[:, j], k_all[:, j], prm.law, e_all[0, j])
             for j in range(n + 1)]

    # 3. release (free swelling) from the transferred state
    dm_f = model.bc("free_swelling")
    x_r, st = unload(sp, x_t, gs, dm_t, dm_f, name="release", progress=report("release"),
                     assembler=sp.free_assembler)
    timings["release_s"], stats["release"] = st["wall_s"], st

    # 4. measures of the released specimen and slicing
    t0 = time.perf_counter()
    pos = _current(sp, x_r)
    z = pos[:, 2]
    rim = mesh.nodes("outer")
    drain_rim = np.intersect1d(rim, mesh.nodes("drain"))
    V = model.element_volumes(x_r)
    c = cfg.specimen.composition
    sg0 = SpecimenGrowth.day0(gp, sg.V0, sp.F0c)
    wwi_e = pm.wet_weight(sg.V0, sg0.solid_volume(rho), sg0.m_gag + sg0.m_col + sg0.m_other, rho.water)
    comp = pm.slice_composition(groups, n, V=V, Vs=Vs, m_gag=sg.m_gag, m_col=sg.m_col,
                                m_other=sg.m_other, wwi=wwi_e, rho_water=rho.water,
                                rho_gag=rho.gag, rho_col=rho.col, scale=model.specimen_scale)
    release_row = {
        "day": day,
        "height_mm": pm.mean_height(z, model.plane_nodes(0), model.plane_nodes(mesh.n_thickness),
                                    model.column_weights()),
        "diameter_mm": pm.rim_diameter(pos, rim),
        "edge_lift_um": 1e3 * pm.edge_lift(z, drain_rim, model.axis_drain_node()),
        "ww_mg": float(comp["ww_mg"][-1]), "wwi_mg": float(comp["wwi_mg"][-1]),
        "phi_pg": float(comp["phi_pg"][-1]), "phi_col": float(comp["phi_col"][-1]),
        "cc_height_mm": h_ref,
        "gag_mg": float(comp["gag_mg"][-1]), "col_mg": float(comp["col_mg"][-1]),
    }
    cc_rows = []
    for p in points:
        for j, name in enumerate(names):
            cc_rows.append({"day": day, "slice": name, "strain": p["strain"],
                            "stress_zz_MPa": float(p["stress"][j]), "H_A_MPa": float(p["H_A"][j]),
                            "void_ratio": float(p["e"][j]),
                            "permeability_m2_per_Pa_s": float(p["k"][j]) * K_CODE_TO_SI,
                            "slice_strain": float(p["slice_strain"][j])})
    slice_rows = []
    for j, name in enumerate(names):
        row = {"day": day, "slice": name}
        for p in points[1:]:
            row[ha_column(p["strain"])] = float(p["H_A"][j])
        row["k0_m2_per_Pa_s"] = refit[j][0] * K_CODE_TO_SI
        row["M"] = refit[j][1]
        for key in SLICE_TAIL[2:-1]:
            row[key] = float(comp[key][j])
        row["void_ratio_ref"] = float(e_all[0, j])
        slice_rows.append(row)
    phi_pg = sg.m_gag / (rho.gag * V)
    phi_col = sg.m_col / (rho.col * V)
    element = {
        "layer": mesh.layer + 1, "slice": groups + 1, "J": V / sg.V0,
        "phi_pg": phi_pg, "phi_col": phi_col,
        "phi_pg_norm": phi_pg / c.gag.volume_fraction, "phi_col_norm": phi_col / c.col.volume_fraction,
        "phi_s": Vs / V, "gag_mg": sg.m_gag, "col_mg": sg.m_col,
        "ww_mg": pm.wet_weight(V, Vs, sg.m_gag + sg.m_col + sg.m_other, rho.water),
        "stimulated_days": sg.stimulated_days,
    }
    timings["measures_s"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - t_all
    release_row["wall_s"] = timings["total_s"]
    return PostgrowthResult(day, h_ref, cc_rows, slice_rows, release_row, x_t, x_cc, x_r,
                            element, timings, stats)


def run_postgrowth_days(cfg, run_dir, days, sp=None, progress=None) -> list[dict]:
    """The postgrowth experiments on the checkpoints of `days`; writes tables/cc.csv,
    tables/slices.csv, tables/release.csv (rows of each day replaced) and
    vtu/released_day_NNN.vtu after each finished day. Returns one dict per day: day, h_ref_mm,
    release (row), slices (rows), cc (rows) at full precision (the CSV files keep 10 digits),
    timings (s) and solver statistics per step."""
    from cgfem.protocol.progress import Progress
    from cgfem.protocol.checkpoints import checkpoint_path, load_checkpoint
    from cgfem.protocol.specimen import build_specimen

    run_dir = Path(run_dir)
    if progress is None:
        progress = Progress(False, max(days) if days else 0)
    if sp is None:
        sp = build_specimen(cfg)

    def state_of(d):
        path = checkpoint_path(run_dir, d)
        if not path.exists():
            raise InputError(f"{path}: no checkpoint for day {d}")
        return load_checkpoint(path, sp.model.nel, sp.model.ndof)

    def write(res):
        write_day_tables(run_dir, res)
        if cfg.output.vtu:
            write_released_vtu(run_dir, sp, res)

    return [day_summary(res) for res in postgrowth_days(cfg, sp, days, state_of, progress, [], write)]


def day_summary(res: PostgrowthResult) -> dict:
    """What `run_postgrowth_days` returns for one day."""
    return {"day": res.day, "h_ref_mm": res.h_ref_mm, "release": res.release_row,
            "slices": res.slice_rows, "cc": res.cc_rows, "timings": res.timings, "stats": res.stats}


def postgrowth_days(cfg, sp, days, state_of, progress, results: list, write=None) -> list:
    """The postgrowth experiments of `days` on the states `state_of(day)` gives; each finished day's
    PostgrowthResult is appended to `results` (so the days before a failure stay there) and passed
    to `write` (the run folder's tables and VTU; None: nothing written). Returns `results`."""
    rho = growth_params_from_config(cfg).rho
    for d in days:
        state = state_of(d)
        try:
            res = postgrowth_day(cfg, sp, state, rho, progress)
        except NumericalError as exc:
            if exc.day is None:
                exc.day = d
                exc.args = (f"day {d}, postgrowth: {exc.args[0]}",)
            raise
        t0 = time.perf_counter()
        if write is not None:
            write(res)
        res.timings["io_s"] = time.perf_counter() - t0
        results.append(res)
        r = res.release_row
        tot = {row["slice"]: row for row in res.slice_rows}["total"]
        ha = ", ".join(f"{tot[ha_column(e)]:.3f}" for e in cfg.postgrowth.cc_strains)
        progress.log(f"postgrowth day {d}: CC height {res.h_ref_mm:.4f} mm, H_A {ha} MPa, "
                     f"k0 {tot['k0_m2_per_Pa_s']:.3e} m2/Pa s, M {tot['M']:.3f}; released "
                     f"h {r['height_mm']:.4f} mm, d {r['diameter_mm']:.4f} mm, edge lift "
                     f"{r['edge_lift_um']:.2f} um ({res.timings['total_s']:.1f} s)")
    return results
