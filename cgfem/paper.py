"""`cgfem paper`: the paper's five specimens, the extended run, figures and REPORT.md.

Runs (folders under the output root, default results/paper):

* ``day0``            configs/paper_day0.yaml: the day-0 verification specimen (postgrowth day 0)
* ``day0_transient``  the same in the paper's transient mode (500 s ramp + hold), no postgrowth
* ``permeation``      configs/paper_permeation.yaml grown to day 20 (the paper stopped converging on
                      day 14); postgrowth on days 6 and 12 from that run's checkpoints
* ``shear``           configs/paper_shear.yaml, 12 days, postgrowth on days 6 and 12
* ``day0_holmes_mow``  day 0 with the printed Eq. (6) on the paper mesh (no steady state exists
                      there at 0.5 um/s)
* ``permeation_holmes_mow``, ``shear_holmes_mow``  both triggers with Eq. (6) on a column mesh fine
                      enough through the thickness (48 layers) to carry 0.5 um/s on day 0; the
                      confined specimen with the radius held is radially uniform, so a narrow radial
                      mesh changes nothing until the release

``quick`` runs the same pipeline on the axisymmetric fast path (`mesh.kind: axisymmetric`) with the
paper's resolution (12 layers, 26 elements along the radius; 48 layers for the Eq. (6) columns): the
same confined answers as the quarter disk to solver precision, in about a minute.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from cgfem.errors import NumericalError

QUICK_MESH = {"kind": "axisymmetric", "n_thickness": 12, "n_radial": 26}
FINE_COLUMN = {"n_thickness": 48, "n_radial": 4}
QUICK_COLUMN = {"kind": "axisymmetric", "n_thickness": 48, "n_radial": 26}
EXTENDED_DAYS = 20


@dataclass
class PaperRun:
    key: str
    config: str
    overrides: list = field(default_factory=list)
    postgrowth_days: list | None = None     # None: the config's own postgrowth.days
    mesh: dict | None = None                # mesh overrides (full run)
    quick_mesh: dict | None = None          # mesh overrides (quick run)
    status: str = "not run"
    message: str = ""
    wall_s: float = 0.0


def paper_runs(configs_dir: Path, quick: bool) -> list[PaperRun]:
    c = Path(configs_dir)
    return [
        PaperRun("day0", str(c / "paper_day0.yaml")),
        PaperRun("day0_transient", str(c / "paper_day0.yaml"),
                 ["protocol.permeation.mode=transient", "postgrowth.days=[]"], []),
        PaperRun("permeation", str(c / "paper_permeation.yaml"),
                 [f"protocol.growth.days={EXTENDED_DAYS}"], [6, 12]),
        PaperRun("shear", str(c / "paper_shear.yaml")),
        PaperRun("day0_holmes_mow", str(c / "paper_day0.yaml"),
                 ["material.permeability.law=holmes_mow"]),
        PaperRun("permeation_holmes_mow", str(c / "paper_permeation.yaml"),
                 ["material.permeability.law=holmes_mow"], mesh=FINE_COLUMN, quick_mesh=QUICK_COLUMN),
        PaperRun("shear_holmes_mow", str(c / "paper_shear.yaml"),
                 ["material.permeability.law=holmes_mow"], mesh=FINE_COLUMN, quick_mesh=QUICK_COLUMN),
    ]


def run_paper(out_root: Path, configs_dir: Path = Path("configs"), quick: bool = False,
              figures: bool = True, only: list[str] | None = None, log=print,
              days: int | None = None, mesh: dict | None = None) -> list[PaperRun]:
    """`days`/`mesh`: a reduced pipeline (growth days and postgrowth on the last day; mesh keys)
    for tests; the default is the paper's protocol."""
    from cgfem.config import load_config
    from cgfem.io.rundir import prepare_run_dir, write_resolved_config
    from cgfem.protocol.runner import run_experiment, run_postgrowth

    out_root = Path(out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    runs = paper_runs(configs_dir, quick)
    if only:
        runs = [r for r in runs if r.key in only]
    for r in runs:
        overrides = list(r.overrides) + [f"name={r.key}"]
        m = (r.quick_mesh or QUICK_MESH) if quick else (r.mesh or {})
        if mesh is not None and not r.quick_mesh:
            m = mesh
        overrides += [f"mesh.{k}={v}" for k, v in m.items()]
        pg_override = r.postgrowth_days
        if days is not None and "paper_day0" not in r.config:
            extra = days + max(1, days // 2) if r.key.startswith("permeation") else days
            overrides += [f"protocol.growth.days={extra}", f"postgrowth.days=[{days}]"]
            pg_override = [days]
        cfg = load_config(r.config, overrides)
        pg_days = list(cfg.postgrowth.days) if pg_override is None else pg_override
        run_dir = prepare_run_dir(out_root / r.key, r.key, overwrite=True)
        write_resolved_config(run_dir, cfg)
        t0 = time.perf_counter()
        log(f"== {r.key}: {Path(r.config).name} {' '.join(r.overrides)}")
        try:
            run_experiment(cfg, run_dir, quiet=True, postgrowth=False)
            r.status = "done"
        except NumericalError as exc:
            r.status, r.message = "numerical_failure", str(exc)
            log(f"   stopped: {exc}")
        done_pg = [d for d in pg_days if (run_dir / "checkpoints" / f"day_{d:03d}.npz").exists()
                   and (r.status == "done" or d < _days_completed(run_dir))]
        if done_pg:
            try:
                run_postgrowth(cfg, run_dir, done_pg)
            except NumericalError as exc:
                r.status, r.message = "postgrowth_failure", str(exc)
                log(f"   postgrowth stopped: {exc}")
        if figures:
            from cgfem.protocol.runner import draw_figures

            draw_figures(run_dir, log)
        r.wall_s = time.perf_counter() - t0
        log(f"   {r.status} in {r.wall_s:.0f} s")
    perm = next((r for r in runs if r.key == "permeation"), None)
    if perm is not None and perm.status in ("done", "postgrowth_failure", "numerical_failure"):
        log("== permeation: flux capacity of the grown specimen (pressure-controlled continuation)")
        t0 = time.perf_counter()
        rows = capacity_table(out_root / "permeation", log=log)
        log(f"   {len(rows)} days in {time.perf_counter() - t0:.0f} s")
    from cgfem.report import write_report

    write_report(out_root, runs)
    return runs


def capacity_table(run_dir: Path, days=None, log=print) -> list[dict]:
    """Largest steady flux of the bioreactor specimen on chosen days (from the checkpoints):
    tables/capacity.csv with day, max_flux_um_per_s, pressure_at_max_MPa, limited_by."""
    from cgfem.config import load_config
    from cgfem.growth.params import growth_params_from_config
    from cgfem.io.tables import write_csv
    from cgfem.protocol.permeation import flux_capacity
    from cgfem.protocol.runner import checkpoint_path, load_checkpoint
    from cgfem.protocol.specimen import build_specimen

    run_dir = Path(run_dir)
    cfg = load_config(run_dir / "config.resolved.yaml")
    last = max(int(p.stem[4:]) for p in (run_dir / "checkpoints").glob("day_*.npz"))
    days = days if days is not None else sorted({0, last})
    sp = build_specimen(cfg)
    rho = growth_params_from_config(cfg).rho
    rows = []
    for d in days:
        st = load_checkpoint(checkpoint_path(run_dir, d), sp.model.nel, sp.model.ndof)
        fc = flux_capacity(sp, st.x, st.growth.mechanics(rho), 10.0e-3)
        rows.append({"day": d, "max_flux_um_per_s": fc.max_flux_mm_per_s * 1e3,
                     "pressure_at_max_MPa": fc.pressure_at_max_MPa, "limited_by": fc.reason})
        log(f"   day {d}: largest steady flux {fc.max_flux_mm_per_s * 1e3:.3f} um/s "
            f"at {fc.pressure_at_max_MPa:.3f} MPa ({fc.reason})")
        write_csv(run_dir / "tables" / "capacity.csv", rows)
    return rows


def _days_completed(run_dir: Path) -> int:
    import pandas as pd

    p = run_dir / "tables" / "daily.csv"
    return len(pd.read_csv(p)) if p.exists() else 0
