"""Faults and engines of `cgfem study`, with real processes (no mock of Dask).

One 8-case study of small axisymmetric disks (a grid of velocity x alpha1) is run
* with `--workers 2` (a distributed.LocalCluster): the reference table;
* with `--scheduler` against a `dask scheduler` and two `dask worker` processes: the same table;
* with `--scheduler` while one of those workers is killed (SIGKILL) in the middle of a case: Dask
  reschedules the case, which reruns from scratch in a clean folder; the same table;
* with `--workers 2` killed (SIGKILL of the `cgfem study` process) mid-study: its Dask workers die with
  it, the folder lock does not outlive it, `--resume` runs the unfinished cases; the same table;
* run_case twice on one case at the same time (as after a kill of the study process on a cluster,
  whose running tasks go on): the second attempt waits for the first, reruns from scratch if it was
  killed, takes its result if it finished;
* with `--scheduler` against configs/cluster/start_cluster.py (the Slurm recipe of docs/guide-study.md) run
  with dask-jobqueue's local job cluster: the same table, and closing the script ends its jobs.
"The same table" is study.csv equal in every column but `wall_s`. Every subprocess has a timeout and
every server is killed (its whole process group) at the end of the module, also on a failure.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 300            # one study, server start or shutdown: generous, a test fails instead of hanging
N_CASES = 8
TINY = {"mesh.kind": "axisymmetric", "mesh.n_radial": 6, "mesh.n_thickness": 12, "protocol.growth.days": 2,
        "postgrowth.days": [2], "output.vtu": False, "output.figures": False}
VARY = [{"key": "protocol.permeation.velocity_um_per_s", "values": [0.25, 0.35]},
        {"key": "material.pg.alpha1_MPa", "values": [0.04, 0.05, 0.06, 0.07]}]
# the worktree's cgfem in every process (the installed one is the same in a fresh clone); one thread each
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
       "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
CASE_FILES = ["case.json", "config.resolved.yaml", "tables"]
# distributed leaves sockets of its clients to the garbage collector (ResourceWarning), not a test problem
pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")


# ----------------------------------------------------------------------------------------- helpers
class Processes:
    """Subprocesses started in their own process group, output to files; `close` kills every group."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.procs: list[subprocess.Popen] = []

    def start(self, name: str, args: list[str]) -> subprocess.Popen:
        out = open(self.folder / f"{name}.out", "w")            # noqa: SIM115 (closed with the process)
        err = open(self.folder / f"{name}.err", "w")            # noqa: SIM115
        proc = subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        proc.files = (out, err)
        proc.name = name
        self.procs.append(proc)
        return proc

    def log(self, proc, which="err") -> str:
        return (self.folder / f"{proc.name}.{which}").read_text()[-4000:]

    def close(self) -> None:
        for proc in self.procs:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(proc.pid, sig)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(10)
            for f in proc.files:
                f.close()


def _cgfem(procs: Processes, name: str, *args: str) -> subprocess.CompletedProcess:
    proc = procs.start(name, [sys.executable, "-m", "cgfem_cli.main", *args])
    try:
        rc = proc.wait(TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{name}: no end in {TIMEOUT_S} s\n{procs.log(proc)}")
    return subprocess.CompletedProcess(proc.args, rc, procs.log(proc, "out"), procs.log(proc))


def _study_file(folder: Path, name: str) -> Path:
    """The study (its name makes the Dask task keys, so every test has its own)."""
    data = {"name": name, "base": str(ROOT / "configs" / "smoke.yaml"), "set": TINY, "design": "grid", "vary": VARY}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _same_table(out: Path, reference: pd.DataFrame) -> None:
    table = pd.read_csv(out / "study.csv")
    assert list(table.columns) == list(reference.columns)
    keep = [c for c in table.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(table[keep], reference[keep], check_exact=True)
    cases = sorted((out / "cases").glob("case_*"))
    assert len(cases) == N_CASES
    for case in cases:                              # every case folder is a clean finished one
        assert sorted(p.name for p in case.iterdir()) == CASE_FILES, case
    # beside them only their lock files (run_case holds one while it runs a case)
    assert {p.name for p in (out / "cases").iterdir()} - {c.name for c in cases} <= \
        {f".{c.name}.lock" for c in cases}


def _until(condition, what: str, timeout: float = TIMEOUT_S, every: float = 0.02):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        value = condition()
        if value:
            return value
        time.sleep(every)
    pytest.fail(f"no {what} within {timeout} s")


def _running(out: Path) -> list[Path]:
    """Case folders a worker has started (run_case makes the folder first) and not finished."""
    cases = out / "cases"
    return [d for d in sorted(cases.glob("case_*")) if not (d / "case.json").exists()] if cases.is_dir() else []


def _finished(out: Path) -> list[Path]:
    return sorted((out / "cases").glob("case_*/case.json")) if (out / "cases").is_dir() else []


def _alive(pids) -> list[int]:
    alive = []
    for pid in pids:
        with contextlib.suppress(psutil.NoSuchProcess):
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                alive.append(pid)
    return alive


def _client(address: str):
    from distributed import Client

    return Client(address, timeout="60s")


# ----------------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def procs(tmp_path_factory):
    p = Processes(tmp_path_factory.mktemp("faults"))
    yield p
    p.close()


@pytest.fixture(scope="module")
def reference(procs) -> pd.DataFrame:
    """The uninterrupted study on a LocalCluster of 2 workers (`--workers 2`)."""
    out = procs.folder / "reference"
    res = _cgfem(procs, "reference", "study", str(_study_file(procs.folder, "faults_ref")), "--out", str(out),
                 "--workers", "2")
    assert res.returncode == 0, res.stderr
    table = pd.read_csv(out / "study.csv")
    assert len(table) == N_CASES and set(table["status"]) == {"done"}
    return table


@pytest.fixture(scope="module")
def servers(procs):
    """A `dask scheduler` on a free port (127.0.0.1) and two `dask worker` processes, one thread each;
    yields (address, a client of it). Killed with the module's processes."""
    sched_file = procs.folder / "scheduler.json"
    procs.start("scheduler", [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                              "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)])
    for i in range(2):
        procs.start(f"worker{i}", [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                   str(sched_file), "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                                   "--memory-limit", "0", "--host", "127.0.0.1", "--name", f"w{i}",
                                   "--death-timeout", "60"])
    import json

    address = _until(lambda: sched_file.is_file() and json.loads(sched_file.read_text() or "{}").get("address"),
                     "scheduler file", 60, 0.2)
    client = _client(address)
    client.wait_for_workers(2, timeout=TIMEOUT_S)
    yield address, client
    client.close()


# ----------------------------------------------------------------------------------------- tests
def test_a_scheduler_and_two_workers_give_the_local_table(procs, reference, servers):
    address, client = servers
    out = procs.folder / "scheduler"
    res = _cgfem(procs, "scheduler_study", "study", str(_study_file(procs.folder, "faults_sched")),
                 "--out", str(out), "--scheduler", address)
    assert res.returncode == 0, res.stderr
    _same_table(out, reference)


def test_a_worker_killed_mid_case_reschedules_the_case(procs, reference, servers):
    """SIGKILL of the worker process that runs a case: the scheduler gives the case to a worker again
    (the killed worker's nanny starts a new one), run_case cleans the half-written folder (a marker
    dropped into it is gone) and the case reruns; no case is reported lost and the table is the
    uninterrupted one."""
    address, client = servers
    client.wait_for_workers(2, timeout=TIMEOUT_S)
    name = "faults_kill"
    out = procs.folder / "killed_worker"
    study = procs.start("killed_worker_study", [sys.executable, "-m", "cgfem_cli.main", "study",
                                                str(_study_file(procs.folder, name)), "--out", str(out),
                                                "--scheduler", address])
    landed = None                       # (case, worker address) of a kill in the middle of a case
    for _ in range(3):                  # a case may finish between the look and the kill: take another
        case, worker, pid = _until(lambda: _holder(client, name, out), "running case", TIMEOUT_S)
        marker = case / "half_written.marker"
        marker.write_text("written before the worker was killed\n")
        os.kill(pid, signal.SIGKILL)
        # the kill landed if the case is rerun (the marker removed); it missed if the case finished
        outcome = _until(lambda: ("rerun" if not marker.exists() else
                                  "finished" if (case / "case.json").exists() else None), "rerun or finish")
        if outcome == "rerun":
            landed = case.name, worker
            break
        marker.unlink()
    assert landed, "no kill landed in a running case"
    try:
        rc = study.wait(TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"the study did not finish\n{procs.log(study)}")
    log = procs.log(study)
    assert rc == 0, log
    assert "worker lost" not in log and f"{N_CASES} done, 0 failed" in log, log
    _same_table(out, reference)
    # what Dask did: the scheduler released the task when it removed the dead worker and gave it to a
    # worker again, where it ran to the end
    story = client.story(f"cgfem-{name}-{landed[0]}", on_error="ignore")
    moves = [(s[2], s[3], s[5].rsplit("-", 1)[0]) for s in story if s[0] == "scheduler"]
    lost = moves.index(("processing", "released", "handle-worker-cleanup"))
    assert moves[lost + 1] == ("released", "waiting", "handle-worker-cleanup"), moves   # (then queued or not)
    assert ("processing", "memory") in [m[:2] for m in moves[lost:]]
    ran = {s[0] for s in story if s[0] != "scheduler" and "executing" in s[2:4]}
    assert ran and landed[1] not in ran, story
    client.wait_for_workers(2, timeout=TIMEOUT_S)     # the nanny restarted the killed worker


def _holder(client, name, out):
    """(case folder, address and pid of the worker process running it), or None."""
    running = _running(out)
    if not running:
        return None
    key = f"cgfem-{name}-{running[0].name}"
    for worker, keys in client.processing().items():
        if key in keys:
            return running[0], worker, client.run(os.getpid, workers=[worker])[worker]
    return None


def test_a_killed_study_resumes_to_the_same_table(procs, reference):
    """SIGKILL of `cgfem study --workers 2` once a case has finished and others run: its LocalCluster
    workers end with it (no orphan), the lock it held does not block `--resume`, which skips the
    finished cases and reruns the others from scratch."""
    path = _study_file(procs.folder, "faults_resume")
    out = procs.folder / "killed_study"
    study = procs.start("killed_study", [sys.executable, "-m", "cgfem_cli.main", "study", str(path),
                                         "--out", str(out), "--workers", "2"])
    _until(lambda: _finished(out) and _running(out) or study.poll() is not None, "finished and running cases")
    assert study.poll() is None, procs.log(study)
    descendants = [p.pid for p in psutil.Process(study.pid).children(recursive=True)]
    assert len(descendants) >= 2                    # the two worker processes (and their helpers)
    os.kill(study.pid, signal.SIGKILL)
    study.wait(TIMEOUT_S)
    _until(lambda: not _alive(descendants), "end of the killed study's workers (orphans)", 60, 0.1)
    n_finished = len(_finished(out))
    assert n_finished < N_CASES
    res = _cgfem(procs, "resumed_study", "study", str(path), "--out", str(out), "--workers", "2", "--resume")
    assert res.returncode == 0, res.stderr
    assert f"resume: {n_finished} of {N_CASES} cases already finished" in res.stderr
    _same_table(out, reference)


def test_the_shipped_cluster_script_with_a_local_job_cluster(procs, reference):
    """configs/cluster/start_cluster.py with dask_jobqueue.local.LocalCluster (workers started from the job
    script, as SLURMCluster submits it) on a free port with this environment: `cgfem study
    --scheduler` on it gives the local table; SIGTERM closes the cluster and ends every job; with
    --wait the script closes the cluster by itself."""
    import socket

    def script(name, *args):
        with socket.socket() as s:              # a free port (the script binds it a moment later)
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        proc = procs.start(name, [sys.executable, str(ROOT / "configs" / "cluster" / "start_cluster.py"), "--cluster",
                                  "dask_jobqueue.local.LocalCluster", "--port", str(port), "--interface", "lo",
                                  "--venv", sys.prefix, *args])
        stdout = procs.folder / f"{name}.out"
        _until(lambda: stdout.read_text().strip() or proc.poll() is not None, "scheduler address", 120, 0.1)
        assert proc.poll() is None, procs.log(proc)
        assert stdout.read_text().split()[0] == f"tcp://127.0.0.1:{port}"
        return proc, f"tcp://127.0.0.1:{port}"

    cluster, address = script("start_cluster", "--jobs", "2", "--wait", str(2 * TIMEOUT_S))
    # the job script: the worker command with its environment, this venv's python
    assert (f"env OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_NUM_THREADS=1 {sys.prefix}/bin/python -m "
            f"distributed.cli.dask_worker {address}") in procs.log(cluster)
    out = procs.folder / "jobqueue"
    res = _cgfem(procs, "jobqueue_study", "study", str(_study_file(procs.folder, "faults_jobs")), "--out", str(out),
                 "--scheduler", address)
    assert res.returncode == 0, res.stderr
    _same_table(out, reference)
    jobs = [p.pid for p in psutil.Process(cluster.pid).children(recursive=True)]
    assert len(jobs) >= 2
    os.kill(cluster.pid, signal.SIGTERM)
    assert cluster.wait(TIMEOUT_S) == 0, procs.log(cluster)
    _until(lambda: not _alive(jobs), "end of the jobs", 60, 0.1)
    # --wait: the cluster is closed after that many seconds
    short, _ = script("start_cluster_wait", "--jobs", "0", "--wait", "1")
    assert short.wait(120) == 0, procs.log(short)


def test_a_second_attempt_at_a_case_waits_for_the_first(procs):
    """run_case holds the case's lock file while it runs. A second attempt (here in a thread of this
    process) waits while another process holds it: it touches nothing; when the holder is killed it
    reruns the case from scratch (the half-written folder cleaned); when the holder finished the case
    with the same config it returns that result and leaves the folder as it is."""
    import json
    import threading

    from cgfem.config import dump_config
    from cgfem.study.execute import run_case
    from cgfem.study.spec import load_study

    case = load_study(_study_file(procs.folder, "faults_lock")).cases[0]
    config = dump_config(case.cfg)
    case_dir = procs.folder / "lock" / "cases" / case.name
    case_dir.mkdir(parents=True)
    lock = case_dir.parent / f".{case.name}.lock"
    holder = ("import sys, time\nfrom cgfem.io.lock import wait_lock\nwith wait_lock(sys.argv[1]):\n"
              "    print('locked', flush=True)\n    time.sleep(600)\n")

    def attempt(result):
        thread = threading.Thread(target=lambda: result.update(run_case(str(case_dir), config)), daemon=True)
        thread.start()
        return thread

    def hold(name):
        proc = procs.start(name, [sys.executable, "-c", holder, str(lock)])
        _until(lambda: "locked" in (procs.folder / f"{name}.out").read_text() or proc.poll() is not None,
               "lock holder", 60, 0.05)
        assert proc.poll() is None, procs.log(proc)
        return proc

    # 1. the first attempt is killed mid-case: the second waits, then starts from scratch
    first = hold("holder1")
    (case_dir / "half_written.marker").write_text("the first attempt's\n")
    second: dict = {}
    thread = attempt(second)
    time.sleep(1.5)
    assert thread.is_alive() and (case_dir / "half_written.marker").exists()      # waiting, nothing touched
    first.kill()
    thread.join(TIMEOUT_S)
    assert not thread.is_alive() and second["status"] == "done"
    assert sorted(p.name for p in case_dir.iterdir()) == CASE_FILES
    # 2. the first attempt finishes the case (same config) while the second waits: its result is taken
    first = hold("holder2")
    (case_dir / "case.json").write_text(json.dumps({**{k: second[k] for k in ("status", "reason")}, "wall_s": 123.0}))
    finished = {p: p.stat().st_mtime_ns for p in case_dir.rglob("*")}
    third: dict = {}
    thread = attempt(third)
    time.sleep(1.5)
    assert thread.is_alive()
    first.kill()
    thread.join(TIMEOUT_S)
    assert not thread.is_alive()
    assert third["wall_s"] == 123.0 and third["status"] == "done"
    # the outcomes read back from the tables (study.csv's 10 significant digits)
    assert third["outcomes"] == {k: float(f"{v:.10g}") for k, v in second["outcomes"].items()}
    assert {p: p.stat().st_mtime_ns for p in case_dir.rglob("*")} == finished
