"""What `cgfem fit` writes: fit.csv, residuals.csv, fit.json, config.fitted.yaml and fit.png.

Every file is written atomically (:mod:`cgfem.io.atomic`). ``model_curves`` evaluates the fitted
config once in memory (`cgfem.evaluate`) with postgrowth on every day for the figure's lines.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cgfem.config import dump_config, load_config_dict
from cgfem.config.keys import set_value
from cgfem.fit.data import Measurement
from cgfem.fit.objective import REL_STEP
from cgfem.fit.solve import FitResult
from cgfem.io.atomic import atomic_path, atomic_write_text, write_json
from cgfem.io.tables import write_csv

__all__ = ["fitted_config", "measure_label", "model_curves", "plot_fit", "write_outputs"]


def fitted_config(cfg, result: FitResult):
    d = cfg.model_dump()
    for k, v, ok in zip(result.keys, result.estimate, result.identifiable):
        if ok:
            set_value(d, k, float(v))
    d["name"] = f"{cfg.name}_fitted"[:100]
    fitted = [f"{k} = {v:.6g}" for k, v, ok in zip(result.keys, result.estimate, result.identifiable) if ok]
    d["description"] = (cfg.description + " | " if cfg.description else "") + \
        "cgfem fit: " + (", ".join(fitted) if fitted else "no identifiable key changed")
    return load_config_dict(d)


def write_outputs(out_dir: Path, cfg, result: FitResult, figure: bool = True, curves: bool = True,
                  threads: int = 1, pilot=None, fitted_measures=None) -> dict:
    """fit.csv, residuals.csv, config.fitted.yaml, fit.json and fit.png; `pilot` (a
    :class:`cgfem.fit.pilot.Pilot` the targets came from) adds its summary to fit.json and every
    disk's value to the figure; `fitted_measures`: the measures the fit used (None: all)."""
    out_dir = Path(out_dir)
    rows = result.parameter_rows()
    write_csv(out_dir / "fit.csv", rows, list(rows[0]))
    res_rows = result.residual_rows()
    write_csv(out_dir / "residuals.csv", res_rows, list(res_rows[0]))
    atomic_write_text(out_dir / "config.fitted.yaml", dump_config(fitted_config(cfg, result)))

    def clean(v):
        if isinstance(v, (np.floating, float)):
            return float(v) if math.isfinite(v) else None
        if isinstance(v, np.ndarray):
            return [clean(a) for a in v.tolist()] if v.ndim == 1 else [[clean(a) for a in r] for r in v.tolist()]
        if isinstance(v, (np.bool_,)):
            return bool(v)
        return v

    info = {
        "parameters": [{k: clean(v) for k, v in r.items()} for r in rows],
        "correlation": {"keys": result.keys, "matrix": clean(result.correlation)},
        # the covariance behind standard_error (not scaled by the reduced chi-square); null rows and
        # columns for keys that are not identifiable (cgfem study's `from_fit` draws from it)
        "covariance": {"keys": result.keys, "matrix": clean(result.covariance)
                       if result.covariance is not None else None},
        "scaled_singular_values": clean(result.singular_values),
        "condition_number": clean(result.condition_number),
        "chi2": result.chi2, "dof": result.dof, "reduced_chi2": clean(result.reduced_chi2),
        "standard_errors": "from (J^T J)^-1 with the data sd taken as known; standard_error_scaled "
                           "multiplies by sqrt(reduced_chi2)",
        "unidentifiable_combinations": result.unidentifiable_combinations,
        "notes": result.notes, "optimizer": {"success": result.success, "message": result.message,
                                             "relative_step": REL_STEP},
        "evaluations": result.evaluations, "wall_s": round(result.wall_s, 3),
        "model_wall_s": round(result.model_wall_s, 3),
        "mesh_kind": cfg.mesh.kind,
        "residuals": [{k: clean(v) for k, v in r.items()} for r in res_rows],
    }
    if pilot is not None:
        info["pilot"] = pilot.summary(fitted_measures)
    write_json(out_dir / "fit.json", info)
    if figure:
        c = model_curves(fitted_config(cfg, result), result.data, threads) if curves else None
        plot_fit(out_dir / "fit.png", result, c, pilot)
    return info


_UNITS = [("_per_wwi", "mg/mg"), ("_per_wwf", "mg/mg"), ("_m2_per_Pa_s", "m$^2$/(Pa s)"),
          ("_um_per_s", "µm/s"), ("_MPa", "MPa"), ("_um", "µm"), ("_mm", "mm"), ("_mg", "mg")]
_NAMES = {"gag_per_wwi": "GAG content GAG/WWI", "col_per_wwi": "COL content COL/WWI",
          "gag_per_wwf": "GAG concentration GAG/WWF", "col_per_wwf": "COL concentration COL/WWF",
          "height_mm": "released height", "diameter_mm": "released diameter", "edge_lift_um": "edge lift",
          "pressure_drop_MPa": "pressure drop", "k0_m2_per_Pa_s": "k0", "M": "M"}


def measure_label(measure: str) -> str:
    """Axis label with the unit of an output column (e.g. 'GAG content GAG/WWI (mg/mg)')."""
    name = _NAMES.get(measure)
    if name is None and measure.startswith("H_A_") and measure.endswith("_MPa"):
        name = f"H_A at {measure[4:-4]} % strain"
    for suffix, unit in _UNITS:
        if measure.endswith(suffix):
            return f"{name or measure[: -len(suffix)]} ({unit})"
    return f"{name or measure} (-)"


def model_curves(cfg, data: list[Measurement], threads: int = 1) -> dict:
    """The model of `cfg` on every day 0..N for the data's (table, measure, slice): one run with
    postgrowth on every day if slice or release data are fitted. {(measure, slice): (days, values)}."""
    from cgfem.errors import NumericalError
    from cgfem.evaluation import evaluate, table_series     # numerics load only for a model run

    d = cfg.model_dump()
    needs_post = any(m.table != "daily" for m in data)
    d["postgrowth"]["days"] = list(range(cfg.protocol.growth.days + 1)) if needs_post else []
    d["output"].update(vtu=False, figures=False)
    d["solver"]["threads"] = int(threads)
    r = evaluate(load_config_dict(d), postgrowth=needs_post)
    if r.status != "done":
        raise NumericalError(f"fit: the fitted model failed on the figure's days: {r.reason}")
    out = {}
    for m in data:
        key = (m.measure, m.slice)
        if key not in out:
            out[key] = table_series(r, m.table, m.measure, m.slice)
    return out


def plot_fit(path: Path, result: FitResult, curves: dict | None = None, pilot=None) -> Path:
    """One panel per measure: data +- sd (per slice), the fitted model at the data days (squares)
    and, if given, the fitted model on every day (lines); with a `pilot`, the targets are the
    specimen means +- SE and every disk's value is drawn as a small dot beside them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = {}
    for m, y0, y in zip(result.data, result.model_initial, result.model_fitted):
        groups.setdefault(m.measure, []).append((m, y0, y))
    n = len(groups)
    ncol = min(n, 3)
    nrow = math.ceil(n / ncol)
    lines = [f"{k}: " + (f"{v:.4g} ± {se:.2g}" if ok else "not identifiable")
             for k, v, se, ok in zip(result.keys, result.estimate, result.standard_error, result.identifiable)]
    head = 0.15 + 0.13 * len(lines)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.0 * ncol, 3.7 * nrow + head), squeeze=False)
    colors = {"S": "tab:blue", "M": "tab:green", "D": "tab:red", "total": "black", "": "black"}
    order = {"S": 0, "M": 1, "D": 2, "total": 3}
    for ax, (measure, items) in zip(axes.flat, groups.items()):
        slices = sorted({m.slice for m, _, _ in items}, key=lambda s: (order.get(s, 9), s))
        for k, sl in enumerate(slices):
            its = [t for t in items if t[0].slice == sl]
            c = colors.get(sl, f"C{k}")
            tag = f" {sl}" if sl else ""
            days = np.array([m.day for m, _, _ in its], float)
            off = 0.1 * (k - (len(slices) - 1) / 2)
            label = f"disk mean{tag} (± SE)" if pilot is not None else f"data{tag} (± sd)"
            ax.errorbar(days + off, [m.value for m, _, _ in its], yerr=[m.sd for m, _, _ in its],
                        fmt="o", color=c, ms=4, capsize=2, alpha=0.85, label=label)
            if pilot is not None:
                pts = [(g.day, v) for g in pilot.groups.values() if g.measure == measure and g.slice == sl
                       and g.day in set(days.astype(int)) for v in g.values]
                if pts:
                    ax.plot([d + off + 0.18 for d, _ in pts], [v for _, v in pts], ".", color=c, ms=3,
                            alpha=0.6, label="each disk (dots)" if k == 0 else None)
            if curves and (measure, sl) in curves:
                cd, cv = curves[(measure, sl)]
                ax.plot(cd, cv, "-", color=c, lw=1.3, label=f"fitted model{tag}")
            else:
                fitted = {m.day: y for m, _, y in its}
                md = sorted(fitted)
                ax.plot(md, [fitted[d] for d in md], "s--", color=c, ms=5, mfc="none", lw=1,
                        label=f"fitted model{tag}")
        ax.set_xlabel("growth day (days)")
        ax.set_ylabel(measure_label(measure))
        ax.set_title(measure, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(f"cgfem fit, reduced chi-square {result.reduced_chi2:.3g}\n" + "\n".join(lines),
                 fontsize=8, y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 1 - head / (3.7 * nrow + head)))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return path
