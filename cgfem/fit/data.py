"""Measured data of `cgfem fit`: DATA.csv (day, measure, slice, value, sd) checked against the config.

`measure` is an output column: of ``tables/slices.csv`` when `slice` names a slice (S/M/D or
total), of ``tables/release.csv`` or ``tables/daily.csv`` when `slice` is empty. Blank lines and
lines starting with ``#`` are skipped. Every problem is an InputError naming the file, line (as
counted in the file) and column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from cgfem.errors import InputError
from cgfem.post.measures import slice_names
from cgfem.protocol.postgrowth_tables import RELEASE_COLUMNS, SLICE_TAIL, ha_column

__all__ = ["DAILY_MEASURES", "DATA_COLUMNS", "Measurement", "check_day", "load_data", "measure_table", "measures",
           "read_rows"]

DATA_COLUMNS = ("day", "measure", "slice", "value", "sd")
DAILY_MEASURES = ("pressure_drop_MPa", "supply_stress_zz_MPa", "max_tresca_MPa", "stimulated_fraction",
                  "max_compressive_strain")


@dataclass
class Measurement:
    line: int
    day: int
    measure: str
    slice: str           # "" for release and daily measures
    table: str           # slices | release | daily
    value: float
    sd: float


def measures(cfg) -> dict[str, tuple[str, ...]]:
    """Measures by table: slices (need a slice), release and daily (slice empty)."""
    slices = tuple(ha_column(e) for e in cfg.postgrowth.cc_strains) + tuple(SLICE_TAIL)
    release = tuple(c for c in RELEASE_COLUMNS if c not in ("day", "wall_s"))
    return {"slices": slices, "release": release, "daily": DAILY_MEASURES}


def measure_table(where: str, measure: str, sl: str, cat: dict, names: list[str]) -> str:
    """The table (slices | release | daily) of a data row's measure and slice; InputError naming
    the column otherwise. `cat` is :func:`measures` of the config, `names` its slice names."""
    if sl:
        if measure not in cat["slices"]:
            raise InputError(f"{where}: measure: expected a slices.csv column with a slice "
                             f"({', '.join(cat['slices'])}), got {measure!r}")
        if sl not in names:
            raise InputError(f"{where}: slice: expected one of {', '.join(names)} for {measure}, "
                             f"got {sl!r}")
        return "slices"
    if measure in cat["release"]:
        return "release"
    if measure in cat["daily"]:
        return "daily"
    if measure in cat["slices"]:
        raise InputError(f"{where}: slice: expected one of {', '.join(names)} for {measure}, "
                         f"got an empty slice")
    known = ", ".join(cat["slices"] + cat["release"] + cat["daily"])
    raise InputError(f"{where}: measure: expected one of {known}, got {measure!r}")


def read_rows(path: Path, columns, what: str) -> list[tuple[int, dict]]:
    """(line, row) of a CSV file with the `columns` (stripped fields); blank lines and lines starting
    with ``#`` (comments, also before the header) are left out, lines are counted as in the file.
    InputError naming the file for a missing file, an unreadable file or a missing column."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such {what} file")
    header, out = None, []
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            for cells in reader:
                if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
                    continue
                if header is None:
                    header = [h.strip() for h in cells]
                    missing = [c for c in columns if c not in header]
                    if missing:
                        raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected columns "
                                         f"{', '.join(columns)}")
                    continue
                row = {h: (cells[i].strip() if i < len(cells) else "") for i, h in enumerate(header)}
                if any(row.get(c) for c in columns):
                    out.append((reader.line_num, row))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: not a readable CSV file ({exc})") from None
    if header is None:
        raise InputError(f"{path}: missing column(s) {', '.join(columns)}; expected columns "
                         f"{', '.join(columns)}")
    return out


def check_day(where: str, text: str, n_days: int) -> int:
    """A data row's day: an integer in 0..n_days (the simulated days); InputError otherwise."""
    try:
        day = int(text)
    except ValueError:
        raise InputError(f"{where}: day: expected an integer day, got {text!r}") from None
    if not 0 <= day <= n_days:
        raise InputError(f"{where}: day: expected a simulated day in 0..protocol.growth.days = "
                         f"{n_days}, got {day}")
    return day


def load_data(path: Path, cfg) -> list[Measurement]:
    """Read and check DATA.csv against `cfg`; InputError (one line naming file, line, column)."""
    path = Path(path)
    rows = read_rows(path, DATA_COLUMNS, "data")
    cat = measures(cfg)
    names = slice_names(cfg.postgrowth.n_slices) + ["total"]
    n_days = cfg.protocol.growth.days
    out = []
    for line, row in rows:
        where = f"{path}: line {line}"
        day = check_day(where, row["day"], n_days)
        measure, sl = row["measure"], row["slice"]
        table = measure_table(where, measure, sl, cat, names)
        vals = {}
        for key in ("value", "sd"):
            try:
                vals[key] = float(row[key])
            except ValueError:
                raise InputError(f"{where}: {key}: expected a number, got {row[key]!r}") from None
            if not math.isfinite(vals[key]):
                raise InputError(f"{where}: {key}: expected a finite number, got {row[key]!r}")
        if vals["sd"] <= 0:
            raise InputError(f"{where}: sd: expected a number > 0, got {row['sd']}")
        out.append(Measurement(line, day, measure, sl, table, vals["value"], vals["sd"]))
    if not out:
        raise InputError(f"{path}: no data rows")
    return out
