"""The paper's Figs. 7-12, drawn from a run folder's CSV tables (and, for Figs. 11-12, the released VTU).

Public:
``plot_run(run_dir, out_dir=None, day=None, scale=5.0, scale_part="nonuniform") -> PlotResult``
draws every figure whose inputs exist into ``out_dir`` (default ``RUN_DIR/figures``) and returns the
PNG paths written (a list) with ``.skipped``: one line per figure that was not drawn and why.

Modules: :mod:`cgfem.figures.run_folder` (reading a run folder), :mod:`cgfem.figures.style` (sizes,
colours, the Agg figure and its atomic save; ``FIGSIZE`` (inches) and ``DPI`` give each PNG's pixel
size), :mod:`cgfem.figures.tables` (Figs. 7-10 from the tables), :mod:`cgfem.figures.sections`
(Figs. 11-12, the released specimen's section).

matplotlib is imported only when a figure is drawn. Missing input is skipped (noted); a table that
exists but cannot be read, or lacks a required column, raises InputError.
"""

from __future__ import annotations

from pathlib import Path

from cgfem.config.keys import get
from cgfem.errors import InputError
from cgfem.figures.run_folder import TABLES, day0_reference, log, read_run_config, read_table, released_vtus
from cgfem.figures.sections import fig11_pg, fig12_col, load_mesh, released_section
from cgfem.figures.style import DPI, FIGSIZE
from cgfem.figures.tables import fig7_pressure_drop, fig7_profiles, fig8_cc, fig9_geometry, fig10_biochem

__all__ = ["DPI", "FIGSIZE", "PlotResult", "day0_reference", "fig7_pressure_drop", "fig7_profiles",
           "fig8_cc", "fig9_geometry", "fig10_biochem", "fig11_pg", "fig12_col", "plot_run",
           "read_run_config", "read_table", "released_section"]


class PlotResult(list):
    """The PNG paths written, in drawing order; ``skipped`` lists 'name: reason' for figures not drawn."""

    def __init__(self, paths=(), skipped=()):
        super().__init__(paths)
        self.skipped: list[str] = list(skipped)


def plot_run(run_dir: Path | str, out_dir: Path | str | None = None, day: int | None = None,
             scale: float = 5.0, scale_part: str = "nonuniform") -> PlotResult:
    """Draw Figs. 7-12 from RUN_DIR's tables into ``out_dir`` (default RUN_DIR/figures).

    ``day``: the postgrowth day of Figs. 11-12 (default: the last released_day_NNN.vtu) and the day
    compared with day 0 in Figs. 8-10 (default: every postgrowth day in the tables). Figures whose input
    is missing are skipped and listed in ``result.skipped`` (also logged)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: not a run folder (not found)")
    out_dir = Path(out_dir) if out_dir is not None else run_dir / "figures"
    cfg = read_run_config(run_dir)
    ref = day0_reference(cfg)
    tables = {name: read_table(run_dir, name) for name in TABLES}
    result = PlotResult()

    def skip(name, why):
        result.skipped.append(f"{name}: {why}")
        log.info("figure %s skipped: %s", name, why)

    def days_with_zero():
        return None if day is None else sorted({0, int(day)})

    if cfg is None:
        skip("config", "no readable config.resolved.yaml: no trigger threshold or config day-0 references")
    if tables["profiles"] is not None:
        trig = get(cfg, "protocol.growth.trigger", {}) or {}
        result.append(fig7_profiles(tables["profiles"], out_dir / "fig7_profiles.png", trigger=trig,
                                    daily=tables["daily"],
                                    supply_z_mm=get(cfg, "protocol.precompression.height_mm", None)))
    else:
        skip("fig7_profiles", "no tables/profiles.csv")
    if tables["daily"] is not None:
        result.append(fig7_pressure_drop(tables["daily"], out_dir / "fig7_pressure_drop.png"))
    else:
        skip("fig7_pressure_drop", "no tables/daily.csv")

    slices = tables["slices"]
    if slices is not None and day is not None and not slices["day"].isin([day]).any():
        skip("fig8_cc, fig10_biochem", f"slices.csv has no day {day}")
        slices = None
    elif slices is None:
        skip("fig8_cc, fig10_biochem", "no tables/slices.csv")
    if slices is not None:
        result.append(fig8_cc(slices, out_dir / "fig8_cc.png", days=days_with_zero(),
                              k0_day0=ref.get("k0_m2_per_Pa_s")))
        result.append(fig10_biochem(slices, out_dir / "fig10_biochem.png", reference=ref, days=days_with_zero()))

    release = tables["release"]
    if release is None:
        skip("fig9_geometry", "no tables/release.csv")
    elif not (release["day"] == 0).any() and not {"height_mm", "diameter_mm"} <= ref.keys():
        skip("fig9_geometry", "no day-0 geometry (release.csv has no day 0 and no config.resolved.yaml)")
    elif not ((release["day"] != 0) & ((release["day"] == day) if day is not None else True)).any():
        skip("fig9_geometry", "release.csv has no grown specimen" + (f" on day {day}" if day is not None else ""))
    else:
        result.append(fig9_geometry(release, out_dir / "fig9_geometry.png", day0=ref,
                                    days=None if day is None else [day]))

    vtus = released_vtus(run_dir)
    pick = (day if day in vtus else None) if day is not None else (max(vtus) if vtus else None)
    if pick is None:
        why = f"no vtu/released_day_{day:03d}.vtu" if day is not None else "no vtu/released_day_NNN.vtu"
        skip("fig11_pg, fig12_col", why)
    else:
        mesh = load_mesh(vtus[pick])
        result.append(fig11_pg(mesh, out_dir / "fig11_pg.png", day=pick, scale=scale, scale_part=scale_part))
        result.append(fig12_col(mesh, out_dir / "fig12_col.png", day=pick, scale=scale, scale_part=scale_part))
    for path in result:
        log.info("wrote %s", path)
    return result
