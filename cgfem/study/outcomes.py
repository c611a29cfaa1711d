"""The outcome table of a study: one row per case, one column per measured quantity and day.

Column names: ``day<d>.daily.<column>`` (every column of ``tables/daily.csv`` but the day, the
Newton count and the wall time; the growth-rate columns, empty on the last day, only where given), ``day<d>.slices.<S|M|D|total>.<column>`` (every column of
``tables/slices.csv``) and ``day<d>.release.<column>`` (every column of ``tables/release.csv``
but the wall time). Units are those of the run tables (in the column names).

Two sources give the same row: `outcomes_from_tables` from an evaluation's tables in memory (what a
study worker returns) and `case_outcomes` from a case folder's CSV files (a case finished in an
earlier run of the study, on --resume). The first keeps full precision, the second the files' 10
significant digits; study.csv is written with 10 significant digits, so it is the same from both.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

__all__ = ["GROUP_ORDER", "case_outcomes", "order_outcome_columns", "outcomes_from_tables", "split_outcome"]

DAILY_SKIP = {"day", "newton_iterations", "wall_s"}
SLICES_SKIP = {"day", "slice"}
RELEASE_SKIP = {"day", "wall_s"}
GROUP_ORDER = {"daily": 0, "slices": 1, "release": 2}
SLICE_ORDER = {"S": 0, "M": 1, "D": 2, "total": 99}


def _rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _num(text: str):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return text
    return v if math.isfinite(v) or text.strip().lower() in ("nan", "inf", "-inf") else text


def case_outcomes(run_dir: Path) -> dict[str, float]:
    """Every outcome of one case folder (what its tables hold; partial for a case that stopped)."""
    tables = Path(run_dir) / "tables"
    out: dict[str, float] = {}
    for r in _rows(tables / "daily.csv"):
        d = int(float(r["day"]))
        for k, v in r.items():
            if k not in DAILY_SKIP and v != "":
                out[f"day{d}.daily.{k}"] = _num(v)
    for r in _rows(tables / "slices.csv"):
        d = int(float(r["day"]))
        for k, v in r.items():
            if k not in SLICES_SKIP and v != "":
                out[f"day{d}.slices.{r['slice']}.{k}"] = _num(v)
    for r in _rows(tables / "release.csv"):
        d = int(float(r["day"]))
        for k, v in r.items():
            if k not in RELEASE_SKIP and v != "":
                out[f"day{d}.release.{k}"] = _num(v)
    return out


def _value(v):
    """A table value as the CSV round trip gives it: numbers as float (NaN for a missing one)."""
    if isinstance(v, bool) or v is None:
        return v
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and v != v)


def outcomes_from_tables(tables: dict) -> dict[str, float]:
    """Every outcome of one case from its tables in memory (`cgfem.evaluate`'s `r.tables`): the
    same columns in the same order as `case_outcomes` of the case folder (a missing slices or
    release value is left out, as an empty CSV field is)."""
    out: dict[str, float] = {}
    for r in _records(tables.get("daily")):
        d = int(r["day"])
        for k, v in r.items():
            if k not in DAILY_SKIP and not _missing(v):
                out[f"day{d}.daily.{k}"] = _value(v)
    for r in _records(tables.get("slices")):
        d = int(r["day"])
        for k, v in r.items():
            if k not in SLICES_SKIP and not _missing(v):
                out[f"day{d}.slices.{r['slice']}.{k}"] = _value(v)
    for r in _records(tables.get("release")):
        d = int(r["day"])
        for k, v in r.items():
            if k not in RELEASE_SKIP and not _missing(v):
                out[f"day{d}.release.{k}"] = _value(v)
    return out


def _records(df) -> list[dict]:
    return [] if df is None or len(df) == 0 else df.to_dict("records")


def split_outcome(column: str) -> tuple[int, str] | None:
    """'day12.slices.D.gag_per_wwi' -> (12, 'slices.D.gag_per_wwi'); None for other columns."""
    head, _, rest = column.partition(".")
    if not head.startswith("day") or not head[3:].isdigit() or not rest:
        return None
    return int(head[3:]), rest


def order_outcome_columns(columns: list[str]) -> list[str]:
    """Day, then daily / slices (S, M, D, total) / release, then first-seen order."""
    first = {c: i for i, c in enumerate(dict.fromkeys(columns))}

    def key(c):
        day, rest = split_outcome(c)
        parts = rest.split(".")
        slice_rank = SLICE_ORDER.get(parts[1], 50) if parts[0] == "slices" and len(parts) > 2 else 0
        return day, GROUP_ORDER.get(parts[0], 9), slice_rank, first[c]

    return sorted(first, key=key)
