"""From a pilot to the main experiment (docs/guide-pilot.md), timed: the fit of the synthetic pilot,
a parameter-uncertainty study from the fit, `cgfem power --pilot`, and the answer table.

Steps (each the command the guide shows, run as a subprocess from the repository root):

1. ``cgfem fit configs/pilot_shear_example.csv configs/paper_shear.yaml`` on the axisymmetric path
   (12 layers, ``mesh.n_radial=2``: the slice composition does not depend on it), the four growth
   rates from the S/M/D/total GAG/WWI and COL/WWI means on days 0 and 12 -> results/pilot_shear_fit
   (target: <= 30 s for the fit; the time the fit reports, after a warm-up run);
2. ``cgfem study configs/study_pilot_shear.yaml --workers 2`` (100 cases of the rates drawn from the
   fit; target <= 3 min on 2 workers) -> results/study_pilot_shear;
3. ``cgfem power results/study_pilot_shear --pilot configs/pilot_shear_example.csv``;
4. the answer table (Markdown): n, n_upper, n_assurance (and the assurance at n) for GAG/WWI,
   COL/WWI, H_A at 30 %, the released diameter and the edge lift, day 6 and day 12 vs day 0, and the
   paired drain-vs-supply comparisons, with the load average before and after every step.

Usage: python benchmarks/pilot.py [--skip-fit] [--skip-study] [--samples 100] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RATES = [f"protocol.growth.rates_percent_per_day.{g}.{c}" for g in ("unstimulated", "stimulated") for c in ("pg", "col")]
FIT_DIR = ROOT / "results" / "pilot_shear_fit"
STUDY_DIR = ROOT / "results" / "study_pilot_shear"
PILOT = ROOT / "configs" / "pilot_shear_example.csv"
ANSWER = [  # (label, outcome, comparison)
    ("GAG/WWI, whole disk", "slices.total.gag_per_wwi", "day_vs_day0"),
    ("COL/WWI, whole disk", "slices.total.col_per_wwi", "day_vs_day0"),
    ("H_A at 30 %, whole disk", "slices.total.H_A_30_MPa", "day_vs_day0"),
    ("released diameter", "release.diameter_mm", "day_vs_day0"),
    ("edge lift", "release.edge_lift_um", "day_vs_day0"),
    ("GAG/WWI, D vs S (paired)", "slices.D.gag_per_wwi", "drain_vs_supply_paired"),
    ("COL/WWI, D vs S (paired)", "slices.D.col_per_wwi", "drain_vs_supply_paired"),
    ("pressure drop (paired, same disks)", "daily.pressure_drop_MPa", "day_vs_day0_paired"),
]


def cgfem(*args) -> tuple[float, str]:
    t0 = time.perf_counter()
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, "-m", "cgfem_cli.main", *args], cwd=ROOT, env=env, capture_output=True,
                       text=True)
    if p.returncode:
        raise SystemExit(f"cgfem {' '.join(args)}: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return time.perf_counter() - t0, p.stdout + p.stderr


def load() -> str:
    return "{:.1f}/{:.1f}/{:.1f}".format(*os.getloadavg())


def show(v) -> str:
    import pandas as pd

    return "> n_max" if pd.isna(v) else str(int(v))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-fit", action="store_true")
    ap.add_argument("--skip-study", action="store_true")
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    import pandas as pd

    log = []
    if not a.skip_fit:
        cgfem("run", "configs/paper_shear.yaml", "--set", "mesh.kind=axisymmetric", "--set", "mesh.n_radial=2",
              "--set", "protocol.growth.days=1", "--set", "postgrowth.days=[0]", "--set", "output.vtu=false",
              "--set", "output.figures=false", "--out", str(ROOT / "results" / "pilot_warmup"), "--overwrite", "-q")   # numba cache
        before = load()
        args = ["fit", str(PILOT), "configs/paper_shear.yaml", "--set", "mesh.kind=axisymmetric", "--set",
                "mesh.n_radial=2", "--measure", "gag_per_wwi", "--measure", "col_per_wwi", "--out", str(FIT_DIR)]
        for k in RATES:
            args += ["--param", k]
        wall, out = cgfem(*args)
        m = re.search(r"(\d+) model runs, ([\d.]+) s", out)
        log.append(f"fit: {m.group(1)} model runs, {m.group(2)} s (the fit's own time; {wall:.1f} s with the "
                   f"command's start), load {before} -> {load()}")
        print(out)
    if not a.skip_study:
        import shutil

        shutil.rmtree(STUDY_DIR, ignore_errors=True)           # a study folder is never overwritten
        before = load()
        wall, out = cgfem("study", "configs/study_pilot_shear.yaml", "--out", str(STUDY_DIR), "--workers",
                          str(a.workers), "--samples", str(a.samples))
        done = [ln for ln in out.splitlines() if ln.startswith(("done:", "from_fit"))]
        log.append(f"study: {' | '.join(done)}; {wall:.1f} s wall with the command's start, load {before} -> {load()}")
    wall, out = cgfem("power", str(STUDY_DIR), "--pilot", str(PILOT))
    log.append(f"power: {wall:.1f} s")
    t = pd.read_csv(STUDY_DIR / "power.csv")
    print("| measure | day | effect (%) | SD from | CV_p (df) | n | n_upper | n_assurance | assurance at n |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, outcome, comp in ANSWER:
        for day in (6, 12):
            g = t[(t.outcome == outcome) & (t.comparison == comp) & (t.day == day)]
            if not len(g):
                continue
            r = g.iloc[0]
            sd = r.sd_diff if comp.endswith("paired") else r.sd_b
            cv = (f"{100 * r.cv_pilot:.1f} % ({int(r.df_pilot)})" if pd.notna(r.cv_pilot) else
                  f"SD {sd:.3g} ({int(r.df_pilot)})" if pd.notna(r.df_pilot) else "")
            eff = f"{r.effect_percent:+.1f}" if pd.notna(r.effect_percent) else f"{r.effect:+.3g} (abs.)"
            ass = f"{r.assurance:.2f}" if pd.notna(r.assurance) else ""
            print(f"| {label} | {day} | {eff} | {r.sd_source} | {cv} | {show(r.n_per_group)} | {show(r.n_upper)} | "
                  f"{show(r.n_assurance)} | {ass} |")
    print()
    for line in log:
        print(line)
    print(f"{os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
