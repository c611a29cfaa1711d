"""What the figures read from a run folder: its tables, its resolved config, the day-0 references and
the released-specimen VTU files. Missing input is None (or empty); a table that exists but cannot be
read raises InputError.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

from cgfem.config.keys import get
from cgfem.errors import InputError

__all__ = ["TABLES", "day0_reference", "read_run_config", "read_table", "released_vtus"]

log = logging.getLogger("cgfem.figures")

TABLES = ("daily", "profiles", "cc", "slices", "release")
_RELEASED = re.compile(r"^released_day_(\d+)\.vtu$")


def read_table(run_dir: Path | str, name: str):
    """``RUN_DIR/tables/<name>.csv`` as a DataFrame; None if missing or without rows."""
    import pandas as pd

    path = Path(run_dir) / "tables" / f"{name}.csv"
    if not path.is_file():
        return None
    try:
        df = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: corrupt table ({str(exc).splitlines()[0]})") from None
    return df if len(df) else None


def read_run_config(run_dir: Path | str) -> dict | None:
    """``RUN_DIR/config.resolved.yaml`` as a plain dict (pyyaml), or None if it is missing or unreadable."""
    import yaml

    path = Path(run_dir) / "config.resolved.yaml"
    if not path.is_file():
        return None
    try:
        data = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        log.warning("%s: unreadable (%s); figures drawn without config", path, exc)
        return None
    return data if isinstance(data, dict) else None


def day0_reference(cfg: dict | None) -> dict:
    """Day-0 values from a resolved config dict: height_mm, diameter_mm, edge_lift_um (0), k0_m2_per_Pa_s,
    and the mass ratios gag_per_ww, col_per_ww = phi rho_true / (sum over constituents of phi rho_true).
    Keys whose config entries are missing are left out."""
    ref: dict = {}
    for key in ("height_mm", "diameter_mm"):
        val = get(cfg, f"specimen.{key}", None)
        if val is not None:
            ref[key] = float(val)
    if ref:
        ref["edge_lift_um"] = 0.0
    k0 = get(cfg, "material.permeability.k0_m2_per_Pa_s", None)
    if k0 is not None:
        ref["k0_m2_per_Pa_s"] = float(k0)
    comp = get(cfg, "specimen.composition", None)
    try:
        dens = {n: float(c["volume_fraction"]) * float(c["true_density_mg_per_mm3"]) for n, c in comp.items()}
        wet = sum(dens.values())
        ref["gag_per_ww"] = dens["gag"] / wet
        ref["col_per_ww"] = dens["col"] / wet
    except (AttributeError, KeyError, TypeError, ValueError, ZeroDivisionError):
        pass
    return ref


def released_vtus(run_dir: Path) -> dict[int, Path]:
    folder = run_dir / "vtu"
    if not folder.is_dir():
        return {}
    found = {}
    for path in folder.iterdir():
        m = _RELEASED.match(path.name)
        if m:
            found[int(m.group(1))] = path
    return dict(sorted(found.items()))
