"""`cgfem.evaluate(cfg)`: the whole protocol of a config in memory, no file written.

(`cgfem.evaluate` is `cgfem.evaluation.evaluate`, imported on first use.)

    r = cgfem.evaluate(cfg)
    r.status      # "done" | "no_steady_state" | "contact_lost" | "failed": study.csv's status words
    r.reason      # "" when done, else the one-line reason study.csv gives
    r.contact_lost_day  # the day whose supply-platen stress turned tensile (None unless contact_lost)
    r.tables      # {"daily", "profiles", "cc", "slices", "release"}: pandas DataFrames
    r.info        # what run.json holds: status, days_completed, wall split, Newton and step stats
    r.wall_s

It runs what `cgfem run` runs (precompression, the growth days, the postgrowth experiments of
`postgrowth.days` on the day states kept in memory) through the same driver,
`cgfem.protocol.runner.run_protocol`, without the run folder. Every table has the columns of its CSV
file in the same order and the rows the file would hold, at full precision (the CSV files keep 10
significant digits); a table without rows (e.g. no postgrowth days) is empty with those columns. A
numerical failure (no steady state, no convergence, out of memory) or the contact verdict (the
supply-platen solid stress tensile on a day, `protocol.contact_check`) does not escape: it becomes
`status`/`reason`, and the tables hold the days that finished (for contact_lost, up to and including
the day contact was lost), as the run folder of a stopped run does. Bad input (`InputError`, `ConfigError`) and programming errors are raised.

`table_value` / `table_values` / `table_series` read single values out of `r.tables` by
(table, day, measure, slice), the way measured data name them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from cgfem.errors import InputError, NumericalError

__all__ = ["STATUSES", "TABLES", "Evaluation", "evaluate", "evaluate_run_folder", "short_reason",
           "table_series", "table_value", "table_values", "verdict"]

TABLES = ("daily", "profiles", "cc", "slices", "release")
STATUSES = ("done", "no_steady_state", "contact_lost", "failed")


@dataclass
class Evaluation:
    status: str                    # one of STATUSES
    reason: str                    # "" when done
    tables: dict                   # name -> pandas DataFrame (TABLES)
    info: dict = field(default_factory=dict)
    wall_s: float = 0.0
    error: Exception | None = None  # the NumericalError behind a status other than done

    @property
    def contact_lost_day(self) -> int | None:
        """The permeation day on which the supply-platen stress turned tensile (status contact_lost)."""
        return contact_lost_day(self.error)

    @property
    def days_completed(self) -> list[int]:
        """The growth days whose permeation finished (rows of the daily table)."""
        return [int(d) for d in self.tables["daily"]["day"]]

    def write_tables(self, folder) -> list[Path]:
        """folder/<table>.csv of every table with rows, as a run folder's tables/ holds them (10
        significant digits, each file written atomically; `folder` is created, also when no table
        has rows). Returns the paths written."""
        from cgfem.io.atomic import atomic_path

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        for name in TABLES:
            df = self.tables[name]
            if len(df) == 0:
                continue                  # a run folder has no file for a table without rows
            path = folder / f"{name}.csv"
            with atomic_path(path) as tmp:
                df.to_csv(tmp, index=False, float_format="%.10g")
            written.append(path)
        return written


def verdict(exc: BaseException) -> tuple[str, str]:
    """(status, reason) of a run stopped by `exc`: `contact_lost` for the contact verdict
    (`cgfem.errors.ContactLostError`), `no_steady_state` when the reason says so, `failed`
    otherwise; the reason is the error's text on one line."""
    from cgfem.errors import ContactLostError

    reason = " ".join(str(exc).split())
    if isinstance(exc, ContactLostError):
        return "contact_lost", reason
    return ("no_steady_state" if "no steady state" in reason else "failed"), reason


def contact_lost_day(exc: BaseException | None) -> int | None:
    """The day of a contact verdict (None for any other outcome)."""
    from cgfem.errors import ContactLostError

    return int(exc.day) if isinstance(exc, ContactLostError) and exc.day is not None else None


def short_reason(reason: str, limit: int = 160) -> str:
    """A complete short form of a one-line reason, for progress lines: its leading labels (`day
    <d>: `, `permeation: `, ...: a clause of at most three words before ': '), then the first
    clause of the message up to the next ':' or ';', with parenthesised asides left out. E.g.
    "day 0: permeation: no steady state exists at 0.5 um/s", "day 4: contact lost: the solid
    stress at the supply platen is +0.0031 MPa". Longer than `limit` characters: cut at the
    last whole word before it, marked with "...". """
    text = " ".join(str(reason).split())
    depth, kept = 0, []
    for ch in text:                                  # leave out (...) asides, nested ones too
        if ch == "(":
            depth += 1
        elif ch == ")" and depth:
            depth -= 1
        elif depth == 0:
            kept.append(ch)
    text = " ".join("".join(kept).split()).replace(" :", ":").replace(" ;", ";").replace(" ,", ",")
    labels = []
    while True:
        head, sep, rest = text.partition(": ")
        if not sep or len(head.split()) > 3 or not rest:
            break
        if not labels or labels[-1] != head:         # "release: release ..." -> one label
            labels.append(head)
        text = rest
    clause = text
    for stop in (":", ";"):
        clause = clause.split(stop, 1)[0]
    out = ": ".join(labels + [clause.strip()]) if clause.strip() else ": ".join(labels)
    if len(out) > limit:
        out = out[:limit].rsplit(" ", 1)[0] + " ..."
    return out


def evaluate(cfg, postgrowth: bool = True, quiet: bool = True) -> Evaluation:
    """The protocol of the validated config `cfg` in memory (see the module doc). `postgrowth`:
    False skips the postgrowth experiments; `quiet`: False prints the progress lines of `cgfem run`
    on stderr."""
    from cgfem.protocol.runner import Sink

    return _evaluate(cfg, Sink(), quiet, postgrowth)


def evaluate_run_folder(cfg, run_dir, resume: bool = False, quiet: bool = True,
                        postgrowth: bool = True) -> Evaluation:
    """`evaluate` that also writes the run folder of `cgfem run` into `run_dir` (prepared by the
    caller: `cgfem.io.rundir.prepare_run_dir`): tables after every day, VTU, checkpoints,
    run.json, figures. With `resume`, the daily and profiles tables hold the earlier days as read
    back from the folder's CSV files, and the postgrowth tables the days this call ran."""
    from cgfem.protocol.runner import RunFolder

    return _evaluate(cfg, RunFolder(run_dir, resume), quiet, postgrowth)


def _evaluate(cfg, sink, quiet: bool, postgrowth: bool) -> Evaluation:
    from cgfem.protocol.runner import _finish, run_protocol

    t0 = time.perf_counter()
    try:
        out = run_protocol(cfg, sink, quiet=quiet, postgrowth=postgrowth)
    except NumericalError as exc:  # before the first day: prestretch or precompression
        status, reason = verdict(exc)
        ctx = sink.ctx
        info = (_finish(ctx, cfg, t0, "numerical_failure", exc, None) if ctx is not None
                else {"status": "numerical_failure", "failure": str(exc), "days_completed": []})
        return Evaluation(status, reason, run_tables(cfg, ctx), info, time.perf_counter() - t0, exc)
    except Exception as exc:
        # not a verdict: raised; the rows of the days that finished go with it (`partial_tables`)
        # so a caller that records failures (a study case) keeps what a run folder would hold
        try:
            exc.partial_tables = run_tables(cfg, sink.ctx)
        except Exception:  # noqa: BLE001 - the original error matters, not this one
            pass
        raise
    status, reason = ("done", "") if out.failure is None else verdict(out.failure)
    return Evaluation(status, reason, run_tables(cfg, out.ctx), out.info, time.perf_counter() - t0,
                      out.failure)


def run_tables(cfg, ctx) -> dict:
    """The five tables of a run's rows (`ctx` None: before the specimen existed, all empty)."""
    import pandas as pd

    from cgfem.protocol.postgrowth_tables import postgrowth_frames
    from cgfem.protocol.runner import DAILY_COLUMNS, PROFILE_COLUMNS

    daily, profiles, post = (ctx.daily, ctx.profiles, ctx.postgrowth) if ctx is not None else ([], [], [])
    return {"daily": pd.DataFrame(daily, columns=DAILY_COLUMNS),
            "profiles": pd.DataFrame(profiles, columns=PROFILE_COLUMNS),
            **postgrowth_frames(post, cfg.postgrowth.cc_strains)}


# ----------------------------------------------------------------------------------- reading values
VALUE_TABLES = ("daily", "slices", "release")   # one row per day (and slice, for slices)


def _tables_of(r) -> dict:
    return r.tables if isinstance(r, Evaluation) else r


def _check_table(tables, table, measure):
    if table not in VALUE_TABLES:
        raise InputError(f"no table {table!r} for single values (expected one of {', '.join(VALUE_TABLES)})")
    df = tables[table]
    if measure in ("day", "slice") or measure not in df.columns:
        raise InputError(f"{table} has no measure {measure!r}")
    return df


def table_values(r, points) -> list[float]:
    """The values of `points`, a list of (table, day, measure, slice) with table daily, release
    (slice "" or None) or slices (slice S/M/D... or total), from an Evaluation or its tables dict,
    at full precision. InputError names the first point the tables do not hold (no such table,
    measure, day or slice: e.g. a day after a failure, or a day without postgrowth)."""
    tables = _tables_of(r)
    index: dict = {}
    out = []
    for table, day, measure, slice_ in points:
        df = _check_table(tables, table, measure)
        if table not in index:
            index[table] = {(int(row["day"]), str(row["slice"]) if table == "slices" else ""): row
                            for row in df.to_dict("records")}
        key = (int(day), str(slice_ or "") if table == "slices" else "")
        row = index[table].get(key)
        if row is None:
            where = f", slice {key[1]!r}" if table == "slices" else ""
            raise InputError(f"no {table} value of {measure} on day {int(day)}{where}: the tables hold "
                             f"days {sorted({k[0] for k in index[table]})}")
        out.append(float(row[measure]))
    return out


def table_value(r, table: str, day: int, measure: str, slice: str = "") -> float:  # noqa: A002
    """One value of `table_values`."""
    return table_values(r, [(table, day, measure, slice)])[0]


def table_series(r, table: str, measure: str, slice: str = ""):  # noqa: A002
    """(days, values) of one measure (of one slice of the slices table) over every day the table
    holds, in day order, at full precision."""
    import numpy as np

    df = _check_table(_tables_of(r), table, measure)
    if table == "slices":
        df = df[df["slice"].astype(str) == str(slice or "")]
    df = df.sort_values("day", kind="stable")
    return np.asarray(df["day"], dtype=int), np.asarray(df[measure], dtype=float)
