"""Tables and ParaView files of the postgrowth experiments (cc.csv, slices.csv, release.csv).

Rows of a day are replaced when the day is re-run, so `cgfem postgrow` can repeat any day.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cgfem.protocol.postgrowth import PostgrowthResult

CC_COLUMNS = ["day", "slice", "strain", "stress_zz_MPa", "H_A_MPa", "void_ratio",
              "permeability_m2_per_Pa_s", "slice_strain"]
SLICE_TAIL = ["k0_m2_per_Pa_s", "M", "gag_mg", "col_mg", "ww_mg", "gag_per_wwi", "col_per_wwi",
              "gag_per_wwf", "col_per_wwf", "phi_pg", "phi_col", "wwi_mg", "void_ratio_ref"]
RELEASE_COLUMNS = ["day", "height_mm", "diameter_mm", "edge_lift_um", "ww_mg", "wwi_mg", "phi_pg",
                   "phi_col", "cc_height_mm", "gag_mg", "col_mg", "wall_s"]


def ha_column(strain: float) -> str:
    """Column name of the secant modulus at one CC strain: 0.15 -> H_A_15_MPa."""
    return f"H_A_{strain * 100:g}_MPa"


_SLICE_ORDER = {"S": 0, "M": 1, "D": 2, "total": 10 ** 6}


def _slice_key(name) -> int:
    name = str(name)
    if name in _SLICE_ORDER:
        return _SLICE_ORDER[name]
    return int(name[1:]) if name[1:].isdigit() else 10 ** 5


def _replace_rows(path: Path, day: int, rows: list[dict], columns: list[str], sort_key):
    from cgfem.io.tables import read_csv_rows, write_csv

    old = [r for r in read_csv_rows(path) if int(r["day"]) != day]
    merged = sorted(old + rows, key=sort_key)
    write_csv(path, merged, columns)


def _slice_columns(rows: list[dict]) -> list[str]:
    ha = {k for r in rows for k in r if str(k).startswith("H_A_")}
    ha = sorted(ha, key=lambda k: float(k[4:-4]))
    return ["day", "slice", *ha, *SLICE_TAIL]


def _cc_order(r):
    return int(r["day"]), float(r["strain"]), _slice_key(r["slice"])


def _slice_order(r):
    return int(r["day"]), _slice_key(r["slice"])


def _release_order(r):
    return int(r["day"])


def write_day_tables(run_dir: Path, res: PostgrowthResult) -> None:
    from cgfem.io.tables import read_csv_rows

    tables = Path(run_dir) / "tables"
    _replace_rows(tables / "cc.csv", res.day, res.cc_rows, CC_COLUMNS, _cc_order)
    old = [r for r in read_csv_rows(tables / "slices.csv") if int(r["day"]) != res.day]
    _replace_rows(tables / "slices.csv", res.day, res.slice_rows,
                  _slice_columns(old + res.slice_rows), _slice_order)
    _replace_rows(tables / "release.csv", res.day, [res.release_row], RELEASE_COLUMNS,
                  _release_order)


def postgrowth_frames(results: list[PostgrowthResult], cc_strains) -> dict:
    """cc, slices and release of `results` as DataFrames at full precision: the rows, columns and
    order `write_day_tables` gives the CSV files (the last result of a day counts); with no result,
    empty tables with the columns of `cc_strains`."""
    import pandas as pd

    by_day = {res.day: res for res in results}.values()
    cc = sorted((r for res in by_day for r in res.cc_rows), key=_cc_order)
    slices = sorted((r for res in by_day for r in res.slice_rows), key=_slice_order)
    release = sorted((res.release_row for res in by_day), key=_release_order)
    columns = _slice_columns(slices or [{ha_column(e): None for e in cc_strains}])
    return {"cc": pd.DataFrame(cc, columns=CC_COLUMNS),
            "slices": pd.DataFrame(slices, columns=columns),
            "release": pd.DataFrame(release, columns=RELEASE_COLUMNS)}


def write_released_vtu(run_dir: Path, sp, res: PostgrowthResult) -> Path:
    """vtu/released_day_NNN.vtu (+ vtu/released.pvd): the free-swelling specimen."""
    import re

    from cgfem.io.vtu import write_pvd, write_vtu

    vtu = Path(run_dir) / "vtu"
    path = vtu / f"released_day_{res.day:03d}.vtu"
    u, _ = sp.model.split(res.x_released)
    write_vtu(path, sp.mesh.p, sp.model.vtu_cells(), {"displacement_mm": u}, res.element)
    entries = []
    for f in sorted(vtu.glob("released_day_[0-9][0-9][0-9].vtu")):
        entries.append((float(re.findall(r"\d+", f.stem)[-1]), f.name))
    write_pvd(vtu / "released.pvd", entries)
    return path
