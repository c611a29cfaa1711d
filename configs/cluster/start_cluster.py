"""A Dask cluster for ``cgfem study --scheduler``: the scheduler in this process, workers as batch jobs.

On the login node of a Slurm cluster (``pip install -e '.[cluster]'`` installs dask-jobqueue)::

    python configs/cluster/start_cluster.py --venv /path/to/cgfem/.venv --jobs 40 &
    cgfem study configs/study_power_shear.yaml --out /shared/results/study_power_shear \\
        --scheduler tcp://<login-node>:8786
    kill %1                               # stops the cluster: the worker jobs are cancelled

Every job is one worker process with one thread (``cores=1, processes=1``): a case at a time, one
core, as ``cgfem study --workers N`` runs locally. The worker command of each job script is
``env OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_NUM_THREADS=1 [--env ...] <venv>/bin/python -m
distributed.cli.dask_worker <scheduler> ...``: the environment is set on the command itself, not in a
shell prologue, so the same script also runs under ``dask_jobqueue.local.LocalCluster`` (which starts
the job's command directly, without a shell: it is how tests/test_study_faults.py runs this file on
one machine with the job-script machinery of ``SLURMCluster``).

The scheduler address is printed on the first line of stdout. The cluster stays up for ``--wait``
seconds (default: until Ctrl-C or SIGTERM, e.g. ``kill %1`` for a background job; reading Enter from
the terminal would stop a background job) and is then closed, which cancels its jobs.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from pathlib import Path

THREADS = ("OMP_NUM_THREADS=1", "MKL_NUM_THREADS=1", "NUMBA_NUM_THREADS=1")


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--cluster", default="dask_jobqueue.SLURMCluster", metavar="MODULE.CLASS",
                   help="the dask-jobqueue cluster class (PBSCluster, SGECluster, ... or "
                        "dask_jobqueue.local.LocalCluster: jobs as local processes)")
    p.add_argument("--port", type=int, default=8786, help="the scheduler's port (0: any free port)")
    p.add_argument("--interface", default=None,
                   help="network interface of the scheduler and the workers, e.g. ib0 [dask's choice]")
    p.add_argument("--venv", type=Path, default=Path(sys.prefix),
                   help="the environment with cgfem installed; workers run its bin/python "
                        "[the environment running this script]")
    p.add_argument("--jobs", type=int, default=40, help="worker jobs (one worker, one core each)")
    p.add_argument("--memory", default="4GB", help="memory per job")
    p.add_argument("--walltime", default="04:00:00", help="time limit per job (ignored by LocalCluster)")
    p.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                   help="another variable of the worker command (repeatable), e.g. "
                        "'NUMBA_CACHE_DIR=/tmp/numba-$SLURM_JOB_ID' for nodes without the shared cgfem folder")
    p.add_argument("--wait", type=float, default=None, metavar="SECONDS",
                   help="close the cluster after this many seconds [until Ctrl-C or SIGTERM]")
    args = p.parse_args(argv)
    for item in args.env:
        if "=" not in item or not item.partition("=")[0]:
            p.error(f"--env {item}: expected KEY=VALUE")
    if not (args.venv / "bin" / "python").exists():
        p.error(f"--venv {args.venv}: expected an environment with bin/python")
    return args


def cluster_class(dotted: str):
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    args = parse_args(argv)
    python = " ".join(["env", *THREADS, *args.env, str(args.venv / "bin" / "python")])
    signal.signal(signal.SIGTERM, _interrupt)
    cluster = cluster_class(args.cluster)(cores=1, processes=1, memory=args.memory, walltime=args.walltime,
                                          python=python, interface=args.interface,
                                          scheduler_options={"port": args.port})
    try:
        cluster.scale(jobs=args.jobs)     # or cluster.adapt(minimum_jobs=0, maximum_jobs=args.jobs)
        print(cluster.scheduler_address, flush=True)
        print(cluster.job_script(), file=sys.stderr, flush=True)
        if args.wait is not None:
            time.sleep(args.wait)
        else:
            while True:
                time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):   # a second Ctrl-C must not cut the jobs' cancelling
            signal.signal(sig, signal.SIG_IGN)
        cluster.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
