"""Measured data of `cgfem fit`: DATA.csv (day, measure, slice, value, sd) checked against the config.

`measure` is an output column: of ``tables/slices.csv`` when `slice` names a slice (S/M/D or
total), of ``tables/release.csv`` or ``tables/daily.csv`` when `slice` is empty. Every problem is an
InputError naming the file, line and column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from cgfem.errors import InputError
from cgfem.post.measures import slice_names
from cgfem.protocol.postgrowth_tables import RELEASE_COLUMNS, SLICE_TAIL, ha_column

__all__ = ["DAILY_MEASURES", "DATA_COLUMNS", "Measurement", "load_data", "measures"]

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


def load_data(path: Path, cfg) -> list[Measurement]:
    """Read and check DATA.csv against `cfg`; InputError (one line naming file, line, column)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such data file")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            header = [h.strip() for h in (reader.fieldnames or [])]
            rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: not a readable CSV file ({exc})") from None
    missing = [c for c in DATA_COLUMNS if c not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected columns "
                         f"{', '.join(DATA_COLUMNS)}")
    cat = measures(cfg)
    names = slice_names(cfg.postgrowth.n_slices) + ["total"]
    n_days = cfg.protocol.growth.days
    out = []
    for i, raw in enumerate(rows):
        line = i + 2
        row = {(k or "").strip(): (v or "").strip() for k, v in raw.items() if k is not None}
        where = f"{path}: line {line}"
        if not any(row.get(c) for c in DATA_COLUMNS):
            continue                                                # blank line
        try:
            day = int(row["day"])
        except ValueError:
            raise InputError(f"{where}: day: expected an integer day, got {row['day']!r}") from None
        if not 0 <= day <= n_days:
            raise InputError(f"{where}: day: expected a simulated day in 0..protocol.growth.days = "
                             f"{n_days}, got {day}")
        measure, sl = row["measure"], row["slice"]
        if sl:
            if measure not in cat["slices"]:
                raise InputError(f"{where}: measure: expected a slices.csv column with a slice "
                                 f"({', '.join(cat['slices'])}), got {measure!r}")
            if sl not in names:
                raise InputError(f"{where}: slice: expected one of {', '.join(names)} for {measure}, "
                                 f"got {sl!r}")
            table = "slices"
        elif measure in cat["release"]:
            table = "release"
        elif measure in cat["daily"]:
            table = "daily"
        elif measure in cat["slices"]:
            raise InputError(f"{where}: slice: expected one of {', '.join(names)} for {measure}, "
                             f"got an empty slice")
        else:
            known = ", ".join(cat["slices"] + cat["release"] + cat["daily"])
            raise InputError(f"{where}: measure: expected one of {known}, got {measure!r}")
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
