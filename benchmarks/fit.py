"""`cgfem fit` speed and recovery on the axisymmetric path: the four Table 1 rates from shear-trigger
slice data.

Synthetic data: one cgfem run of configs/paper_shear.yaml (Table 1 shear rates: unstimulated
2.68 / 0.43, stimulated 3.35 / 0.59 %/day) on the axisymmetric path, the S, M, D slices' GAG/WWI and
COL/WWI on days 6 and 12 (12 values), Gaussian noise of a known SD (--noise, relative to each
value) from --seed. The fit starts from the rates x --start-factor and estimates the four rates
(stimulated and unstimulated are both identifiable: S and M are unstimulated, D has the stimulated
drain rows). Prints the estimates with standard errors, whether each is within two standard errors
of the truth, the number of model runs and the wall time of the fit (after one warm-up run: numba
cache loaded, imports done).

Usage: python benchmarks/fit.py [--n-radial 2] [--seeds 1 2 3] [--noise 0.005] [--start-factor 1.15]
On the axisymmetric path every radially confined quantity is 1D (independent of the radial
element count), so slice composition does not depend on mesh.n_radial; --n-radial 26 (the paper's)
gives the same numbers at a higher cost per run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RATES = ("protocol.growth.rates_percent_per_day.unstimulated.pg",
         "protocol.growth.rates_percent_per_day.unstimulated.col",
         "protocol.growth.rates_percent_per_day.stimulated.pg",
         "protocol.growth.rates_percent_per_day.stimulated.col")


def synthetic(cfg, seed: int, noise: float):
    from cgfem.config.keys import get
    from cgfem.fit import Measurement, Model

    proto = [Measurement(0, d, m, s, "slices", 0.0, 1.0) for d in (6, 12) for m in
             ("gag_per_wwi", "col_per_wwi") for s in ("S", "M", "D")]
    truth = Model(cfg, proto, list(RATES))(np.array([float(get(cfg, k)) for k in RATES]))
    rng = np.random.default_rng(seed)
    sd = noise * np.abs(truth)
    return [Measurement(i + 2, m.day, m.measure, m.slice, m.table, float(v + s * rng.standard_normal()),
                        float(s)) for i, (m, v, s) in enumerate(zip(proto, truth, sd))]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-radial", type=int, default=2)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--noise", type=float, default=0.005)
    ap.add_argument("--start-factor", type=float, default=1.15)
    ap.add_argument("--out", type=Path, default=None, help="write fit outputs of the first seed here")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from cgfem.config import load_config
    from cgfem.config.keys import get
    from cgfem.fit import fit, write_outputs
    from cgfem.protocol.runner import run_experiment

    sets = ["mesh.kind=axisymmetric", f"mesh.n_radial={a.n_radial}", "postgrowth.days=[6, 12]",
            "solver.threads=1"]
    cfg = load_config(ROOT / "configs" / "paper_shear.yaml", sets)
    with tempfile.TemporaryDirectory() as tmp:                       # warm-up
        run_experiment(cfg.model_copy(update={"output": cfg.output.model_copy(
            update={"vtu": False, "figures": False})}), tmp, quiet=True)
    true = np.array([float(get(cfg, k)) for k in RATES])
    start = [f"{k}={v * a.start_factor:.6g}" for k, v in zip(RATES, true)]
    cfg0 = load_config(ROOT / "configs" / "paper_shear.yaml", sets + start)
    print("| seed | key | true | start | fitted | standard error | within 2 SE |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    times, cpu = [], []
    for n, seed in enumerate(a.seeds):
        data = synthetic(cfg, seed, a.noise)
        t0, c0 = time.perf_counter(), time.process_time()
        res = fit(cfg0, data, list(RATES))
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        for k, t, s0, est, se in zip(RATES, true, cfg0 and [float(get(cfg0, k)) for k in RATES],
                                     res.estimate, res.standard_error):
            print(f"| {seed} | {k.split('per_day.')[1]} | {t:.4g} | {s0:.4g} | {est:.4f} | {se:.4f} | "
                  f"{'yes' if abs(est - t) <= 2 * se else 'NO'} |")
        print(f"<!-- seed {seed}: {res.evaluations} model runs, fit {times[-1]:.1f} s wall, "
              f"{cpu[-1]:.1f} s CPU, reduced chi2 "
              f"{res.reduced_chi2:.3g}, condition {res.condition_number:.3g}, notes: {res.notes} -->")
        if n == 0 and a.out is not None:
            a.out.mkdir(parents=True, exist_ok=True)
            write_outputs(a.out, cfg0, res)
    import os

    print(f"\nfit wall time per seed: {', '.join(f'{t:.1f}' for t in times)} s; CPU time (one thread): "
          f"{', '.join(f'{t:.1f}' for t in cpu)} s; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores "
          f"(n_radial = {a.n_radial}, 12 layers, 12 days, postgrowth days 6 and 12)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
