"""Pilot experiments: PILOT.csv, one row per measurement of one disk, and the spreads it gives.

Columns ``specimen, day, measure, slice, value``: `specimen` labels one disk (any text, unique to
the disk), `measure` and `slice` are those of `cgfem fit`'s DATA.csv (a slices.csv column with a
slice S/M/D/total, a release.csv or daily.csv column with `slice` empty). A disk may have any
number of measures and slices. The postgrowth measures (slices, release) are destructive, so a disk
has them on one day only; the daily bioreactor measures (e.g. ``pressure_drop_MPa``) may be read on
the same disk on many days. Blank lines and lines starting with ``#`` (e.g. a note on where the
data come from) are skipped. A file is a pilot file when its header has a ``specimen`` column
(:func:`is_pilot_file`); `cgfem fit` and `cgfem power --pilot` read it with :func:`load_pilot`,
which checks it against the config and raises one InputError line naming the file, line and
column for: a missing column, an empty specimen, a day that is not an integer or not simulated, an
unknown measure or slice, a value that is not a finite number, a disk with two values of one (day,
measure, slice), a disk with destructive measures on two days (or a daily measure after them),
fewer than 2 disks for a (day,
measure, slice), and a (day, measure, slice) whose disks all have the same value (no spread).

What it gives, per group g = (measure, slice, day) with n_g disks, mean m_g and SD s_g (ddof 1):

* the fit's targets (:meth:`Pilot.targets`): value m_g, sd s_g / sqrt(n_g), the standard error of
  the mean, so the fit's standard errors are those of the population parameters (the groups taken
  as independent; the measures of one disk are correlated in reality: docs/guide-pilot.md);
* the pooled coefficient of variation of every (measure, slice) (:meth:`Pilot.pooled`):
  CV_p^2 = sum_d (n_d - 1)(s_d / m_d)^2 / sum_d (n_d - 1) and df = sum_d (n_d - 1) over its days d.
  A day whose mean is not distinguishable from zero (|m_d| <= t_{0.975, n_d - 1} s_d / sqrt(n_d),
  e.g. the edge lift of ungrown disks) has no meaningful CV: it is left out of the pooling (listed
  in `zero_mean_days`, its SD kept for the power analysis of groups whose mean is zero);
* the SDs of within-disk differences (:meth:`Pilot.paired`): D - S of the same disks per slices
  measure, and day d - day 0 of the same disks per daily measure, each pooled over the days like a
  variance: s_p^2 = sum (n_d - 1) s_d^2 / sum (n_d - 1), df = sum (n_d - 1), in the measure's unit.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cgfem.errors import InputError
from cgfem.fit.data import Measurement, check_day, measure_table, measures, read_rows
from cgfem.post.measures import slice_names

__all__ = ["PILOT_COLUMNS", "Group", "Paired", "Pilot", "PilotRow", "Pooled", "is_pilot_file", "load_pilot",
           "outcome_name"]

PILOT_COLUMNS = ("specimen", "day", "measure", "slice", "value")
DESTRUCTIVE = ("slices", "release")


def outcome_name(table: str, measure: str, slice_: str = "") -> str:
    """The study outcome (study.csv / power.csv, without the day prefix) of a pilot measure:
    slices.<slice>.<measure>, release.<measure> or daily.<measure>."""
    return f"slices.{slice_}.{measure}" if table == "slices" else f"{table}.{measure}"


@dataclass(frozen=True)
class PilotRow:
    line: int
    specimen: str
    day: int
    measure: str
    slice: str           # "" for release and daily measures
    table: str           # slices | release | daily
    value: float


@dataclass
class Group:
    """The disks of one (measure, slice, day)."""
    table: str
    measure: str
    slice: str
    day: int
    lines: list
    specimens: list
    values: np.ndarray

    @property
    def n(self) -> int:
        return int(self.values.size)

    @property
    def mean(self) -> float:
        return float(np.mean(self.values))

    @property
    def sd(self) -> float:
        return float(np.std(self.values, ddof=1))

    @property
    def zero_mean(self) -> bool:
        """The mean is not distinguishable from zero (two-sided one-sample t-test at 5 %)."""
        from scipy import stats

        return abs(self.mean) <= float(stats.t.ppf(0.975, self.n - 1)) * self.sd / math.sqrt(self.n)


@dataclass
class Pooled:
    """The pooled CV of one (measure, slice) over its days."""
    table: str
    measure: str
    slice: str
    cv: float                 # CV_p (-); NaN when every day has a zero mean
    df: int                   # sum (n_d - 1) over the pooled days
    days: list                # the pooled days
    zero_mean_days: dict = field(default_factory=dict)    # day -> SD of a day with a zero mean

    @property
    def outcome(self) -> str:
        return outcome_name(self.table, self.measure, self.slice)


@dataclass
class Paired:
    """The pooled SD of within-disk differences: D - S (a slices measure) or day d - day 0 (a daily one)."""
    kind: str                 # drain_vs_supply | day_vs_day0
    table: str
    measure: str
    sd: float                 # in the measure's unit
    df: int
    days: list                # the days whose differences are pooled
    n_pairs: int

    @property
    def outcome(self) -> str:
        return outcome_name(self.table, self.measure, "D" if self.table == "slices" else "")


@dataclass
class Pilot:
    path: Path
    rows: list
    groups: dict              # (table, measure, slice, day) -> Group, in (measure, slice, day) order

    @property
    def specimens(self) -> list[str]:
        return list(dict.fromkeys(r.specimen for r in self.rows))

    def targets(self, select=None) -> list[Measurement]:
        """One fit target per (day, measure, slice): the specimen mean, sd = SD / sqrt(n); `select`
        (measure names) keeps those measures only. The line is the group's first row."""
        out = []
        for g in self.groups.values():
            if select and g.measure not in select:
                continue
            out.append(Measurement(g.lines[0], g.day, g.measure, g.slice, g.table, g.mean,
                                   g.sd / math.sqrt(g.n)))
        return out

    def pooled(self) -> dict[tuple[str, str, str], Pooled]:
        """CV_p and df of every (table, measure, slice) (module doc)."""
        acc: dict = {}
        for g in self.groups.values():
            acc.setdefault((g.table, g.measure, g.slice), []).append(g)
        out = {}
        for key, gs in acc.items():
            used = [g for g in gs if not g.zero_mean]
            df = sum(g.n - 1 for g in used)
            cv = (math.sqrt(sum((g.n - 1) * (g.sd / g.mean) ** 2 for g in used) / df) if df
                  else float("nan"))
            out[key] = Pooled(*key, cv, df, [g.day for g in used],
                              {g.day: g.sd for g in gs if g.zero_mean})
        return out

    def paired(self) -> dict[tuple[str, str], Paired]:
        """{(kind, outcome): Paired}: D - S of the same disks (per slices measure, pooled over the
        days) and day d - day 0 of the same disks (per daily measure, pooled over d > 0); only where
        some day has at least 2 disks with both values."""
        by = {(r.table, r.measure, r.slice, r.day, r.specimen): r.value for r in self.rows}
        diffs: dict = {}
        for (table, measure, sl, day, spec), v in by.items():
            if table == "slices" and sl == "D" and (table, measure, "S", day, spec) in by:
                diffs.setdefault(("drain_vs_supply", table, measure), {}).setdefault(day, []).append(
                    v - by[(table, measure, "S", day, spec)])
            if table == "daily" and day > 0 and (table, measure, "", 0, spec) in by:
                diffs.setdefault(("day_vs_day0", table, measure), {}).setdefault(day, []).append(
                    v - by[(table, measure, "", 0, spec)])
        out = {}
        for (kind, table, measure), per_day in sorted(diffs.items()):
            days = sorted(d for d, v in per_day.items() if len(v) >= 2)
            if not days:
                continue
            df = sum(len(per_day[d]) - 1 for d in days)
            ss = sum((len(per_day[d]) - 1) * float(np.var(per_day[d], ddof=1)) for d in days)
            p = Paired(kind, table, measure, math.sqrt(ss / df), df, days,
                       sum(len(per_day[d]) for d in days))
            out[(kind, p.outcome)] = p
        return out

    def summary(self, fitted=None) -> dict:
        """What fit.json records of the pilot: every group (n, mean, SD), the pooled CVs with their
        degrees of freedom and the paired SDs. `fitted`: the measures the fit used (None: all)."""
        def num(v):
            return float(v) if math.isfinite(v) else None

        return {
            "file": str(self.path), "specimens": len(self.specimens), "rows": len(self.rows),
            "targets": "specimen mean of every (day, measure, slice); sd = between-specimen SD / sqrt(n)",
            "groups": [{"measure": g.measure, "slice": g.slice, "day": g.day, "n": g.n, "mean": g.mean,
                        "sd": g.sd, "zero_mean": bool(g.zero_mean),
                        "fitted": fitted is None or g.measure in fitted} for g in self.groups.values()],
            "pooled_cv": [{"measure": p.measure, "slice": p.slice, "outcome": p.outcome, "cv_p": num(p.cv),
                           "df": p.df, "days": p.days,
                           "zero_mean_days": {str(d): s for d, s in p.zero_mean_days.items()}}
                          for p in self.pooled().values()],
            "paired_sd": [{"comparison": p.kind, "outcome": p.outcome, "sd": p.sd, "df": p.df, "days": p.days,
                           "n_pairs": p.n_pairs} for p in self.paired().values()],
        }


def is_pilot_file(path) -> bool:
    """True when the CSV file's header has a ``specimen`` column (False for anything unreadable:
    the data reader then names the problem)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            for cells in csv.reader(f):
                if any(c.strip() for c in cells) and not cells[0].lstrip().startswith("#"):
                    return "specimen" in [h.strip() for h in cells]
    except (OSError, UnicodeDecodeError, csv.Error):
        return False
    return False


def load_pilot(path, cfg) -> Pilot:
    """Read and check PILOT.csv against `cfg` (module doc); InputError naming file, line, column."""
    path = Path(path)
    cat = measures(cfg)
    names = slice_names(cfg.postgrowth.n_slices) + ["total"]
    n_days = cfg.protocol.growth.days
    rows: list[PilotRow] = []
    seen: dict = {}
    destructive_day: dict = {}
    for line, row in read_rows(path, PILOT_COLUMNS, "pilot"):
        where = f"{path}: line {line}"
        spec = row["specimen"]
        if not spec:
            raise InputError(f"{where}: specimen: expected a label of one disk, got an empty field")
        day = check_day(where, row["day"], n_days)
        measure, sl = row["measure"], row["slice"]
        table = measure_table(where, measure, sl, cat, names)
        try:
            value = float(row["value"])
        except ValueError:
            raise InputError(f"{where}: value: expected a number, got {row['value']!r}") from None
        if not math.isfinite(value):
            raise InputError(f"{where}: value: expected a finite number, got {row['value']!r}")
        key = (spec, table, measure, sl, day)
        if key in seen:
            what = f"{measure}{' ' + sl if sl else ''} on day {day}"
            raise InputError(f"{where}: specimen: expected one value of {what} per disk, got a second one "
                             f"for disk {spec!r} (also line {seen[key]})")
        seen[key] = line
        if table in DESTRUCTIVE:
            first = destructive_day.setdefault(spec, (day, line))
            if first[0] != day:
                raise InputError(f"{where}: day: expected the destructive (slices, release) measures of disk "
                                 f"{spec!r} on one day, got day {day} here and day {first[0]} on line {first[1]}")
        rows.append(PilotRow(line, spec, day, measure, sl, table, value))
    if not rows:
        raise InputError(f"{path}: no data rows")
    for r in rows:
        if r.table == "daily" and r.specimen in destructive_day and r.day > destructive_day[r.specimen][0]:
            d, ln = destructive_day[r.specimen]
            raise InputError(f"{path}: line {r.line}: day: expected no measure of disk {r.specimen!r} after its "
                             f"destructive measures on day {d} (line {ln}), got {r.measure} on day {r.day}")
    order = {n: i for i, n in enumerate(names)}
    acc: dict = {}
    for r in rows:
        acc.setdefault((r.table, r.measure, r.slice, r.day), []).append(r)
    groups = {}
    for key in sorted(acc, key=lambda k: (k[1], order.get(k[2], -1), k[3])):
        rs = acc[key]
        g = Group(*key, [r.line for r in rs], [r.specimen for r in rs], np.array([r.value for r in rs]))
        what = f"{g.measure}{' slice ' + g.slice if g.slice else ''} on day {g.day}"
        if g.n < 2:
            raise InputError(f"{path}: line {g.lines[0]}: specimen: expected at least 2 disks for each (day, "
                             f"measure, slice), got 1 for {what} (disk {g.specimens[0]!r})")
        if np.all(g.values == g.values[0]):
            raise InputError(f"{path}: line {g.lines[0]}: value: expected values that differ between the disks "
                             f"of {what} (their SD is the spread), got {g.values[0]:g} for all {g.n}")
        groups[key] = g
    return Pilot(path, rows, groups)
