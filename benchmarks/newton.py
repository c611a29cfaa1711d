"""Newton-iteration cost and whole day-0 runs on the paper mesh (7812 hexes, 12 layers), in units of
one PARDISO numeric refactorization of the permeation system measured in the same run.

After the precompression (drained, 0.29 -> 0.25 mm) of the day-0 specimen, times one Newton iteration of
the permeation problem split into its parts (median of --repeat calls, after numba compilation):

  deformation gradient + det   fem.kernels.deformation_gradient_det on the mesh arrays
  constitutive kernels         constitutive.kernels.solid_pk1_tangent (the reference path: P and
                               dP/dF stored for 7812 x 8 points)
  element matrices             fem.kernels.biphasic_elements (reference path, reads the stored dP/dF)
  fused element matrices       fem.kernels.biphasic_fused (dP/dF per point, symmetric K_uu: the default)
  scatter                      fem.kernels.scatter into the fixed CSR pattern (+ vectors, csr wrap)
  full assembly                fem.assembly.Assembler.assemble, tangent included (as a factorization
                               needs it), default path and reference path
  residual-only assembly       what a line-search trial or a kept factorization needs
  factorization                solver_for(dm).factorize (first call: pattern analysis + numeric)
  solve                        solver_for(dm).solve

then PARDISO options on the same matrix (iparm: ordering, parallel factorization, refinement,
pivoting), optionally PARDISO against SuperLU, and the whole `cgfem run` of day 0 (start-up to
tables/daily.csv written, each in a fresh process: interpreter, imports, numba cache load, model,
precompression, permeation, centroid fields, tables) in steady and in transient (500 s ramp + hold)
mode, once per cumulative set of changes ("before" = all of them off, the reference paths), so that
every row of the before/after table comes from this one benchmark run. Prints markdown tables.

Usage: python benchmarks/newton.py [--config configs/paper_shear.yaml] [--set key=value ...]
                                   [--repeat 5] [--runs-repeat 1] [--superlu] [--no-runs]
                                   [--no-transient] [--no-options] [--day1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

MIN_TIMES: dict = {}

#: cumulative sets of changes for the before/after table; every run is a fresh process
SWITCHES = ("fused", "lazy", "setup", "one_step", "predictor")
CHANGES = [
    ("before: reference paths (stored dP/dF, eager tangent, sorted-unique pattern, MKL located per "
     "solver, precompression in 0.1-steps, flux continuation 0.1 -> 1, plain transient steps)", ()),
    ("+ fused element kernel (dP/dF per point, symmetric K_uu, residual-only path)", ("fused",)),
    ("+ lazy tangent (residual first, tangent only for a factorization)", ("fused", "lazy")),
    ("+ set-up and solver: pattern by node adjacency (numba), PARDISO created on first "
     "factorization, MKL runtime located once, one-based pattern cached",
     ("fused", "lazy", "setup")),
    ("+ precompression in one step, converged starts accepted, factorization kept across flux "
     "steps", ("fused", "lazy", "setup", "one_step")),
    ("+ confined-column predictor (steady: whole inflow in one step; transient: every step) = after",
     SWITCHES),
]


def _median_time(fn, repeat, name=None):
    """Median wall time of `repeat` calls after one warm-up call; the minimum goes to MIN_TIMES."""
    fn()  # compile / warm caches
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    if name is not None:
        MIN_TIMES[name] = min(ts)
    return statistics.median(ts)


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


# ------------------------------------------------------------------------------ reference paths
def _unique_pattern(tE, tF, edofs, fdofs, gidx, nnodes, ndn, nfree):
    """The sorted-unique pattern construction that fem.kernels.csr_pattern replaced (same output)."""
    keys_parts, shapes = [], []
    for ed in (edofs, fdofs):
        r = gidx[ed]
        R = np.broadcast_to(r[:, :, None], (r.shape[0], r.shape[1], r.shape[1]))
        C = np.broadcast_to(r[:, None, :], R.shape)
        keys_parts.append(np.where((R >= 0) & (C >= 0), R * nfree + C, -1).ravel())
        shapes.append(R.shape)
    keys = np.concatenate(keys_parts)
    valid = keys >= 0
    uniq, inv = np.unique(keys[valid], return_inverse=True)
    pos = np.full(keys.size, -1, dtype=np.int64)
    pos[valid] = inv
    n_e = int(np.prod(shapes[0]))
    indptr = np.zeros(nfree + 1, dtype=np.int32)
    np.cumsum(np.bincount(uniq // nfree, minlength=nfree), out=indptr[1:])
    return indptr, (uniq % nfree).astype(np.int32), pos[:n_e].reshape(shapes[0]), pos[n_e:].reshape(shapes[1])


def apply_switches(on):
    """Turn the changes not in `on` off (module attributes and wrappers; this process only)."""
    import cgfem.fem.kernels as fk
    import cgfem.protocol.permeation as pm
    import cgfem.protocol.runner as rn
    import cgfem.solver.linear as lin
    from cgfem.fem.assembly import Assembler

    Assembler.fused = "fused" in on
    Assembler.lazy_tangent = "lazy" in on
    if "setup" not in on:
        fk.csr_pattern = _unique_pattern
        make = lin.make_linear_solver

        def eager(kind="auto"):
            s = make(kind)
            if s.name == "pardiso":
                lin._MKL_RT.clear()          # search for libmkl_rt again, as every solver did
                _ = s._ps                    # create it now, as before the lazy creation
            return s

        lin.make_linear_solver = eager
    if "one_step" not in on:
        pm.ACCEPT_CONVERGED_START = False
        pm.REUSE_ACROSS_STEPS = False
        rn.drained_equilibrium = partial(pm.drained_equilibrium, first_fraction=None)
    if "predictor" not in on:
        rn.permeate_steady = partial(pm.permeate_steady, predictor=False)
        rn.permeate_transient = partial(pm.permeate_transient, predictor=False)


def child(args):
    """One day-0 `cgfem run` in this fresh process; prints one JSON line."""
    t0 = float(os.environ["CGFEM_BENCH_T0"])
    on = tuple(json.loads(os.environ["CGFEM_BENCH_ON"]))
    from cgfem.config import load_config
    from cgfem.protocol import runner

    apply_switches(on)
    over = list(args.overrides) + ["protocol.growth.days=0", "postgrowth.days=[]",
                                   "output.figures=false", "output.vtu=false",
                                   f"protocol.permeation.mode={args.child}"]
    cfg = load_config(args.config, over)
    rec = {}
    write_tables = runner.write_tables

    def timed_write_tables(ctx):
        write_tables(ctx)
        if "t_tables" not in rec:
            rec["t_tables"] = time.time() - t0
            rec["pressure_drop"] = float(ctx.daily[-1]["pressure_drop_MPa"])
            rec["steps"] = [{k: st[k] for k in ("name", "steps", "newton_iterations", "factorizations")}
                            for st in ctx.steps]
            rec["sp"] = ctx.sp

    runner.write_tables = timed_write_tables
    with tempfile.TemporaryDirectory() as tmp:
        runner.run_experiment(cfg, Path(tmp), quiet=True)
        # the unit of this run: numeric refactorizations of the permeation system (drained state)
        from cgfem.protocol.runner import load_checkpoint
        from cgfem.protocol.specimen import day0_growth_state
        from cgfem.solver.linear import make_linear_solver

        sp = rec.pop("sp")
        x0 = load_checkpoint(runner.checkpoint_path(Path(tmp), 0), sp.model.nel, sp.model.ndof).x
    dm = sp.model.dofmap("permeation", p_fixed="drain")
    v = cfg.protocol.permeation.velocity_um_per_s * 1e-3
    K = sp.assembler.assemble(x0, dm, day0_growth_state(sp), steady=True, velocity=v).K
    solver = make_linear_solver(cfg.solver.linear)
    solver.factorize(K)
    rec["t_refact"] = _median_time(lambda: solver.factorize(K), args.runs_unit_repeat)
    print("CGFEM_BENCH " + json.dumps(rec))


def run_child(args, mode, on):
    env = dict(os.environ, CGFEM_BENCH_ON=json.dumps(list(on)), CGFEM_BENCH_T0=repr(time.time()))
    cmd = [sys.executable, __file__, "--child", mode, "--config", args.config,
           "--runs-unit-repeat", str(args.runs_unit_repeat)]
    for o in args.overrides:
        cmd += ["--set", o]
    env["CGFEM_BENCH_T0"] = repr(time.time())
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    line = [ln for ln in out.splitlines() if ln.startswith("CGFEM_BENCH ")][-1]
    return json.loads(line[len("CGFEM_BENCH "):])


def pardiso_options(K, R, repeat):
    """Numeric refactorization and solve of K under PARDISO settings (iparm, 1-based as in the MKL
    manual); each against the default (iparm(1) = 0: MKL's defaults for the matrix type)."""
    from cgfem.solver.linear import _new_pardiso

    d11 = {1: 1, 2: 2, 10: 13, 11: 1, 13: 1}     # MKL's defaults for mtype 11, set explicitly
    variants = [
        ("default (iparm(1)=0, mtype 11: METIS ordering, scaling + matching, perturbation 1e-13)", 11, {}),
        ("iparm(2)=0: minimum-degree ordering", 11, {**d11, 2: 0}),
        ("iparm(2)=3: parallel (OpenMP) METIS ordering", 11, {**d11, 2: 3}),
        ("iparm(24)=1: two-level parallel factorization", 11, {**d11, 24: 1}),
        ("iparm(11)=iparm(13)=0: no scaling, no weighted matching", 11, {**d11, 11: 0, 13: 0}),
        ("iparm(8)=1: one iterative refinement step in every solve", 11, {**d11, 8: 1}),
        ("mtype 1 (structurally symmetric), MKL defaults", 1, {}),
    ]
    rows = []
    for name, mtype, iparm in variants:
        ps = _new_pardiso(mtype)
        ps.set_matrix_type(mtype)
        for i, val in iparm.items():
            ps.iparm[i - 1] = val
        b = np.zeros((K.shape[0], 1))
        try:
            t0 = time.perf_counter()
            ps.set_phase(11)
            ps._call_pardiso(K, b)
            t_an = time.perf_counter() - t0
            ps.set_phase(22)
            t_fac = _median_time(lambda: ps._call_pardiso(K, b), repeat)
            ps.set_phase(33)
            rhs = np.asfortranarray(-R.reshape(-1, 1))
            t_sol = _median_time(lambda: ps._call_pardiso(K, rhs), repeat)
            dx = ps._call_pardiso(K, rhs).ravel()
            res = float(np.abs(K @ dx + R).max() / np.abs(R).max())
            rows.append((name, t_an, t_fac, t_sol, res, int(ps.iparm[6]), int(ps.iparm[13])))
        except Exception as exc:  # pragma: no cover
            rows.append((name, np.nan, np.nan, np.nan, np.nan, -1, -1))
            print(f"{name}: {exc}")
        finally:
            ps.free_memory(everything=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper_shear.yaml"))
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--runs-repeat", type=int, default=1, help="fresh-process runs per table row")
    ap.add_argument("--runs-unit-repeat", type=int, default=3, help=argparse.SUPPRESS)
    ap.add_argument("--superlu", action="store_true", help="also time SuperLU (slow)")
    ap.add_argument("--no-runs", action="store_true", help="skip the whole day-0 runs")
    ap.add_argument("--no-transient", action="store_true", help="skip the transient day-0 runs")
    ap.add_argument("--no-options", action="store_true", help="skip the PARDISO option table")
    ap.add_argument("--only-after", action="store_true", help="runs: only the default (after) path")
    ap.add_argument("--rows", default=None, help="runs: comma-separated row numbers of the change "
                    "table (0 = before ... 5 = after); default all")
    ap.add_argument("--no-parts", action="store_true", help="skip the per-iteration parts")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(args)
    if args.no_parts:
        return whole_runs(args)

    import numba
    from threadpoolctl import threadpool_limits

    from cgfem.config import load_config
    from cgfem.constitutive import kernels as ck
    from cgfem.constitutive.permeability import permeability
    from cgfem.fem import kernels as fk
    from cgfem.growth.params import growth_params_from_config
    from cgfem.growth.state import SpecimenGrowth
    from cgfem.protocol.permeation import drained_equilibrium
    from cgfem.protocol.specimen import build_specimen
    from cgfem.solver.linear import make_linear_solver, solver_for

    cfg = load_config(args.config, args.overrides)
    threads = cfg.solver.threads
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    limits = threadpool_limits(threads)  # MKL (PARDISO) and BLAS threads  # noqa: F841

    t0 = time.perf_counter()
    sp = build_specimen(cfg)
    t_build = time.perf_counter() - t0
    m, prm, b = sp.model, sp.params, sp.model.bases
    rho = growth_params_from_config(cfg).rho
    sg = SpecimenGrowth.day0(growth_params_from_config(cfg), b.vol, sp.F0c)
    gs = sg.mechanics(rho)
    perm = cfg.protocol.permeation
    v = perm.velocity_um_per_s * 1e-3
    current = perm.flux_area == "current"

    t0 = time.perf_counter()
    x0, st_pre = drained_equilibrium(sp, np.zeros(m.ndof), gs, platen_from=cfg.specimen.height_mm,
                                     platen_to=cfg.protocol.precompression.height_mm,
                                     name="precompression")
    t_pre = time.perf_counter() - t0
    t0 = time.perf_counter()
    dm = m.dofmap("permeation", p_fixed="drain")
    t_dofmap = time.perf_counter() - t0
    print(f"# Newton benchmark: {Path(args.config).name}, {m.nel} elements, {m.nnodes} nodes, "
          f"threads {threads} (numba {numba.get_num_threads()}, layer {numba.threading_layer()}), "
          f"linear solver {solver_for(dm, m.linear_solver).name}\n")
    print(f"model build {t_build:.2f} s; precompression {t_pre:.2f} s ({st_pre.steps} steps, "
          f"{st_pre.newton_iterations} Newton iterations, {st_pre.factorizations} factorizations); "
          f"permeation dof map + pattern {t_dofmap:.2f} s\n")

    # ------------------------------------------------------------------ one Newton iteration, by part
    # a permeated state (p != 0, fibres switching) rather than the drained one
    x1 = x0.copy()
    u, p = m.split(x1)
    p[:] = 0.3 * (sp.mesh.p[2] / sp.mesh.height_mm)
    ue = np.ascontiguousarray(u[m.tE])
    pe = np.ascontiguousarray(p[m.tE])
    F, P, A = m._F, m._P, m._A
    nel, nqp = b.dV.shape
    status = np.zeros((nel, nqp), dtype=np.int8)
    k = np.empty((nel, nqp))
    dk = np.empty((nel, nqp))
    pst = np.zeros((nel, nqp), dtype=np.int8)
    J = np.empty((nel, nqp))

    def f_defgrad():
        fk.deformation_gradient_det(b.dN, ue, F, J)

    f_defgrad()
    Jn = J.copy()

    def f_const():
        ck.solid_pk1_tangent(F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu, prm.fib_dir,
                             prm.fib_mod, P, A, status)

    def f_perm():
        permeability(J, gs.phi_s_ref, prm.law, prm.k0_mm2_per_MPa_s, prm.M, prm.e0, k, dk, pst)

    f_perm()

    def f_elem():
        fk.biphasic_elements(b.dN, b.Nq, b.dV, F, P, A, pe, k, dk, Jn, 0.0, 1.0, m.Qel, m.rot_el,
                             True, m._Ke, m._Re)

    def f_fused():
        fk.biphasic_fused(b.dN, b.Nq, b.dV, F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu,
                          prm.fib_dir, prm.fib_mod, pe, k, dk, Jn, 0.0, 1.0, m.Qel, m.rot_el, True,
                          m._Ke, m._Re, status)

    def f_fused_res():
        fk.biphasic_fused(b.dN, b.Nq, b.dV, F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu,
                          prm.fib_dir, prm.fib_mod, pe, k, dk, Jn, 0.0, 1.0, m.Qel, m.rot_el, False,
                          m._Ke, m._Re, status)

    uf = np.ascontiguousarray(u[m.fquads])

    def f_facets():
        fk.supply_flux_facets(m.fdN, m.fN, m.fdA, uf, v, current, m.Qf, m.rot_f, m._Kf, m._Rf)

    def f_scatter():
        import scipy.sparse as sps

        data = np.zeros(dm.nnz)
        fk.scatter(m._Ke, dm.pos_e, data)
        fk.scatter(m._Kf, dm.pos_f, data)
        Rg = np.zeros(m.ndof)
        fk.scatter_vector(m._Re, m.edofs, Rg)
        fk.scatter_vector(m._Rf, m.fdofs, Rg)
        return sps.csr_matrix((data, dm.indices, dm.indptr), shape=(dm.nfree, dm.nfree))

    asm = sp.assembler

    def f_assemble():
        return asm.assemble(x1, dm, gs, steady=True, velocity=v, current_area=current).K

    def f_assemble_ref():
        asm.fused, asm.lazy_tangent = False, False
        try:
            return asm.assemble(x1, dm, gs, steady=True, velocity=v, current_area=current)
        finally:
            del asm.fused, asm.lazy_tangent

    def f_residual():
        return asm.assemble(x1, dm, gs, steady=True, velocity=v, current_area=current,
                            with_tangent=False)

    def f_residual_ref():
        asm.fused = False
        try:
            return f_residual()
        finally:
            del asm.fused

    times = {}
    for name, fn in (("deformation gradient + det", f_defgrad),
                     ("permeability", f_perm),
                     ("reference: constitutive kernels (solid_pk1_tangent, stores dP/dF)", f_const),
                     ("reference: element matrices (biphasic_elements, reads dP/dF)", f_elem),
                     ("**fused element matrices incl. stress and tangent (biphasic_fused)**", f_fused),
                     ("fused element residual only (biphasic_fused, with_tangent=False)", f_fused_res),
                     ("supply-face flux facets", f_facets),
                     ("scatter into fixed CSR (+ vectors)", f_scatter)):
        times[name] = _median_time(fn, args.repeat, name)
    t_asm = _median_time(f_assemble, args.repeat, "asm")
    t_asm_ref = _median_time(f_assemble_ref, args.repeat, "asm_ref")
    t_res = _median_time(f_residual, args.repeat, "res")
    t_res_ref = _median_time(f_residual_ref, args.repeat, "res_ref")
    ev = f_assemble_ref()
    K, R = ev.K, ev.R

    solver = make_linear_solver(cfg.solver.linear)
    t0 = time.perf_counter()
    solver.factorize(K)
    t_first = time.perf_counter() - t0
    t_fact = _median_time(lambda s=solver: s.factorize(K), args.repeat, "fact")
    t_solve = _median_time(lambda s=solver: s.solve(-R), args.repeat, "solve")
    dx = solver.solve(-R)
    rel_res = float(np.abs(K @ dx + R).max() / np.abs(R).max())

    mn = MIN_TIMES
    u_ = lambda t: f"{t / t_fact:.3f}"
    rows = [(name, f"{t * 1e3:.1f}", f"{mn[name] * 1e3:.1f}", u_(t)) for name, t in times.items()]
    rows += [("**full assembly with tangent (Assembler.assemble + .K), default path**",
              f"**{t_asm * 1e3:.1f}**", f"{mn['asm'] * 1e3:.1f}", f"**{u_(t_asm)}**"),
             ("full assembly with tangent, reference path (stored dP/dF, eager)",
              f"{t_asm_ref * 1e3:.1f}", f"{mn['asm_ref'] * 1e3:.1f}", u_(t_asm_ref)),
             ("residual-only assembly (line search, kept factorization), default path",
              f"{t_res * 1e3:.1f}", f"{mn['res'] * 1e3:.1f}", u_(t_res)),
             ("residual-only assembly, reference path", f"{t_res_ref * 1e3:.1f}",
              f"{mn['res_ref'] * 1e3:.1f}", u_(t_res_ref)),
             (f"first factorization ({solver.name}: analysis + numeric)", f"{t_first * 1e3:.0f}", "-",
              u_(t_first)),
             (f"**numeric refactorization ({solver.name}) = 1 unit**", f"**{t_fact * 1e3:.0f}**",
              f"{mn['fact'] * 1e3:.0f}", "1"),
             (f"solve ({solver.name})", f"{t_solve * 1e3:.1f}", f"{mn['solve'] * 1e3:.1f}", u_(t_solve))]
    print(f"free dofs {dm.nfree}, nnz {dm.nnz} ({dm.nnz / dm.nfree:.0f} per row), "
          f"solve residual |K dx + R|/|R| = {rel_res:.1e}\n")
    print(_table(["part of one Newton iteration", f"median of {args.repeat} (ms)", "min (ms)",
                  "units (refactorizations)"], rows))
    print(f"\nfull assembly = {t_asm / t_fact:.0%} of one numeric refactorization (target <= 20 %; "
          f"reference path {t_asm_ref / t_fact:.0%}); a Newton iteration that keeps its factorization "
          f"costs a solve + a residual = {(t_solve + t_res) / t_fact:.2f} units\n")

    if not args.no_options and solver.name == "pardiso":
        rows = pardiso_options(K, R, max(2, args.repeat // 2))
        base = rows[0][2]
        print(_table(["PARDISO setting", "analysis (s)", "refactorization (s)", "vs default",
                      "solve (s)", "|K dx + R|/|R|", "refinement steps", "perturbed pivots"],
                     [(n, f"{a:.2f}", f"{f:.2f}", f"{f / base:.2f}", f"{s_:.3f}", f"{r:.1e}", it, pp)
                      for n, a, f, s_, r, it, pp in rows]))
        print()

    if args.superlu:
        other = "superlu" if solver.name == "pardiso" else "pardiso"
        s2 = make_linear_solver(other)
        t0 = time.perf_counter()
        s2.factorize(K)
        t2 = time.perf_counter() - t0
        dx2 = s2.solve(-R)
        agree = float(np.abs(dx2 - dx).max() / np.abs(dx).max())
        print(f"{other}: factorization {t2:.2f} s = {t2 / t_fact:.1f} units; solutions agree to "
              f"{agree:.1e}\n")
    del solver

    if args.no_runs:
        return
    whole_runs(args)


def whole_runs(args):
    """The before/after table of whole day-0 runs (fresh processes)."""
    modes = ["steady"] + ([] if args.no_transient else ["transient"])
    changes = CHANGES[-1:] if args.only_after else CHANGES
    if args.rows:
        changes = [CHANGES[int(i)] for i in args.rows.split(",")]
    rows, dps = [], {}
    for label, on in changes:
        row = [label]
        for mode in modes:
            recs = [run_child(args, mode, on) for _ in range(args.runs_repeat)]
            t = statistics.median(r["t_tables"] for r in recs)
            unit = statistics.median(r["t_refact"] for r in recs)
            units = statistics.median(r["t_tables"] / r["t_refact"] for r in recs)
            st = recs[0]["steps"]
            fac = sum(s["factorizations"] for s in st)
            its = sum(s["newton_iterations"] for s in st)
            dps.setdefault(mode, []).append(recs[0]["pressure_drop"])
            row += [f"{t:.1f}", f"{unit:.2f}", f"**{units:.1f}**", f"{fac} / {its}",
                    f"{recs[0]['pressure_drop']:.12f}"]
        rows.append(row)
    header = ["change (cumulative)"]
    for mode in modes:
        header += [f"{mode}: wall to tables (s)", "unit (s)", "units", "factorizations / Newton its",
                   "pressure drop (MPa)"]
    print(_table(header, rows))
    for mode, vals in dps.items():
        ref = vals[0]
        print(f"\n{mode}: pressure drop relative to the first row: "
              + ", ".join(f"{(d - ref) / ref:+.1e}" for d in vals))
    print("\nunits = wall from process start to tables/daily.csv written, divided by the numeric "
          "refactorization of the permeation system timed in the same process right after the run "
          f"(median of {args.runs_unit_repeat}); targets: steady <= 15, transient <= 30")


if __name__ == "__main__":
    sys.exit(main())
