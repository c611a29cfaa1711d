"""Newton-iteration cost on the paper mesh (7812 hexes, 12 layers) and factorizations per permeation day.

After the precompression (drained, 0.29 -> 0.25 mm) of the day-0 specimen, times one Newton iteration of
the permeation problem split into its parts (median of --repeat calls, after numba compilation):

  deformation gradient + det   fem.kernels.deformation_gradient on the mesh arrays
  constitutive kernels         constitutive.kernels.solid_pk1_tangent (8 Gauss points x 7812 elements)
  permeability                 constitutive.permeability.permeability
  element matrices             fem.kernels.biphasic_elements (+ supply_flux_facets)
  scatter                      fem.kernels.scatter into the fixed CSR pattern (+ vectors, csr wrap)
  full assembly                fem.assembly.Assembler.assemble (everything above, as Newton calls it)
  factorization                dm.solver.factorize (first call: pattern analysis + numeric)
  solve                        dm.solver.solve

then PARDISO against SuperLU on the same matrix, the factorizations per permeation day (steady mode from
the drained state, and the runner's warm start on day 1 after one growth increment, via
cgfem.protocol.runner.permeation_day) and the day-0 wall times in steady and transient (ramp + hold)
mode. Prints markdown tables.

Usage: python benchmarks/newton.py [--config configs/paper_shear.yaml] [--set key=value ...]
                                   [--repeat 5] [--no-superlu] [--no-days] [--no-transient]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


MIN_TIMES: dict = {}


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper_shear.yaml"))
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-superlu", action="store_true", help="skip the SuperLU factorization (slow)")
    ap.add_argument("--no-days", action="store_true", help="skip the day-0/day-1 permeation runs")
    ap.add_argument("--no-transient", action="store_true", help="skip the transient (ramp + hold) day 0")
    args = ap.parse_args(argv)

    import numba
    from threadpoolctl import threadpool_limits

    from cgfem.config import load_config
    from cgfem.constitutive import kernels as ck
    from cgfem.constitutive.permeability import permeability
    from cgfem.fem import kernels as fk
    from cgfem.growth.state import Densities, SpecimenGrowth
    from cgfem.protocol.permeation import (drained_equilibrium, permeate_steady, permeate_transient,
                                           supply_pressure)
    from cgfem.protocol.specimen import build_specimen
    from cgfem.solver.linear import make_linear_solver

    cfg = load_config(args.config, args.overrides)
    threads = cfg.solver.threads
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    limits = threadpool_limits(threads)  # MKL (PARDISO) and BLAS threads  # noqa: F841

    t0 = time.perf_counter()
    sp = build_specimen(cfg)
    t_build = time.perf_counter() - t0
    m, prm, b = sp.model, sp.params, sp.model.bases
    rho = Densities.from_config(cfg)
    sg = SpecimenGrowth.day0(cfg, b.vol, sp.F0c)
    gs = sg.mechanics(rho)
    perm = cfg.protocol.permeation
    v = perm.velocity_um_per_s * 1e-3
    current = perm.flux_area == "current"

    t0 = time.perf_counter()
    x0, st_pre = drained_equilibrium(sp, np.zeros(m.ndof), gs, platen_from=cfg.specimen.height_mm,
                                     platen_to=cfg.protocol.precompression.height_mm,
                                     name="precompression")
    t_pre = time.perf_counter() - t0
    dm = m.dofmap("permeation", p_fixed="drain")
    print(f"# Newton benchmark: {Path(args.config).name}, {m.nel} elements, {m.nnodes} nodes, "
          f"threads {threads} (numba {numba.get_num_threads()}, layer {numba.threading_layer()}), "
          f"linear solver {dm.solver.name}\n")
    print(f"model build {t_build:.2f} s; precompression {t_pre:.2f} s ({st_pre.steps} steps, "
          f"{st_pre.newton_iterations} Newton iterations, {st_pre.factorizations} factorizations)\n")

    # ------------------------------------------------------------------ one Newton iteration, by part
    u, p = m.split(x0)
    ue = np.ascontiguousarray(u[m.tE])
    pe = np.ascontiguousarray(p[m.tE])
    F, P, A = m._F, m._P, m._A
    nel, nqp = b.dV.shape
    status = np.zeros((nel, nqp), dtype=np.int8)
    k = np.empty((nel, nqp))
    dk = np.empty((nel, nqp))
    pst = np.zeros((nel, nqp), dtype=np.int8)

    def f_defgrad():
        fk.deformation_gradient(b.dN, ue, F)
        return np.linalg.det(F)

    J = f_defgrad()
    Jn = J.copy()

    def f_const():
        ck.solid_pk1_tangent(F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu, prm.fib_dir,
                             prm.fib_mod, P, A, status)

    def f_perm():
        permeability(J, gs.phi_s_ref, prm.law, prm.k0_mm2_per_MPa_s, prm.M, prm.e0, k, dk, pst)

    def f_elem():
        fk.biphasic_elements(b.dN, b.Nq, b.dV, F, P, A, pe, k, dk, Jn, 0.0, 1.0, m.Qel, m.rot_el,
                             True, m._Ke, m._Re)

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

    def f_assemble():
        return sp.assembler.assemble(x0, dm, gs, steady=True, velocity=v, current_area=current)

    def f_residual():
        return sp.assembler.assemble(x0, dm, gs, steady=True, velocity=v, current_area=current,
                                     with_tangent=False)

    times = {}
    for name, fn in (("deformation gradient + det", f_defgrad),
                     ("constitutive kernels (solid_pk1_tangent)", f_const),
                     ("permeability", f_perm),
                     ("element matrices (biphasic_elements)", f_elem),
                     ("supply-face flux facets", f_facets),
                     ("scatter into fixed CSR (+ vectors)", f_scatter)):
        times[name] = _median_time(fn, args.repeat, name)
    t_asm = _median_time(f_assemble, args.repeat, "asm")
    t_res = _median_time(f_residual, args.repeat, "res")
    ev = f_assemble()
    K, R = ev.K, ev.R

    solver = make_linear_solver(cfg.solver.linear)
    t0 = time.perf_counter()
    solver.factorize(K)
    t_first = time.perf_counter() - t0
    t_fact = _median_time(lambda: solver.factorize(K), args.repeat, "fact")
    t_solve = _median_time(lambda: solver.solve(-R), args.repeat, "solve")
    dx = solver.solve(-R)
    rel_res = float(np.abs(K @ dx + R).max() / np.abs(R).max())

    mn = MIN_TIMES
    rows = [(name, f"{t * 1e3:.1f}", f"{mn[name] * 1e3:.1f}") for name, t in times.items()]
    rows += [("**full assembly with tangent (Assembler.assemble)**", f"**{t_asm * 1e3:.1f}**",
              f"{mn['asm'] * 1e3:.1f}"),
             ("residual-only assembly (line search)", f"{t_res * 1e3:.1f}", f"{mn['res'] * 1e3:.1f}"),
             (f"first factorization ({solver.name}: analysis + numeric)", f"{t_first * 1e3:.0f}", "-"),
             (f"**numeric refactorization ({solver.name})**", f"**{t_fact * 1e3:.0f}**",
              f"{mn['fact'] * 1e3:.0f}"),
             (f"solve ({solver.name})", f"{t_solve * 1e3:.1f}", f"{mn['solve'] * 1e3:.1f}"),
             ("**one full Newton iteration (assembly + factorization + solve + 1 residual)**",
              f"**{(t_asm + t_fact + t_solve + t_res) * 1e3:.0f}**",
              f"{(mn['asm'] + mn['fact'] + mn['solve'] + mn['res']) * 1e3:.0f}")]
    print(f"free dofs {dm.nfree}, nnz {dm.nnz} ({dm.nnz / dm.nfree:.0f} per row), "
          f"solve residual |K dx + R|/|R| = {rel_res:.1e}\n")
    print(_table(["part of one Newton iteration", f"median of {args.repeat} (ms)", "min (ms)"], rows))
    kern = (times["constitutive kernels (solid_pk1_tangent)"] + times["element matrices (biphasic_elements)"]
            + times["scatter into fixed CSR (+ vectors)"])
    print(f"\nkernels + element matrices + scatter = {kern * 1e3:.0f} ms = {kern / t_fact:.0%} of one "
          f"numeric factorization; full assembly = {t_asm / t_fact:.0%} (target < 20 %)\n")

    if not args.no_superlu:
        rows = [(solver.name, f"{t_first:.2f}", f"{t_fact:.2f}", f"{t_solve:.3f}")]
        other = "superlu" if solver.name == "pardiso" else "pardiso"
        try:
            s2 = make_linear_solver(other)
            t0 = time.perf_counter()
            s2.factorize(K)
            t2 = time.perf_counter() - t0
            t0 = time.perf_counter()
            s2.factorize(K)
            t2b = time.perf_counter() - t0
            t0 = time.perf_counter()
            dx2 = s2.solve(-R)
            t2s = time.perf_counter() - t0
            rows.append((other, f"{t2:.2f}", f"{t2b:.2f}", f"{t2s:.3f}"))
            agree = float(np.abs(dx2 - dx).max() / np.abs(dx).max())
            print(_table(["solver", "first factorization (s)", "refactorization (s)", "solve (s)"], rows))
            print(f"\nsolutions agree to {agree:.1e} (max relative)\n")
        except Exception as exc:  # pragma: no cover - e.g. no MKL on this platform
            print(f"{other}: not available ({exc})\n")
        del solver

    if args.no_days:
        return
    # ------------------------------------------------------------------ permeation days
    from cgfem.growth.triggers import stimulated_mask
    from cgfem.protocol.progress import Progress
    from cgfem.protocol.runner import DayState, RunContext, grow_and_reequilibrate, permeation_day
    from cgfem.protocol.specimen import centroid_fields

    day_rows = []
    dm.solver = make_linear_solver(cfg.solver.linear)  # no factorization left over from above
    f0 = dm.stats["factorizations"]
    t0 = time.perf_counter()
    xs, st = permeate_steady(sp, x0, gs, v, current_area=current)
    wall = time.perf_counter() - t0
    dp_steady = supply_pressure(sp, xs)
    day_rows.append(("day 0, steady mode (continuation from the drained state)", st.steps,
                     st.newton_iterations, dm.stats["factorizations"] - f0, f"{wall:.1f}",
                     f"{dp_steady:.4f}"))

    # the runner's path: day-0 steady, one growth increment + drained re-equilibration, day-1 warm start
    with tempfile.TemporaryDirectory() as tmp:
        ctx = RunContext(cfg, Path(tmp), sp, rho, Progress(quiet=True, total_days=1))
        ctx._warm_base = None
        state = DayState(0, x0, sg)
        cf = centroid_fields(sp, xs, gs)
        stim = stimulated_mask(cfg.protocol.growth.trigger, cf)
        t0 = time.perf_counter()
        state1 = grow_and_reequilibrate(ctx, state, stim)
        t_grow = time.perf_counter() - t0
        ctx._warm_base = state.x
        f0 = dm.stats["factorizations"]
        t0 = time.perf_counter()
        x1, st1 = permeation_day(ctx, state1, xs)
        wall = time.perf_counter() - t0
        day_rows.append((f"day 1, runner warm start ({st1.name}; growth + re-equilibration "
                         f"{t_grow:.1f} s before)", st1.steps, st1.newton_iterations,
                         dm.stats["factorizations"] - f0, f"{wall:.1f}",
                         f"{supply_pressure(sp, x1):.4f}"))
        # the same day-1 state by continuation from its drained state (what the warm start saves)
        f0 = dm.stats["factorizations"]
        t0 = time.perf_counter()
        x1c, st1c = permeate_steady(sp, state1.x, state1.growth.mechanics(rho), v, current_area=current)
        wall = time.perf_counter() - t0
        day_rows.append(("day 1, steady mode from the drained state (no warm start)", st1c.steps,
                         st1c.newton_iterations, dm.stats["factorizations"] - f0, f"{wall:.1f}",
                         f"{supply_pressure(sp, x1c):.4f}"))

    if not args.no_transient:
        dm.solver = make_linear_solver(cfg.solver.linear)
        f0 = dm.stats["factorizations"]
        t0 = time.perf_counter()
        xt, stt = permeate_transient(sp, x0, gs, v, perm.ramp_s, dt0=perm.dt_initial_s,
                                     steady_rtol=perm.steady_rtol, hold_max_s=perm.hold_max_s,
                                     current_area=current)
        wall = time.perf_counter() - t0
        _, ps = m.split(xs)
        _, pt = m.split(xt)
        day_rows.append((f"day 0, transient (ramp {perm.ramp_s:g} s + hold to {stt.extra['time_s']:.0f} s, "
                         f"steady_rtol {perm.steady_rtol:g}; max abs(p - p_steady) = "
                         f"{np.abs(pt - ps).max():.1e} MPa)", stt.steps, stt.newton_iterations,
                         dm.stats["factorizations"] - f0, f"{wall:.1f}", f"{supply_pressure(sp, xt):.4f}"))
    print(_table(["permeation day", "steps", "Newton iterations", "factorizations", "wall (s)",
                  "pressure drop (MPa)"], day_rows))


if __name__ == "__main__":
    sys.exit(main())
