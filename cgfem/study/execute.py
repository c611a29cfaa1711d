"""Run every case of a study on Dask; gather ``study.csv``.

A worker evaluates its case in memory (``cgfem.evaluate``) and writes the case folder
``DIR/cases/case_NNNN/``: ``config.resolved.yaml`` (before the run), ``tables/*.csv`` (the tables a
run folder would hold, 10 significant digits) and ``case.json`` (status, reason, contact_lost_day,
wall time) once it is finished, plus ``error.txt`` (a traceback) if the case hit a bug. That is all
by default: no checkpoints, VTU or run.json (their content for a study is the status and reason in
case.json). With ``keep_cases`` (``cgfem study --keep-cases``) each case is a full run folder as ``cgfem run``
writes it (checkpoints, run.json; ``cgfem postgrow`` works on it) plus ``case.json``. A folder
with ``case.json`` is a finished case and ``--resume`` skips it; a folder without one is run again
from scratch.

The worker returns the case's row of study.csv (status, reason, wall time and every outcome of
``cgfem.study.outcomes``, built from the tables in memory). The parent keeps the rows as cases
finish (those of cases finished in an earlier run are read once from their folders on
``--resume``) and rewrites study.csv atomically from them: at the end, on Ctrl-C, and while the
study runs at most every ``CSV_EVERY_S`` seconds (and never spending more than about 1/20 of the
time writing), so the cost per case does not grow with the number of cases.

Workers: a ``distributed.LocalCluster`` of ``workers`` processes with one thread each (every case
has ``solver.threads = 1``), or an existing cluster at ``scheduler``. Before the workers start,
the parent runs one tiny case of the same model so that numba's on-disk cache (beside the cgfem
modules) holds every compiled kernel: workers then only read the cache and never compile the same
kernel into the same file at the same time. With ``scheduler`` the warm-up is one task on one
worker of the cluster before the cases are submitted.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from cgfem.errors import InputError

__all__ = ["CASES", "STUDY_CSV", "STUDY_RESOLVED", "StudyRows", "StudyRun", "run_case", "run_study",
           "write_study_csv"]

STUDY_RESOLVED = "study.resolved.yaml"
STUDY_CSV = "study.csv"
CASES = "cases"
CASE_JSON = "case.json"
#: study.csv's columns between the varied values and the outcomes
FIXED_COLUMNS = ("status", "reason", "contact_lost_day", "wall_s")
CSV_EVERY_S = 30.0         # study.csv rewritten at most this often while cases run
THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


@dataclass
class StudyRun:
    out_dir: Path
    n_cases: int
    done: int
    no_steady_state: int
    failed: int
    skipped: int
    wall_s: float
    workers: int
    contact_lost: int = 0


# ----------------------------------------------------------------------------------------- a case
def run_case(case_dir: str, config_yaml: str, keep: bool = False) -> dict:
    """Run one case into `case_dir` (a worker task; see the module doc for what it writes). Never
    raises for a numerical or input problem: returns {status, reason, wall_s, outcomes} and writes
    case_dir/case.json ({status, reason, contact_lost_day, wall_s}, and the solver remedies the case
    needed, if any).

    One attempt at a case at a time: an attempt holds the lock file ``.case_NNNN.lock`` beside the
    folder while it runs. Dask cannot stop a running task, so after the study process is killed the
    cases that were running on a cluster's workers go on; a `--resume` that submits such a case
    again waits for that attempt and takes its result if it finished the same config."""
    from cgfem.io.lock import wait_lock

    case_dir = Path(case_dir)
    case_dir.parent.mkdir(parents=True, exist_ok=True)
    with wait_lock(case_dir.parent / f".{case_dir.name}.lock"):
        info = _finished(case_dir)
        if info is not None and _same_text(case_dir / "config.resolved.yaml", config_yaml):
            from cgfem.study.outcomes import case_outcomes

            return {**info, "outcomes": case_outcomes(case_dir)}
        return _run_case(case_dir, config_yaml, keep)


def _same_text(path: Path, text: str) -> bool:
    try:
        return path.read_text(encoding="utf-8") == text
    except OSError:
        return False


def _run_case(case_dir: Path, config_yaml: str, keep: bool) -> dict:
    t0 = time.perf_counter()
    if case_dir.exists():
        shutil.rmtree(case_dir)            # an unfinished earlier attempt: start again
    case_dir.mkdir(parents=True)
    (case_dir / "config.resolved.yaml").write_text(config_yaml, encoding="utf-8")
    status, reason, tables, lost_day, fixes = "done", "", None, None, {}
    try:
        from cgfem.config import load_config
        from cgfem.errors import CgfemError
        from cgfem.evaluation import evaluate, evaluate_run_folder

        cfg = load_config(case_dir / "config.resolved.yaml")
        try:
            if keep:
                r = evaluate_run_folder(cfg, case_dir)
            else:
                r = evaluate(cfg)
                r.write_tables(case_dir / "tables")
            status, reason, tables, lost_day = r.status, r.reason, r.tables, r.contact_lost_day
            fixes = r.info.get("remedies") or {}
        except CgfemError as exc:
            status, reason = "failed", " ".join(str(exc).split())
            tables = _keep_partial(exc, case_dir, keep)
    except Exception as exc:  # a bug in one case must not stop the study: keep its traceback
        status, reason = "failed", f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        (case_dir / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        tables = _keep_partial(exc, case_dir, keep)
    from cgfem.study.outcomes import outcomes_from_tables

    info = {"status": status, "reason": reason, "contact_lost_day": lost_day,
            "wall_s": round(time.perf_counter() - t0, 3)}
    tmp = case_dir / (CASE_JSON + ".tmp")
    # case.json also names the solver remedies the case needed (not a study.csv column)
    tmp.write_text(json.dumps({**info, "remedies": fixes} if any(fixes.values()) else info), encoding="utf-8")
    tmp.replace(case_dir / CASE_JSON)
    return {**info, "outcomes": outcomes_from_tables(tables) if tables else {}}


def _keep_partial(exc: BaseException, case_dir: Path, keep: bool):
    """The tables of the days a case finished before an error that is not a verdict stopped it
    (`cgfem.evaluation` attaches them to the error); written, unless the run folder holds them."""
    tables = getattr(exc, "partial_tables", None)
    if tables is not None and not keep:
        from cgfem.evaluation import Evaluation

        try:
            Evaluation("failed", "", tables).write_tables(case_dir / "tables")
        except OSError:
            pass
    return tables


def _finished(case_dir: Path) -> dict | None:
    try:
        return json.loads((case_dir / CASE_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def warm_up(base_cfg_data: dict) -> None:
    """One tiny evaluation of the study's model so numba's cache holds every kernel before workers
    start (in memory: nothing written but numba's cache)."""
    import copy

    from cgfem.config import load_config_dict
    from cgfem.errors import CgfemError
    from cgfem.evaluation import evaluate

    d = copy.deepcopy(base_cfg_data)
    d["name"] = "warmup"
    mesh = d.setdefault("mesh", {})
    mesh["n_thickness"] = d.get("postgrowth", {}).get("n_slices", 3)
    if "n_radial" in mesh:
        mesh["n_radial"] = 2
    d["protocol"]["growth"]["days"] = 1
    d["postgrowth"]["days"] = [0, 1]
    d["output"] = {"vtu": False, "figures": False}
    d["solver"]["threads"] = 1
    try:
        evaluate(load_config_dict(d))      # its verdict does not matter: a warm-up only compiles
    except CgfemError:
        pass


# ----------------------------------------------------------------------------------------- the table
class StudyRows:
    """The study.csv rows of the finished cases, kept compactly as they arrive: per case its fixed
    fields (case, varied values, status, reason, wall time) and its outcome values as one float
    array, with the tuple of outcome names shared by every case that has the same ones."""

    def __init__(self):
        self._names: dict[tuple, tuple] = {}      # one tuple object per distinct set of outcome names
        self._rows: dict[str, tuple] = {}         # case name -> (fixed, names, values)

    def add(self, case, info: dict, outcomes: dict) -> None:
        import numpy as np

        names = tuple(outcomes)
        names = self._names.setdefault(names, names)
        values = list(outcomes.values())
        if all(type(v) is float for v in values):
            values = np.array(values, dtype=float)
        else:                                     # a text value (a damaged table read back): as it is
            values = tuple(values)
        fixed = {"case": case.name, **case.values, "status": info["status"], "reason": info["reason"],
                 "contact_lost_day": info.get("contact_lost_day"), "wall_s": info["wall_s"]}
        self._rows[case.name] = (fixed, names, values)

    def __contains__(self, name) -> bool:
        return name in self._rows

    def __len__(self) -> int:
        return len(self._rows)

    def statuses(self) -> list[str]:
        return [fixed["status"] for fixed, _, _ in self._rows.values()]

    def frame(self, study):
        """The study.csv table: rows in case order; outcome columns by `order_outcome_columns` of
        their first appearance in case order (what one DataFrame of the row dicts gives)."""
        import numpy as np
        import pandas as pd

        from cgfem.study.outcomes import order_outcome_columns, split_outcome

        ordered = [self._rows[c.name] for c in study.cases if c.name in self._rows]
        fixed_cols = ["case", *study.columns, *FIXED_COLUMNS]
        seen, first = set(), {}
        for _, names, _ in ordered:
            if id(names) not in seen:
                seen.add(id(names))
                first.update((k, None) for k in names if k not in first)
        outcome = order_outcome_columns([k for k in first if split_outcome(k) and k not in fixed_cols])
        head = pd.DataFrame([fixed for fixed, _, _ in ordered], columns=fixed_cols)
        head["contact_lost_day"] = pd.array(head["contact_lost_day"].tolist(), dtype="Int64")  # empty unless lost
        if all(isinstance(v, np.ndarray) for _, _, v in ordered):
            where = {k: i for i, k in enumerate(outcome)}
            at: dict[int, tuple] = {}
            table = np.full((len(ordered), len(outcome)), np.nan)
            for i, (_, names, values) in enumerate(ordered):
                if id(names) not in at:
                    pos = np.array([where.get(k, -1) for k in names], dtype=np.int64)
                    at[id(names)] = (pos, pos >= 0)
                pos, ok = at[id(names)]
                table[i, pos[ok]] = values[ok]
            tail = pd.DataFrame(table, columns=outcome)
        else:
            tail = pd.DataFrame([dict(zip(names, values)) for _, names, values in ordered], columns=outcome)
        return pd.concat([head, tail], axis=1)


def _folder_rows(study, out_dir: Path, names=None) -> StudyRows:
    """The rows of the cases (of `names`, default all) finished in their folders: case.json and
    the outcomes of the tables' CSV files."""
    from cgfem.study.outcomes import case_outcomes

    rows = StudyRows()
    for case in study.cases:
        if names is not None and case.name not in names:
            continue
        case_dir = out_dir / CASES / case.name
        info = _finished(case_dir)
        if info is not None:
            rows.add(case, info, case_outcomes(case_dir))
    return rows


def write_study_csv(study, out_dir: Path, rows: StudyRows | None = None) -> Path:
    """DIR/study.csv, rows in case order (atomic rewrite): from `rows` or, without them, read from
    the finished case folders."""
    df = (rows if rows is not None else _folder_rows(study, out_dir)).frame(study)
    path = out_dir / STUDY_CSV
    tmp = path.with_name(path.name + ".tmp")
    df.to_csv(tmp, index=False, float_format="%.10g")
    tmp.replace(path)
    return path


# ----------------------------------------------------------------------------------------- the study
def prepare_study_dir(study, out_dir: Path, resume: bool) -> list:
    """Check the folder policy; returns the cases still to run. Writes nothing."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir} exists and is not a folder; choose another --out")
    from cgfem.io.lock import LOCK_NAME

    occupied = out_dir.is_dir() and any(p.name != LOCK_NAME for p in out_dir.iterdir())
    resolved = out_dir / STUDY_RESOLVED
    if resume:
        if not resolved.is_file():
            raise InputError(f"{out_dir}: nothing to resume (no {STUDY_RESOLVED}); run without --resume")
        if resolved.read_text(encoding="utf-8") != study.resolved_yaml():
            raise InputError(f"{out_dir}: cannot --resume: the study file or its base config changed since "
                             f"{STUDY_RESOLVED} was written; use another --out")
    elif occupied:
        raise InputError(f"{out_dir} exists; use --resume to continue that study or choose another --out "
                         f"(a study folder is never overwritten)")
    return [c for c in study.cases if _finished(out_dir / CASES / c.name) is None]


def run_study(study, out_dir: Path, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, log=None, warm: bool = True, keep_cases: bool = False) -> StudyRun:
    """Run the cases of `study` (see the module doc); Ctrl-C keeps every finished case.
    `keep_cases`: every case a full run folder (checkpoints, run.json) instead of its tables."""

    out_dir = Path(out_dir)
    todo = prepare_study_dir(study, out_dir, resume)
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    n_workers = workers or os.cpu_count() or 1
    out_dir.mkdir(parents=True, exist_ok=True)
    from cgfem.io.lock import FolderLock

    with FolderLock(out_dir, "study folder"):      # a second study process on it: one line, exit 2
        return _run_locked(study, out_dir, todo, n_workers, scheduler, log, warm, keep_cases)


def _run_locked(study, out_dir, todo, n_workers, scheduler, log, warm, keep_cases=False) -> StudyRun:
    (out_dir / STUDY_RESOLVED).write_text(study.resolved_yaml(), encoding="utf-8")
    (out_dir / CASES).mkdir(exist_ok=True)
    skipped = len(study.cases) - len(todo)
    pending = {c.name for c in todo}
    # the rows of cases finished in an earlier run are read once; the others arrive from the workers
    rows = _folder_rows(study, out_dir, {c.name for c in study.cases if c.name not in pending})
    t0 = time.perf_counter()
    if skipped:
        log(f"resume: {skipped} of {len(study.cases)} cases already finished")
    if todo:
        if warm and scheduler is None:
            t_w = time.perf_counter()
            warm_up(study.base_data)
            log(f"numba cache warmed by a tiny run in {time.perf_counter() - t_w:.1f} s")
        client, cluster, n_workers = _start(n_workers, scheduler)
        try:
            if scheduler is not None and warm:
                client.submit(warm_up, study.base_data, pure=False).result()
            _run_all(client, study, todo, out_dir, log, n_workers, rows, keep_cases)
        finally:
            write_study_csv(study, out_dir, rows)
            _stop(client, cluster)
    write_study_csv(study, out_dir, rows)
    counts = {"done": 0, "no_steady_state": 0, "contact_lost": 0, "failed": 0}
    for status in rows.statuses():
        counts[status] = counts.get(status, 0) + 1
    return StudyRun(out_dir, len(study.cases), counts["done"], counts["no_steady_state"], counts["failed"],
                    skipped, time.perf_counter() - t0, n_workers, counts["contact_lost"])


def _start(n_workers: int, scheduler: str | None):
    import logging

    import dask
    from distributed import Client, LocalCluster

    dask.config.set({"distributed.worker.daemon": False, "distributed.admin.tick.limit": "1h",
                     "logging.distributed": "error"})
    for name in ("distributed", "distributed.worker", "distributed.nanny", "distributed.scheduler"):
        logging.getLogger(name).setLevel(logging.ERROR)
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: expected a reachable Dask scheduler, got {exc}") from None
        return client, None, max(1, len(client.scheduler_info().get("workers", {})))
    import warnings

    env = {k: "1" for k in THREAD_ENV}
    with warnings.catch_warnings():
        # the scheduler's small HTTP server (health, metrics) takes another port when 8787 is busy
        # (another study on the same machine) and warns about it
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR, env=env,
                               worker_dashboard_address=None, memory_limit=0)
        client = Client(cluster)
    return client, cluster, n_workers


def progress_line(elapsed: float, name: str, info: dict, finished: int, n: int, counts: dict,
                  eta: float) -> str:
    """The line logged when a case finishes: its status (and the short form of its reason,
    `cgfem.evaluation.short_reason`), then the counts so far (done and failed always, the other
    verdicts once they occur)."""
    from cgfem.evaluation import short_reason

    note = "" if info["status"] == "done" else f" ({info['status']}: {short_reason(info['reason'])})"
    shown = [f"{counts.get('done', 0)} done"] + [f"{counts[k]} {k}" for k in counts
                                                if k not in ("done", "failed") and counts[k]]
    shown.append(f"{counts.get('failed', 0)} failed")
    return (f"[{elapsed:7.1f} s] {name} {info['status']} in {info['wall_s']:.1f} s{note} | "
            f"{finished}/{n}: {', '.join(shown)} | ETA {eta:.0f} s")


def _stop(client, cluster) -> None:
    import contextlib

    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)


def _run_all(client, study, todo, out_dir: Path, log, n_workers: int, rows: StudyRows,
             keep_cases: bool = False) -> None:
    from distributed import as_completed

    from cgfem.config import dump_config

    t0 = time.perf_counter()
    futures = {}
    for case in todo:
        fut = client.submit(run_case, str((out_dir / CASES / case.name).resolve()), dump_config(case.cfg),
                            keep_cases, key=f"cgfem-{study.spec.name}-{case.name}", pure=False)
        futures[fut] = case
    n = len(todo)
    finished = 0
    counts = {"done": 0, "no_steady_state": 0, "contact_lost": 0, "failed": 0}
    last_write, write_cost = time.perf_counter(), 0.0
    try:
        for fut in as_completed(futures):
            case = futures[fut]
            try:
                info = fut.result()
            except Exception as exc:  # the worker died (memory, killed): the case is a failed row
                from cgfem.study.outcomes import case_outcomes

                info = {"status": "failed", "reason": f"worker lost: {type(exc).__name__}: {exc}", "wall_s": 0.0}
                case_dir = out_dir / CASES / case.name
                case_dir.mkdir(parents=True, exist_ok=True)
                (case_dir / CASE_JSON).write_text(json.dumps(info), encoding="utf-8")
                info["outcomes"] = case_outcomes(case_dir)     # what the lost worker had written
            rows.add(case, info, info.get("outcomes", {}))
            finished += 1
            counts[info["status"]] = counts.get(info["status"], 0) + 1
            elapsed = time.perf_counter() - t0
            eta = elapsed / finished * (n - finished)
            log(progress_line(elapsed, case.name, info, finished, n, counts, eta))
            now = time.perf_counter()
            if finished < n and now - last_write >= max(CSV_EVERY_S, 20.0 * write_cost):
                write_study_csv(study, out_dir, rows)
                last_write = time.perf_counter()
                write_cost = last_write - now
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
