"""Make configs/pilot_shear_example.csv: a SYNTHETIC pilot experiment (computed by cgfem, not measured).

What it simulates: 8 calf explants of the shipped shear-trigger tissue (configs/paper_shear.yaml on
the axisymmetric path at the paper's 12 x 26 resolution, as configs/study_power_shear.yaml runs
it), 4 tested on day 0 and 4 grown for 12 days in the bioreactor and tested on day 12. Each disk is
one draw of the shipped study's 12 specimen distributions (composition, PG and COL constants,
permeability, the four growth rates; configs/study_power_shear.yaml, `vary`), so the growth rates
of the population are the paper's Table 1 shear rates (unstimulated 2.68 / 0.43, stimulated
3.35 / 0.59 %/day for PG / COL) with the study's between-disk CVs (25 % PG, 30 % COL). Every disk
gets, from its own cgfem run: GAG/WWI and COL/WWI of the slices S, M, D and of the whole disk, the
confined-compression modulus H_A at 30 % strain of the whole disk, the released height, diameter
and edge lift, and (the day-12 disks, in the bioreactor) the pressure drop on days 0, 6 and 12.
Assay noise is added to every value: a normal error with the shipped study's measurement SDs
(its `power.measurement_sd`, then `cgfem.study.power.DEFAULT_MEASUREMENT_SD`; percentages of the
disk's own value). Seed: SEED below (numpy.random.default_rng); the disks' draws come from the
study machinery with the same seed.

Usage (from the repository root, about a minute): python configs/make_pilot_example.py
[--out configs/pilot_shear_example.csv] [--seed 2019] [--disks 4]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SEED = 2019
DISKS_PER_DAY = 4
DAYS = (0, 12)
SLICE_MEASURES = ("gag_per_wwi", "col_per_wwi")
DISK_MEASURES = ("H_A_30_MPa",)                       # the whole disk's CC test (slice total)
RELEASE_MEASURES = ("height_mm", "diameter_mm", "edge_lift_um")
DAILY_MEASURES = ("pressure_drop_MPa",)
DAILY_DAYS = (0, 6, 12)


def disk_configs(seed: int, n: int):
    """2n disk configs: the shipped shear study's specimen draws (its base, set and vary), seed `seed`."""
    import yaml

    from cgfem.study.spec import load_study_dict

    data = yaml.safe_load((ROOT / "configs" / "study_power_shear.yaml").read_text(encoding="utf-8"))
    data.update(samples=n * len(DAYS), seed=seed, name="pilot_shear_example")
    study = load_study_dict(data, ROOT / "configs", ROOT / "configs" / "study_power_shear.yaml")
    return study, [c.cfg for c in study.cases]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "configs" / "pilot_shear_example.csv")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--disks", type=int, default=DISKS_PER_DAY, help="disks per day")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    import numpy as np

    import cgfem
    from cgfem.config import load_config_dict
    from cgfem.evaluation import table_value
    from cgfem.study.power import measurement_sd

    study, cfgs = disk_configs(a.seed, a.disks)
    user = dict(study.spec.power.measurement_sd)
    rng = np.random.default_rng(a.seed)
    rows = []
    for k, cfg in enumerate(cfgs):
        day = DAYS[k // a.disks]
        d = cfg.model_dump()
        d["postgrowth"]["days"] = [day]
        d["protocol"]["growth"]["days"] = max(day, 0)
        r = cgfem.evaluate(load_config_dict(d))
        if r.status != "done":
            raise SystemExit(f"disk {k}: {r.status}: {r.reason}")
        spec = f"syn-d{day}-{k % a.disks + 1}"

        def add(table, measure, sl, dd, outcome):
            v = table_value(r, table, dd, measure, sl)
            noise = measurement_sd(outcome, v, user)
            rows.append((spec, dd, measure, sl, v + noise * rng.standard_normal()))

        for m in SLICE_MEASURES:
            for sl in ("S", "M", "D", "total"):
                add("slices", m, sl, day, f"slices.{sl}.{m}")
        for m in DISK_MEASURES:
            add("slices", m, "total", day, f"slices.total.{m}")
        for m in RELEASE_MEASURES:
            add("release", m, "", day, f"release.{m}")
        if day > 0:
            for m in DAILY_MEASURES:
                for dd in DAILY_DAYS:
                    add("daily", m, "", dd, f"daily.{m}")
        print(f"{spec}: {r.wall_s:.1f} s", flush=True)
    rates = ", ".join(f"{k.split('per_day.')[1]} {e.mean:g} (cv {e.cv:g})" for e in study.spec.vary
                      if (k := e.key).startswith("protocol.growth.rates"))
    with open(a.out, "w", newline="", encoding="utf-8") as f:
        f.write("# SYNTHETIC pilot experiment: computed by cgfem, NOT measured. Made by configs/make_pilot_example.py\n"
                f"# (seed {a.seed}; {a.disks} disks on each of days {', '.join(map(str, DAYS))}): each disk one draw of the "
                "12 specimen distributions of\n"
                "# configs/study_power_shear.yaml on configs/paper_shear.yaml (axisymmetric, 12 x 26), growth rates "
                "(%/day, mean and cv)\n"
                f"# {rates};\n"
                "# assay noise: that study's power.measurement_sd (then cgfem's defaults), normal, of each disk's value.\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["specimen", "day", "measure", "slice", "value"])
        for spec, dd, m, sl, v in rows:
            w.writerow([spec, dd, m, sl, f"{v:.6g}"])
    print(f"wrote {a.out} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
