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
See docs/theory_postgrowth.md for the definitions and the reasons behind them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cgfem.errors import InputError, NumericalError
from cgfem.growth.state import Densities, SpecimenGrowth
from cgfem.post import measures as pm
from cgfem.solver.newton import SteppingOptions, continuation, newton

FULL_DISK = 4.0            # the mesh is a quarter disk with two symmetry planes
K_CODE_TO_SI = 1e-12       # mm^2/(MPa s) -> m^2/(Pa s)

CC_COLUMNS = ["day", "slice", "strain", "stress_zz_MPa", "H_A_MPa", "void_ratio",
              "permeability_m2_per_Pa_s", "slice_strain"]
SLICE_TAIL = ["k0_m2_per_Pa_s", "M", "gag_mg", "col_mg", "ww_mg", "gag_per_wwi", "col_per_wwi",
              "gag_per_wwf", "col_per_wwf", "phi_pg", "phi_col", "wwi_mg", "void_ratio_ref"]
RELEASE_COLUMNS = ["day", "height_mm", "diameter_mm", "edge_lift_um", "ww_mg", "wwi_mg", "phi_pg",
                   "phi_col", "cc_height_mm", "gag_mg", "col_mg", "wall_s"]

BIOREACTOR = ("bioreactor_drained", dict(p_fixed="all"))
TRANSFER = ("cc_transfer", dict(p_fixed="all", supply_uz=False))


def ha_column(strain: float) -> str:
    """Column name of the secant modulus at one CC strain: 0.15 -> H_A_15_MPa."""
    return f"H_A_{strain * 100:g}_MPa"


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


# ------------------------------------------------------------------------------------ mesh helpers
def _columns(mesh):
    """Nodes per plane of the extruded mesh (node = plane * nn + column); checked."""
    nt = mesh.n_thickness
    nn = mesh.nnodes // (nt + 1)
    ok = (nn * (nt + 1) == mesh.nnodes
          and np.array_equal(mesh.node_layer, np.repeat(np.arange(nt + 1), nn))
          and np.allclose(mesh.p[:2].reshape(2, nt + 1, nn), mesh.p[:2, None, :nn]))
    if not ok:
        raise ValueError("postgrowth needs an extruded mesh (the same node set on every plane)")
    return nn


def axis_drain_node(mesh) -> int:
    """The drain-face node on the disk axis (x = y = 0): carries the rigid-body u_z constraint."""
    drain = mesh.nodes("drain")
    r = np.hypot(mesh.p[0, drain], mesh.p[1, drain])
    i = int(np.argmin(r))
    if r[i] > 1e-9 * mesh.radius_mm:
        raise ValueError("no drain-face node on the disk axis")
    return int(drain[i])


def free_dofmap_spec(mesh):
    return ("free_swelling", dict(p_fixed="all", supply_uz=False, rim_radial=False,
                                  drain_uz=False, pin_axial_node=axis_drain_node(mesh)))


def _current(sp, x):
    u, _ = sp.model.split(x)
    return sp.mesh.p.T + u


def _step_opts(sp) -> SteppingOptions:
    """Try each step whole first (good predictors); cut back as the run's stepping options say."""
    s = sp.step_opts
    return SteppingOptions(1.0, s.min_fraction, s.cutback, s.grow, s.easy_iterations)


def _polish(sp, evaluate, x, dm):
    """One or two more full Newton iterations at a tight absolute tolerance (1e-12 of the typical
    nodal force): measurement-grade equilibrium at the end of each step (the configured
    tolerance is relative to the step's first residual, and the modified Newton converges only
    linearly to it). Keeps x when round-off forbids more."""
    from cgfem.solver.newton import NewtonOptions

    opts = NewtonOptions(max_iter=4, rtol=1e-12, atol=1e-12,
                         max_line_search=sp.newton_opts.max_line_search,
                         reuse_factorization=False)       # full Newton: quadratic at the end
    xp, res = newton(evaluate, x, dm, sp.model, sp.scales(), opts)
    return (xp if res.converged else x), res.iterations


def _fail(sp, cres, what, step):
    from cgfem.protocol.permeation import _explain

    reached = f" (reached {cres.lam:.1%} of the step)" if cres is not None else ""
    raise NumericalError(_explain(cres.failure if cres else None, sp, what) + reached, step=step)


# ------------------------------------------------------------------------------------ solves
def unload(sp, x, gs, dm_from, dm_to, *, name: str, progress=None):
    """Remove the constraints of `dm_from` that `dm_to` frees: their reactions in the equilibrium
    state x (constraint set dm_from) become dead loads, reduced to zero by continuation.

    Returns (x, StepStats-like dict). Raises NumericalError when the continuation stalls.
    """
    asm, model = sp.assembler, sp.model
    released = dm_from.constrained & ~dm_to.constrained
    ev = asm.assemble(x, dm_from, gs, steady=True, with_tangent=False)
    if not ev.ok:
        raise NumericalError(f"{name}: the starting state has inverted or collapsed elements",
                             step=name)
    r = np.where(released, ev.R_full, 0.0)
    scales = sp.scales()
    history = [(0.0, x)]

    def solve_at(xc, lo, hi):
        f = (1.0 - hi) * r
        xt = xc
        if len(history) >= 2 and history[-1][0] == lo:
            (l1, x1), (l0, x0) = history[-1], history[-2]
            xt = x1 + (hi - l1) / (l1 - l0) * (x1 - x0)          # secant predictor
        evaluate = lambda y: asm.assemble(y, dm_to, gs, steady=True, f_ext=f)
        xn, res = newton(evaluate, xt, dm_to, model, scales, sp.newton_opts)
        if not res.converged and xt is not xc:
            xn, res2 = newton(evaluate, xc, dm_to, model, scales, sp.newton_opts)
            res2.iterations += res.iterations
            res = res2
        if res.converged:
            history.append((hi, xn))
        return xn, res

    t0 = time.perf_counter()
    x1, cres = continuation(x, solve_at, _step_opts(sp), progress=progress)
    if not cres.converged:
        _fail(sp, cres, f"{name} (constraints removed by unloading their reactions)", name)
    x1, extra = _polish(sp, lambda y: asm.assemble(y, dm_to, gs, steady=True), x1, dm_to)
    return x1, dict(name=name, steps=len(cres.steps),
                    newton_iterations=cres.newton_iterations + extra,
                    wall_s=time.perf_counter() - t0,
                    released_force_N=float(np.abs(r).sum()))


def compress(sp, x, gs, dm, target_mm: float, *, name: str, progress=None):
    """Drained confined compression: move every supply-face node from its current height to the
    flat platen height `target_mm` (continuation; axial column-scaling predictor)."""
    mesh, model, asm = sp.mesh, sp.model, sp.assembler
    nn = _columns(mesh)
    sup = mesh.nodes("supply")
    Z = mesh.p[2]
    z_start = _current(sp, x)[sup, 2]
    col = np.arange(mesh.nnodes) % nn
    scales = sp.scales()

    def solve_at(xc, lo, hi):
        xt = xc.copy()
        u, _ = model.split(xt)
        z = Z + u[:, 2]
        zb, zt = z[:nn], z[-nn:]
        new_sup = z_start + hi * (target_mm - z_start)
        frac = (z - zb[col]) / (zt[col] - zb[col])
        u[:, 2] += frac * (new_sup - zt)[col]
        u[sup, 2] = new_sup - Z[sup]
        return newton(lambda y: asm.assemble(y, dm, gs, steady=True), xt, dm, model, scales,
                      sp.newton_opts)

    t0 = time.perf_counter()
    x1, cres = continuation(x, solve_at, _step_opts(sp), progress=progress)
    if not cres.converged:
        _fail(sp, cres, f"{name} (drained confined compression)", name)
    x1, extra = _polish(sp, lambda y: asm.assemble(y, dm, gs, steady=True), x1, dm)
    return x1, dict(name=name, steps=len(cres.steps),
                    newton_iterations=cres.newton_iterations + extra,
                    wall_s=time.perf_counter() - t0)


# ------------------------------------------------------------------------------------ measures
def _cc_point(sp, x, gs, dm, Vs, groups, n, planes, z_ref, h_ref, strain):
    """Stress, strain, void ratio and permeability per slice (+ total, last) of one CC state."""
    from cgfem.protocol.specimen import centroid_fields

    mesh, model, prm = sp.mesh, sp.model, sp.params
    sup = mesh.nodes("supply")
    ev = sp.assembler.assemble(x, dm, gs, steady=True, with_tangent=False)
    total_szz = float(ev.R_full[4 * sup + 2].sum() / model.fdA.sum())
    cf = centroid_fields(sp, x, gs)
    V = pm.element_volumes(model.deformation(x), model.bases.dV)
    szz = pm.weighted_mean(cf.T[:, 2, 2], V, groups, n)
    szz[-1] = total_szz
    z = _current(sp, x)[:, 2]
    eps = np.append(pm.slice_strains(z, z_ref, mesh.node_layer, planes), 1.0 - z[sup].mean() / h_ref)
    if strain == 0.0:
        eps[:] = 0.0
    e = pm.void_ratio(pm.with_total(pm.group_sum(V, groups, n)), pm.with_total(pm.group_sum(Vs, groups, n)))
    k = pm.permeability_law(e, prm.law, prm.k0_mm2_per_MPa_s, prm.M, prm.e0)
    return dict(strain=strain, stress=szz, slice_strain=eps, H_A=pm.secant_modulus(szz, eps),
                e=e, k=k)


def postgrowth_day(cfg, sp, state, rho: Densities | None = None, progress=None) -> PostgrowthResult:
    """Transfer, confined compression, release and slicing of one checkpoint state (no files)."""
    t_all = time.perf_counter()
    rho = rho or Densities.from_config(cfg)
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
    x.reshape(-1, 4)[:, 3] = 0.0
    dm_b = model.dofmap(BIOREACTOR[0], **BIOREACTOR[1])
    dm_t = model.dofmap(TRANSFER[0], **TRANSFER[1])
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
    name_f, spec_f = free_dofmap_spec(mesh)
    dm_f = model.dofmap(name_f, **spec_f)
    x_r, st = unload(sp, x_t, gs, dm_t, dm_f, name="release", progress=report("release"))
    timings["release_s"], stats["release"] = st["wall_s"], st

    # 4. measures of the released specimen and slicing
    t0 = time.perf_counter()
    pos = _current(sp, x_r)
    z = pos[:, 2]
    rim = mesh.nodes("outer")
    drain_rim = np.intersect1d(rim, mesh.nodes("drain"))
    V = pm.element_volumes(model.deformation(x_r), model.bases.dV)
    c = cfg.specimen.composition
    sg0 = SpecimenGrowth.day0(cfg, sg.V0, sp.F0c)
    wwi_e = pm.wet_weight(sg.V0, sg0.solid_volume(rho), sg0.m_gag + sg0.m_col + sg0.m_other, rho.water)
    comp = pm.slice_composition(groups, n, V=V, Vs=Vs, m_gag=sg.m_gag, m_col=sg.m_col,
                                m_other=sg.m_other, wwi=wwi_e, rho_water=rho.water,
                                rho_gag=rho.gag, rho_col=rho.col, scale=FULL_DISK)
    release_row = {
        "day": day,
        "height_mm": pm.mean_height(z, mesh.node_layer, mesh.n_thickness),
        "diameter_mm": pm.rim_diameter(pos, rim),
        "edge_lift_um": 1e3 * pm.edge_lift(z, drain_rim, axis_drain_node(mesh)),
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


# ------------------------------------------------------------------------------------ files
_SLICE_ORDER = {"S": 0, "M": 1, "D": 2, "total": 10 ** 6}


def _slice_key(name) -> int:
    name = str(name)
    if name in _SLICE_ORDER:
        return _SLICE_ORDER[name]
    return int(name[1:]) if name[1:].isdigit() else 10 ** 5


def _replace_rows(path: Path, day: int, rows: list[dict], columns: list[str], sort_key):
    from cgfem.io.tables import read_csv_rows, write_csv

    old = [r for r in read_csv_rows(path) if int(r["day"]) != day]
    merged = sorted(old + rows, key=sort_key)
    write_csv(path, merged, columns)


def _slice_columns(rows: list[dict]) -> list[str]:
    ha = {k for r in rows for k in r if str(k).startswith("H_A_")}
    ha = sorted(ha, key=lambda k: float(k[4:-4]))
    return ["day", "slice", *ha, *SLICE_TAIL]


def write_day_tables(run_dir: Path, res: PostgrowthResult) -> None:
    from cgfem.io.tables import read_csv_rows

    tables = Path(run_dir) / "tables"
    _replace_rows(tables / "cc.csv", res.day, res.cc_rows, CC_COLUMNS,
                  lambda r: (int(r["day"]), float(r["strain"]), _slice_key(r["slice"])))
    old = [r for r in read_csv_rows(tables / "slices.csv") if int(r["day"]) != res.day]
    _replace_rows(tables / "slices.csv", res.day, res.slice_rows,
                  _slice_columns(old + res.slice_rows),
                  lambda r: (int(r["day"]), _slice_key(r["slice"])))
    _replace_rows(tables / "release.csv", res.day, [res.release_row], RELEASE_COLUMNS,
                  lambda r: int(r["day"]))


def write_released_vtu(run_dir: Path, sp, res: PostgrowthResult) -> Path:
    """vtu/released_day_NNN.vtu (+ vtu/released.pvd): the free-swelling specimen."""
    import re

    from cgfem.io.vtu import write_pvd, write_vtu

    vtu = Path(run_dir) / "vtu"
    path = vtu / f"released_day_{res.day:03d}.vtu"
    u, _ = sp.model.split(res.x_released)
    write_vtu(path, sp.mesh.p, sp.mesh.t_vtk, {"displacement_mm": u}, res.element)
    entries = []
    for f in sorted(vtu.glob("released_day_[0-9][0-9][0-9].vtu")):
        entries.append((float(re.findall(r"\d+", f.stem)[-1]), f.name))
    write_pvd(vtu / "released.pvd", entries)
    return path


def run_postgrowth_days(cfg, run_dir, days, sp=None, progress=None) -> list[dict]:
    """The postgrowth experiments on the checkpoints of `days`; writes tables/cc.csv,
    tables/slices.csv, tables/release.csv (rows of each day replaced) and
    vtu/released_day_NNN.vtu after each finished day. Returns one dict per day: day, h_ref_mm,
    release (row), slices (rows), cc (rows) at full precision (the CSV files keep 10 digits),
    timings (s) and solver statistics per step."""
    from cgfem.protocol.progress import Progress
    from cgfem.protocol.runner import checkpoint_path, load_checkpoint
    from cgfem.protocol.specimen import build_specimen

    run_dir = Path(run_dir)
    if progress is None:
        progress = Progress(False, max(days) if days else 0)
    if sp is None:
        sp = build_specimen(cfg)
    rho = Densities.from_config(cfg)
    done = []
    for d in days:
        path = checkpoint_path(run_dir, d)
        if not path.exists():
            raise InputError(f"{path}: no checkpoint for day {d}")
        state = load_checkpoint(path, sp.model.nel, sp.model.ndof)
        try:
            res = postgrowth_day(cfg, sp, state, rho, progress)
        except NumericalError as exc:
            if exc.day is None:
                exc.day = d
                exc.args = (f"day {d}, postgrowth: {exc.args[0]}",)
            raise
        t0 = time.perf_counter()
        write_day_tables(run_dir, res)
        if cfg.output.vtu:
            write_released_vtu(run_dir, sp, res)
        res.timings["io_s"] = time.perf_counter() - t0
        r = res.release_row
        tot = {row["slice"]: row for row in res.slice_rows}["total"]
        ha = ", ".join(f"{tot[ha_column(e)]:.3f}" for e in cfg.postgrowth.cc_strains)
        progress.log(f"postgrowth day {d}: CC height {res.h_ref_mm:.4f} mm, H_A {ha} MPa, "
                     f"k0 {tot['k0_m2_per_Pa_s']:.3e} m2/Pa s, M {tot['M']:.3f}; released "
                     f"h {r['height_mm']:.4f} mm, d {r['diameter_mm']:.4f} mm, edge lift "
                     f"{r['edge_lift_um']:.2f} um ({res.timings['total_s']:.1f} s)")
        done.append({"day": d, "h_ref_mm": res.h_ref_mm, "release": r, "slices": res.slice_rows,
                     "cc": res.cc_rows, "timings": res.timings, "stats": res.stats})
    return done
