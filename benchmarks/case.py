"""Wall time of one study case, before and after, in one run: the shipped shear case by default.

    .venv/bin/python benchmarks/case.py --before DIR [--study configs/study_power_shear.yaml]
                                        [--case 0] [--repeats 5]

Each code version runs in its own subprocess of the same interpreter, one thread (NUMBA, OMP, MKL),
the same study file and case: "before" with its working directory and PYTHONPATH at `--before` (a
git worktree of the old code), "after" at this repository. A subprocess evaluates the case once
(warm-up: numba cache, PARDISO), then `--repeats` times, and reports the median: in memory with
`cgfem.evaluate` where the version has it, else (older code) `run_experiment` into a temporary run
folder, which is what that version's study worker ran (the shipped studies set output.vtu and
output.figures false). Prints the load
average before and after (timings on a machine with load >= 1.5 are not quiet measurements: the
ratio of the two medians from the same run is the comparable number) and a few answers of both
versions (day-12 pressure drop, day-12 total GAG/WWI, day-12 edge lift) to show they agree.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
THREADS = {k: "1" for k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                            "OPENBLAS_NUM_THREADS")}


def _answers(tables: dict) -> dict:
    out = {}
    d = tables.get("daily")
    if d is not None and len(d):
        out["pressure_drop_MPa"] = float(d["pressure_drop_MPa"].iloc[-1])
    s = tables.get("slices")
    if s is not None and len(s):
        last = s[(s["day"] == s["day"].max()) & (s["slice"] == "total")]
        out["gag_per_wwi"] = float(last["gag_per_wwi"].iloc[0])
    r = tables.get("release")
    if r is not None and len(r):
        out["edge_lift_um"] = float(r["edge_lift_um"].iloc[-1])
    return out


def worker(study_path: str, case: int, repeats: int) -> dict:
    """Runs inside the subprocess: the `cgfem` on sys.path is the version measured."""
    import cgfem
    from cgfem.study.spec import load_study

    cfg = load_study(study_path).cases[case].cfg
    if hasattr(cgfem, "evaluate"):
        how = "cgfem.evaluate (in memory)"

        def once():
            r = cgfem.evaluate(cfg)
            return r.status, r.tables
    else:
        import tempfile

        import pandas as pd

        from cgfem.io.rundir import prepare_run_dir
        from cgfem.protocol.runner import run_experiment

        how = "run_experiment (a run folder, as that version's study worker ran a case)"
        tmp = Path(tempfile.mkdtemp(prefix="cgfem_case_"))

        def once():
            run_dir = prepare_run_dir(tmp / "run", "case", overwrite=True)
            info = run_experiment(cfg, run_dir, quiet=True)
            tables = {n: pd.read_csv(run_dir / "tables" / f"{n}.csv")
                      for n in ("daily", "slices", "release")
                      if (run_dir / "tables" / f"{n}.csv").exists()}
            return info.get("status", "done"), tables

    once()                                     # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        status, tables = once()
        times.append(time.perf_counter() - t0)
    return {"cgfem": str(Path(cgfem.__file__).parent), "how": how, "status": status,
            "times_s": times, "median_s": statistics.median(times), "answers": _answers(tables)}


def run_version(where: Path, study: Path, case: int, repeats: int) -> dict:
    env = {**os.environ, **THREADS, "PYTHONPATH": str(where)}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--study", str(study),
           "--case", str(case), "--repeats", str(repeats)]
    out = subprocess.run(cmd, cwd=where, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{where}: the case failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, default=None,
                    help="a checkout of the code before, e.g. `git worktree add ../before <rev>`")
    ap.add_argument("--study", type=Path, default=Path("configs/study_power_shear.yaml"))
    ap.add_argument("--case", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if not args.worker and args.before is None:
        ap.error("--before DIR is required (a checkout of the code before)")
    if args.worker:
        print(json.dumps(worker(str(args.study), args.case, args.repeats)))
        return
    load0 = os.getloadavg()
    print(f"load average before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")
    if load0[0] >= 1.5:
        print("warning: load >= 1.5, the timings are not those of a quiet machine (the ratio is)")
    res = {}
    for name, where in (("before", args.before.resolve()), ("after", ROOT)):
        res[name] = r = run_version(where, args.study, args.case, args.repeats)
        print(f"{name:6s} {r['cgfem']}: {r['how']}, {r['status']}, median {r['median_s']:.3f} s "
              f"of {len(r['times_s'])} ({', '.join(f'{t:.3f}' for t in r['times_s'])})")
    load1 = os.getloadavg()
    print(f"load average after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    b, a = res["before"]["median_s"], res["after"]["median_s"]
    print(f"per case: before {b:.3f} s, after {a:.3f} s, ratio {b / a:.2f}x")
    for key in res["after"]["answers"]:
        x, y = res["before"]["answers"].get(key), res["after"]["answers"][key]
        print(f"  {key}: before {x!r}, after {y!r}")


if __name__ == "__main__":
    main()
