"""The whole protocol from one config: precompression, the growth days, postgrowth experiments.

Days (docs/guide-run.md, "What a run does"): permeation is solved on days 0..N; growth increments are applied after
the permeation of days 0..N-1, followed by the drained re-equilibration of the grown, residually
stressed specimen in the bioreactor (radius held at the chamber wall, drain fixed, platen at the
precompression height). `checkpoints/day_NNN.npz` holds the state with NNN increments; a run can be
resumed from the last one and loses at most the day in progress.

One driver, `run_protocol(cfg, sink)`, produces the rows of the tables (`RunContext.daily`,
`.profiles`, `.postgrowth`) and the day states; what else happens to them is the sink's job: the base
`Sink` keeps everything in memory (`cgfem.evaluate`: no file written), `RunFolder` writes the run
folder of `cgfem run` (tables after every day, VTU, checkpoints, run.json, figures, resume). The
postgrowth experiments start from the day states kept in memory (only those of `postgrowth.days`);
a resumed run reads the states of days before the resume point from their checkpoints.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cgfem.errors import ContactLostError, InputError, NumericalError, OutOfMemoryError
from cgfem.growth.params import GrowthParams, growth_params_from_config
from cgfem.growth.state import Densities, SpecimenGrowth, grow
from cgfem.growth.triggers import stimulated_mask
from cgfem.io.tables import write_csv
from cgfem.protocol.checkpoints import (DayState, checkpoint_path, last_checkpoint,  # noqa: F401
                                        load_checkpoint, load_warm_start, save_checkpoint, snapshot)
from cgfem.protocol.fields import daily_row, layer_profiles, platen_stress
from cgfem.protocol.material_day import apply_material_day
from cgfem.protocol.permeation import (drained_equilibrium, permeate_steady, permeate_transient,
                                       supply_pressure)
from cgfem.protocol.progress import Progress
from cgfem.config.schedule import platen_height_mm, velocity_um_per_s
from cgfem.protocol.specimen import Specimen, build_specimen, centroid_fields

#: the table rates (%/day) used for the growth increment that starts on the day (after the time law,
#: before per-element feedback factors); empty on the last day, where no increment starts
RATE_COLUMNS = ["rate_pg_unstimulated_percent_per_day", "rate_col_unstimulated_percent_per_day",
                "rate_pg_stimulated_percent_per_day", "rate_col_stimulated_percent_per_day"]
DAILY_COLUMNS = ["day", "pressure_drop_MPa", "supply_stress_zz_MPa", "max_tresca_MPa",
                 "stimulated_fraction", "max_compressive_strain", "newton_iterations", "wall_s",
                 "velocity_um_per_s", "platen_height_mm", *RATE_COLUMNS]
PROFILE_COLUMNS = ["day", "layer", "z_mm", "pressure_MPa", "tresca_MPa", "stress_rr_MPa",
                   "stress_tt_MPa", "stress_zz_MPa", "stretch_zz", "flux_um_per_s",
                   "permeability_m2_per_Pa_s", "stimulated_fraction", "phi_s"]


@dataclass
class Timers:
    permeation: float = 0.0
    growth_solve: float = 0.0
    re_equilibration: float = 0.0
    io: float = 0.0
    precompression: float = 0.0
    postgrowth: float = 0.0

    def as_dict(self):
        return {k: round(v, 3) for k, v in self.__dict__.items()}


def set_threads(n: int) -> None:
    """`solver.threads` for numba's kernels and the BLAS/MKL pools (PARDISO)."""
    import numba

    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(int(n))
    except Exception:  # no controllable pool: nothing to limit
        pass


# ------------------------------------------------------------------------------------ the run
@dataclass
class RunContext:
    cfg: object
    run_dir: Path | None
    sp: Specimen
    gp: GrowthParams
    progress: Progress
    timers: Timers = field(default_factory=Timers)
    daily: list = field(default_factory=list)
    profiles: list = field(default_factory=list)
    vtu_entries: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    postgrowth: list = field(default_factory=list)     # PostgrowthResult of each finished day
    keep_days: set = field(default_factory=set)        # the postgrowth days, whose states are kept
    kept: dict = field(default_factory=dict)           # day -> DayState of those days

    @property
    def rho(self) -> Densities:
        return self.gp.rho


def start_state(ctx: RunContext) -> DayState:
    """Precompression of the day-0 specimen (drained, platen 0.29 -> 0.25 mm)."""
    sp, cfg = ctx.sp, ctx.cfg
    t0 = time.perf_counter()
    sg = SpecimenGrowth.day0(ctx.gp, sp.model.element_volumes(), sp.F0c)
    apply_material_day(sp, ctx.gp, 0)
    x = np.zeros(sp.model.ndof)
    h0 = platen_height_mm(cfg, 0)
    x, st = drained_equilibrium(
        sp, x, sg.mechanics(ctx.rho), platen_from=cfg.specimen.height_mm,
        platen_to=h0, name="precompression",
        progress=lambda lam, r: ctx.progress.status(0, "precompression", f"{lam:.0%}"))
    ctx.steps.append(st.__dict__)
    ctx.timers.precompression += time.perf_counter() - t0
    ctx.progress.log(f"precompression to {h0:g} mm: "
                     f"{st.steps} steps, {st.newton_iterations} Newton iterations")
    return DayState(0, x, sg)


def permeation_day(ctx: RunContext, state: DayState, warm: np.ndarray | None):
    """The day's permeation steady state (direct steady solve, or ramp + hold)."""
    sp, perm = ctx.sp, ctx.cfg.protocol.permeation
    gs = state.growth.mechanics(ctx.rho)
    v = velocity_um_per_s(ctx.cfg, state.day) * 1e-3
    if v == 0.0:
        # rest day: no flow, the day's state is the drained bioreactor state (p = 0)
        from cgfem.protocol.permeation import StepStats

        x = state.x.copy()
        sp.model.set_pressure(x, 0.0)
        return x, StepStats("rest_day", True, 0, 0, 0, 0.0)
    current = perm.flux_area == "current"
    report = lambda lam, r: ctx.progress.status(state.day, "permeation",
                                                f"{lam:.3g} ({r.iterations} Newton its)")
    if perm.mode == "transient":
        return permeate_transient(sp, state.x, gs, v, perm.ramp_s, dt0=perm.dt_initial_s,
                                  steady_rtol=perm.steady_rtol, hold_max_s=perm.hold_max_s,
                                  current_area=current, progress=report)
    if warm is not None and (state.day == 0
                             or velocity_um_per_s(ctx.cfg, state.day - 1) != velocity_um_per_s(ctx.cfg, state.day)):
        warm = None        # yesterday's steady state is a Newton start only at the same velocity
    if warm is not None:
        # the steady state moves little from one day to the next: try Newton from yesterday's
        from cgfem.solver.newton import newton

        dm = sp.model.bc("permeation")
        xw = warm.copy()
        uw, _ = sp.model.split(xw)
        uw[:] = sp.model.split(state.x)[0] + (sp.model.split(warm)[0]
                                              - sp.model.split(ctx._warm_base)[0])
        f0 = dm.stats["factorizations"]
        t0 = time.perf_counter()
        xn, res = newton(lambda y: sp.assembler.assemble(y, dm, gs, steady=True, velocity=v,
                                                         current_area=current),
                         xw, dm, sp.model, sp.scales(v), sp.newton_opts)
        if res.converged:
            from cgfem.protocol.permeation import StepStats

            return xn, StepStats("permeation_steady_warm", True, 1, res.iterations,
                                 dm.stats["factorizations"] - f0, time.perf_counter() - t0)
    return permeate_steady(sp, state.x, gs, v, current_area=current, progress=report)


def record_day(ctx: RunContext, state: DayState, x_perm, stats, wall):
    sp, cfg = ctx.sp, ctx.cfg
    trig = cfg.protocol.growth.trigger
    gs = state.growth.mechanics(ctx.rho)
    cf = centroid_fields(sp, x_perm, gs)
    stim = stimulated_mask(trig, cf)
    half = trig.tresca == "half"
    p_sup = supply_pressure(sp, x_perm)
    szz = platen_stress(sp, x_perm, gs)
    ctx.daily.append({**daily_row(state.day, sp, cf, p_sup, szz, stim, stats.newton_iterations,
                                  wall, half),
                      "velocity_um_per_s": velocity_um_per_s(cfg, state.day),
                      "platen_height_mm": platen_height_mm(cfg, state.day),
                      **rate_row(ctx.gp, state.day, cfg.protocol.growth.days)})
    ctx.profiles.extend(layer_profiles(state.day, sp, cf, stim, half))
    return cf, stim


def rate_row(gp: GrowthParams, day: int, n_days: int) -> dict:
    """The RATE_COLUMNS of `day`'s daily row: the table rates of increment `day` (None on the last
    day: no increment starts there)."""
    if day >= n_days:
        return dict.fromkeys(RATE_COLUMNS)
    (u_pg, u_col), (s_pg, s_col) = gp.table_rates(day)
    return dict(zip(RATE_COLUMNS, map(float, (u_pg, u_col, s_pg, s_col))))


def check_contact(ctx: RunContext, day: int, row: dict) -> None:
    """The contact verdict of a recorded day (`protocol.contact_check`): a tensile solid stress_zz
    at the supply platen (> 0, no tolerance) raises ContactLostError (status contact_lost)."""
    cfg = ctx.cfg
    szz = float(row["supply_stress_zz_MPa"])
    if not cfg.protocol.contact_check or not szz > 0.0:
        return
    strain = 1.0 - platen_height_mm(cfg, day) / cfg.specimen.height_mm
    raise ContactLostError(
        f"contact lost: the solid stress at the supply platen is {szz:+.4g} MPa (tensile) at "
        f"{100 * strain:.1f} % precompression; the disk would lift off the platen (a larger "
        f"protocol.precompression keeps contact: cgfem design min-precompression)",
        day=None, stress_MPa=szz)


def write_tables(ctx: RunContext):
    t0 = time.perf_counter()
    tables = ctx.run_dir / "tables"
    write_csv(tables / "daily.csv", ctx.daily, DAILY_COLUMNS)
    write_csv(tables / "profiles.csv", ctx.profiles, PROFILE_COLUMNS)
    ctx.timers.io += time.perf_counter() - t0


def write_day_vtu(ctx: RunContext, state: DayState, x, cf, stim):
    if not ctx.cfg.output.vtu:
        return
    from cgfem.io.vtu import write_pvd
    from cgfem.protocol.vtkfields import specimen_vtu

    t0 = time.perf_counter()
    name = f"day_{state.day:03d}.vtu"
    specimen_vtu(ctx.run_dir / "vtu" / name, ctx.sp, x, state.growth, ctx.rho, cf, stim,
                 ctx.cfg.postgrowth.n_slices)
    ctx.vtu_entries = [e for e in ctx.vtu_entries if e[1] != name] + [(float(state.day), name)]
    write_pvd(ctx.run_dir / "vtu" / "specimen.pvd", ctx.vtu_entries)
    ctx.timers.io += time.perf_counter() - t0


def grow_and_reequilibrate(ctx: RunContext, state: DayState, stim) -> DayState:
    sp, cfg = ctx.sp, ctx.cfg
    t0 = time.perf_counter()
    # collagen remodeling: the growth solve and the re-equilibration see the network of the
    # state with day + 1 increments (cgfem.growth.laws)
    apply_material_day(sp, ctx.gp, state.day + 1)
    sg, rep = grow(state.growth, stim, ctx.gp, sp.params, day=state.day)
    ctx.timers.growth_solve += time.perf_counter() - t0
    t0 = time.perf_counter()
    h = platen_height_mm(cfg, state.day)
    try:
        x, st = drained_equilibrium(sp, state.x, sg.mechanics(ctx.rho), platen_from=h,
                                    platen_to=h, name="re-equilibration")
    except NumericalError:
        x, st = _reequilibrate_gradually(ctx, state, sg)
    ctx.steps.append({**st.__dict__, "day": state.day})
    h_next = platen_height_mm(cfg, state.day + 1)
    if h_next != h:
        # a per-day platen schedule: drained step to the next day's height before its permeation
        x, st = drained_equilibrium(sp, x, sg.mechanics(ctx.rho), platen_from=h, platen_to=h_next,
                                    name="platen move")
        ctx.steps.append({**st.__dict__, "day": state.day + 1})
        ctx.progress.log(f"day {state.day + 1}: platen moved drained {h:g} -> {h_next:g} mm "
                         f"({st.steps} steps)")
    ctx.timers.re_equilibration += time.perf_counter() - t0
    return DayState(state.day + 1, x, sg)


def _reequilibrate_gradually(ctx, state, sg_new):
    """Continuation in the growth increment when one Newton solve cannot take the whole day."""
    from cgfem.solver.steps import Step, run_step
    from cgfem.state import GrowthState

    sp = ctx.sp
    g0, g1 = state.growth.mechanics(ctx.rho), sg_new.mechanics(ctx.rho)
    dm = sp.model.bc("bioreactor_drained")

    def at(lam):
        mix = lambda a, b: (1 - lam) * a + lam * b
        return GrowthState(mix(g0.Hp, g1.Hp), mix(g0.Hc, g1.Hc), mix(g0.phi_s_ref, g1.phi_s_ref))

    def residual(lam):
        gs = at(lam)
        return lambda y: sp.assembler.assemble(y, dm, gs, steady=True)

    step = Step("re-equilibration", dm, sp.model, residual, sp.scales(), sp.newton_opts,
                stepping=sp.step_opts)
    x, cres = run_step(step, state.x)
    if not cres.converged:
        from cgfem.protocol.permeation import _explain

        raise NumericalError(_explain(cres.failure, sp, "re-equilibration after growth"),
                             day=state.day, step="re-equilibration")
    from cgfem.protocol.permeation import StepStats

    return x, StepStats("re-equilibration", True, len(cres.steps), cres.newton_iterations)


@dataclass
class RunOutcome:
    status: str            # run.json's words: done | contact_lost | numerical_failure | out_of_memory
    failure: Exception | None
    ctx: RunContext
    info: dict


class Sink:
    """Where a run's rows and states go besides memory: nowhere (this base class, `cgfem.evaluate`).

    `run_protocol` calls `open` once the specimen is built, `day_state` for every drained state
    (day 0 after the precompression, then after each growth increment), `day_recorded` after each
    day's rows are appended, `postgrowth_day` after each postgrowth day, and `finish` at the end
    (`interrupted` on Ctrl-C)."""

    run_dir = None
    ctx = None

    def open(self, ctx: RunContext):
        """None to start from the precompression, or (state, warm, warm_base) to resume."""
        self.ctx = ctx
        return None

    def day_state(self, ctx: RunContext, state: DayState, warm=None) -> None:
        pass

    def day_recorded(self, ctx: RunContext, state: DayState, x, cf, stim) -> None:
        pass

    def saved_state(self, ctx: RunContext, day: int) -> DayState:
        raise InputError(f"no state of day {day} kept for the postgrowth experiments")

    def postgrowth_day(self, ctx: RunContext, res) -> None:
        pass

    def finish(self, ctx: RunContext, t_start: float, status: str, failure) -> dict:
        return _finish(ctx, ctx.cfg, t_start, status, failure, None)

    def interrupted(self, ctx: RunContext, t_start: float) -> None:
        pass


class RunFolder(Sink):
    """The run folder of `cgfem run`: tables after every day, VTU, checkpoints, run.json, figures."""

    def __init__(self, run_dir, resume: bool = False):
        self.run_dir, self.resume = Path(run_dir), resume

    def open(self, ctx: RunContext):
        self.ctx = ctx
        if not self.resume:
            return None
        from cgfem.io.vtu import read_pvd
        from cgfem.protocol.recovery import find_resume_point

        run_dir, progress, sp, n_days = self.run_dir, ctx.progress, ctx.sp, ctx.cfg.protocol.growth.days
        # a daily.csv written before the rate columns existed is whole without them: its days used
        # the rates of the (checked unchanged) config, which fill them in
        required = [c for c in DAILY_COLUMNS if c not in RATE_COLUMNS]
        rp = find_resume_point(run_dir, sp.model.nel, sp.model.ndof, ctx.cfg.mesh.n_thickness,
                               required, PROFILE_COLUMNS, progress.log)
        path, state = rp.path, rp.state
        if state.day > n_days:
            raise InputError(f"{path.name} holds {state.day} growth increments, more than "
                             f"protocol.growth.days = {n_days}; resume with at least that many days")
        ctx.daily = [{**r, **rate_row(ctx.gp, int(r["day"]), n_days)} for r in rp.daily]
        ctx.profiles = rp.profiles
        ctx.vtu_entries = [e for e in read_pvd(run_dir / "vtu" / "specimen.pvd") if e[0] < state.day]
        progress.log(f"resuming from {path.name} (day {state.day})")
        return state, rp.warm, rp.warm_base

    def day_state(self, ctx, state, warm=None):
        save_checkpoint(self.run_dir, state, ctx.cfg, warm=warm)

    def day_recorded(self, ctx, state, x, cf, stim):
        write_tables(ctx)
        write_day_vtu(ctx, state, x, cf, stim)

    def saved_state(self, ctx, day):
        path = checkpoint_path(self.run_dir, day)
        if not path.exists():
            raise InputError(f"{path}: no checkpoint for day {day}")
        return load_checkpoint(path, ctx.sp.model.nel, ctx.sp.model.ndof)

    def postgrowth_day(self, ctx, res):
        from cgfem.protocol.postgrowth_tables import write_day_tables, write_released_vtu

        write_day_tables(self.run_dir, res)
        if ctx.cfg.output.vtu:
            write_released_vtu(self.run_dir, ctx.sp, res)

    def finish(self, ctx, t_start, status, failure):
        from cgfem.io.provenance import write_run_json

        if ctx.cfg.output.figures and ctx.daily:
            t0 = time.perf_counter()
            draw_figures(self.run_dir, ctx.progress.log)
            ctx.timers.io += time.perf_counter() - t0
        return _finish(ctx, ctx.cfg, t_start, status, failure, write_run_json)

    def interrupted(self, ctx, t_start):
        from cgfem.io.provenance import write_run_json

        _finish(ctx, ctx.cfg, t_start, "interrupted", None, write_run_json)


def _keep(ctx: RunContext, state: DayState) -> None:
    """Keep the state of a postgrowth day (a copy, as its checkpoint gives it back)."""
    if state.day in ctx.keep_days:
        ctx.kept[state.day] = snapshot(state)


def _postgrowth_state(ctx: RunContext, sink: Sink, day: int) -> DayState:
    state = ctx.kept.get(day)
    return state if state is not None else sink.saved_state(ctx, day)


def run_protocol(cfg, sink: Sink | None = None, quiet: bool = True,
                 postgrowth: bool = True) -> RunOutcome:
    """The whole protocol of `cfg` (see the module doc). A numerical failure during the days or
    the postgrowth experiments ends the run and is returned as `failure` (the rows of the finished
    days stay in `ctx`); one before the first day (prestretch, precompression) is raised."""
    t_start = time.perf_counter()
    sink = Sink() if sink is None else sink
    n_days = cfg.protocol.growth.days
    set_threads(cfg.solver.threads)
    progress = Progress(quiet, n_days)
    sp = build_specimen(cfg)
    ctx = RunContext(cfg, sink.run_dir, sp, growth_params_from_config(cfg), progress)
    ctx._warm_base = None
    if postgrowth:
        ctx.keep_days = set(cfg.postgrowth.days)
    start = sink.open(ctx)
    if start is not None:
        state, warm, ctx._warm_base = start
    else:
        state = start_state(ctx)
        sink.day_state(ctx, state)
        warm = None
    _keep(ctx, state)
    status, failure = "done", None
    try:
        while state.day <= n_days:
            apply_material_day(sp, ctx.gp, state.day)
            t_day = time.perf_counter()
            t0 = time.perf_counter()
            x_perm, st = permeation_day(ctx, state, warm)
            ctx.timers.permeation += time.perf_counter() - t0
            ctx.steps.append({**st.__dict__, "day": state.day})
            cf, stim = record_day(ctx, state, x_perm, st, time.perf_counter() - t_day)
            sink.day_recorded(ctx, state, x_perm, cf, stim)
            row = ctx.daily[-1]
            progress.log(f"day {state.day}: pressure drop {row['pressure_drop_MPa']:.4f} MPa, "
                         f"supply stress {row['supply_stress_zz_MPa']:.4f} MPa, stimulated "
                         f"{row['stimulated_fraction']:.1%}, {st.newton_iterations} Newton its")
            check_contact(ctx, state.day, row)
            if state.day == n_days:
                break
            warm, ctx._warm_base = x_perm, state.x
            state = grow_and_reequilibrate(ctx, state, stim)
            _keep(ctx, state)
            sink.day_state(ctx, state, warm=(warm, ctx._warm_base))
            progress.day_times.append(time.perf_counter() - t_day)
    except NumericalError as exc:
        status, failure = ("contact_lost" if isinstance(exc, ContactLostError) else "numerical_failure"), exc
        if exc.day is None:
            exc.day = state.day
            exc.args = (f"day {state.day}: {exc.args[0]}",)
        if status == "contact_lost":
            progress.log(str(exc))
    except MemoryError as exc:
        status, failure = "out_of_memory", OutOfMemoryError.from_memory_error(exc, day=state.day)
    except KeyboardInterrupt:
        sink.interrupted(ctx, t_start)
        raise
    if status == "done" and postgrowth and cfg.postgrowth.days:
        from cgfem.protocol.postgrowth import postgrowth_days

        t0 = time.perf_counter()
        try:
            postgrowth_days(cfg, sp, cfg.postgrowth.days, lambda d: _postgrowth_state(ctx, sink, d),
                            progress, ctx.postgrowth, lambda res: sink.postgrowth_day(ctx, res))
        except NumericalError as exc:
            status, failure = "numerical_failure", exc
        except MemoryError as exc:
            status, failure = "out_of_memory", OutOfMemoryError.from_memory_error(exc)
        ctx.timers.postgrowth += time.perf_counter() - t0
    info = sink.finish(ctx, t_start, status, failure)
    return RunOutcome(status, failure, ctx, info)


def run_experiment(cfg, run_dir, resume: bool = False, quiet: bool = False,
                   postgrowth: bool = True) -> dict:
    """Run the protocol of `cfg` into `run_dir` (which the caller prepared); returns run info."""
    out = run_protocol(cfg, RunFolder(run_dir, resume), quiet=quiet, postgrowth=postgrowth)
    if out.failure is not None:
        raise out.failure
    return out.info


def draw_figures(run_dir, log=None) -> None:
    """figures/*.png from the tables; a plotting problem never changes a run's outcome."""
    from cgfem.errors import CgfemError

    try:
        from cgfem.figures import plot_run

        res = plot_run(run_dir)
    except (CgfemError, ImportError, ValueError, OSError) as exc:
        if log:
            log(f"figures skipped: {exc}")
        return
    if log and getattr(res, "skipped", None):
        log(f"figures: skipped {', '.join(str(s) for s in res.skipped)}")


def _finish(ctx, cfg, t_start, status, failure, write_run_json):
    from cgfem.solver.linear import solver_for

    dms = ctx.sp.model.dofmaps
    info = {
        "status": status,
        "failure": str(failure) if failure else None,
        "days_completed": [int(r["day"]) for r in ctx.daily],
        "wall_s": round(time.perf_counter() - t_start, 3),
        "wall_split_s": ctx.timers.as_dict(),
        "mesh": {"elements": ctx.sp.model.nel, "nodes": ctx.sp.model.nnodes},
        "linear_solver": solver_for(next(iter(dms.values())), ctx.sp.model.linear_solver).name
        if dms else None,
        "dofmaps": {k: {"free_dofs": int(d.nfree), "nnz": int(d.nnz), **d.stats}
                    for k, d in dms.items()},
        "steps": ctx.steps,
        "remedies": remedies(ctx),
    }
    if write_run_json is not None:
        write_run_json(ctx.run_dir / "run.json", cfg, info)
        ctx.progress.log(f"{status}: wall {info['wall_s']:.1f} s -> {ctx.run_dir}")
    return info


def remedies(ctx) -> dict:
    """The days on which a solver remedy was needed (docs/theory.md, "Robust steps"): the steady
    state solved on the pressure-controlled branch after a stalled flux continuation, and the
    postgrowth unloading steps finished by the pseudo-time regularisation."""
    branch = sorted({int(s["day"]) for s in ctx.steps
                     if s.get("day") is not None and (s.get("extra") or {}).get("via_pressure_control")})
    relaxed = sorted((int(r.day), name) for r in ctx.postgrowth for name, st in r.stats.items()
                     if isinstance(st, dict) and "relaxation" in st)
    return {"pressure_branch_days": branch, "relaxed_steps": [f"day {d}: {n}" for d, n in relaxed]}


def run_postgrowth(cfg, run_dir, days=None):
    """`cgfem postgrow`: the postgrowth experiments from the checkpoints of an earlier run."""
    from cgfem.protocol.postgrowth import run_postgrowth_days

    days = list(cfg.postgrowth.days) if days is None else list(days)
    if not days:
        raise InputError("no postgrowth days: give --day N or set postgrowth.days")
    for d in days:
        if not checkpoint_path(run_dir, d).exists():
            raise InputError(f"{checkpoint_path(run_dir, d)}: no checkpoint for day {d}")
    out = run_postgrowth_days(cfg, Path(run_dir), days)
    if cfg.output.figures:
        draw_figures(run_dir)
    return out
