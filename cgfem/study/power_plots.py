"""Figures of `cgfem power`: required n vs growth day, and n vs effect size for the key outcomes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cgfem.io.atomic import atomic_path
from cgfem.study.power import KEY_OUTCOMES, n_per_group

COMPARISON_TITLES = {"day_vs_day0": "day d vs day 0 (same protocol)",
                     "drain_vs_supply": "drain slice D vs supply slice S (same day)",
                     "drain_vs_supply_paired": "D vs S of the same specimens (paired)",
                     "between_studies": "study A vs study B (same day)"}
EFFECT_N_CAP = 200


def plot_power(table, out_dir: Path, opt) -> list[Path]:
    """power_n_vs_day.png and (if a key outcome is in the table) power_n_vs_effect.png in `out_dir`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    paths = []
    comparisons = [c for c in COMPARISON_TITLES if (table["comparison"] == c).any()]
    fig, axes = plt.subplots(1, len(comparisons), figsize=(5.2 * len(comparisons), 4.4), squeeze=False)
    top = opt.n_max * 1.6
    for ax, comp in zip(axes[0], comparisons):
        keys = [(o, lab) for o, c, lab in KEY_OUTCOMES if c == comp.replace("_paired", "")]
        if comp == "day_vs_day0":
            keys = keys + [("daily.pressure_drop_MPa", "pressure drop (MPa), day d vs 0")]
        series = [(o, lab, gp) for o, lab in keys for gp in dict.fromkeys(table["grid_point"])]
        for k, (outcome, label, gp) in enumerate(series):
            g = table[(table["comparison"] == comp) & (table["outcome"] == outcome)
                      & (table["grid_point"] == gp)].sort_values("day")
            if not len(g):
                continue
            days = g["day"].to_numpy()
            n = np.array([float(v) if v is not None and not _na(v) else np.nan for v in g["n_per_group"]])
            short = gp.split(".")[-1] if gp else ""
            line, = ax.plot(days, n, "o-", label=label.split(",")[0] + (f" [{short}]" if short else ""), ms=4)
            miss = np.isnan(n)
            if miss.any():
                # one row of crosses per outcome above n_max, so overlapping outcomes stay visible
                ax.plot(days[miss], np.full(miss.sum(), top * 1.07 ** k), "x", color=line.get_color(), ms=6)
        ax.axhline(opt.n_max, color="k", ls="--", lw=0.8)
        ax.text(0.02, opt.n_max * 1.05, f"n_max = {opt.n_max}", transform=ax.get_yaxis_transform(), fontsize=8)
        ax.text(0.02, top * 0.88, "x: n > n_max", transform=ax.get_yaxis_transform(), fontsize=8)
        _n_axis(ax, top * 1.07 ** len(series) * 1.2, "growth day d (-)", "specimens per group n (-)")
        ax.set_title(COMPARISON_TITLES[comp], fontsize=10)
        ax.legend(fontsize=7, loc="lower left")
    paths.append(_save(plt, fig, out_dir / "power_n_vs_day.png",
                       f"Specimens per group for a two-sided two-sample t-test, alpha = {opt.alpha:g}, "
                       f"power = {opt.power:g}", 10))

    # n vs effect at the last day of each key outcome
    panels = []
    for outcome, comp, label in KEY_OUTCOMES:
        first_gp = table["grid_point"].iloc[0]
        g = table[(table["comparison"] == comp) & (table["outcome"] == outcome) & (table["grid_point"] == first_gp)]
        if len(g):
            panels.append((label, g.sort_values("day").iloc[-1]))
    if panels:
        ncol = min(4, len(panels))
        nrow = math.ceil(len(panels) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.2 * nrow), squeeze=False)
        for ax, (label, r) in zip(axes.flat, panels):
            sa, sb = math.hypot(r["sd_a"], r["measurement_sd"]), math.hypot(r["sd_b"], r["measurement_sd"])
            pred = abs(r["effect"])
            # up to where the curve reaches a few specimens (effect ~ 3.5 combined SDs) or 2.5 x the model's
            hi = max(2.5 * pred, 3.5 * math.hypot(sa, sb), 1e-30)
            effects = np.linspace(hi / 60, hi, 80)
            ns = [n_per_group(e, sa, sb, opt.alpha, opt.power, EFFECT_N_CAP) for e in effects]
            ax.plot(effects, [np.nan if n is None else n for n in ns], "-")
            ax.axhline(opt.n_max, color="k", ls="--", lw=0.8)
            if pred > 0:
                ax.axvline(pred, color="r", lw=0.8)
                ax.text(pred, EFFECT_N_CAP * 0.9, " model", color="r", fontsize=7, va="top")
            unit = label[label.find("(") + 1:label.find(")")] if "(" in label else "-"
            _n_axis(ax, EFFECT_N_CAP * 1.2, f"|effect| ({unit})", "n per group (-)")
            ax.set_title(f"{label.split(' (')[0]}: {label.split(', ')[-1]}, day {int(r['day'])}", fontsize=8)
        for ax in list(axes.flat)[len(panels):]:
            ax.axis("off")
        paths.append(_save(plt, fig, out_dir / "power_n_vs_effect.png",
                           f"n vs effect size (SDs from the study incl. measurement error), alpha = "
                           f"{opt.alpha:g}, power = {opt.power:g}; dashed: n_max", 9))
    return paths


def _n_axis(ax, top: float, xlabel: str, ylabel: str) -> None:
    """A logarithmic n axis from 1.5 to `top` with integer ticks, labels and a grid."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_yscale("log")
    ax.set_ylim(1.5, top)
    ax.yaxis.set_major_locator(FixedLocator([2, 3, 5, 10, 20, 30, 50, 100, 200, 500]))
    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)


def _save(plt, fig, path: Path, title: str, fontsize: int) -> Path:
    """Title, layout, the PNG written atomically, the figure closed."""
    fig.suptitle(title, fontsize=fontsize)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return path


def _na(v) -> bool:
    try:
        import pandas as pd

        return bool(pd.isna(v))
    except (TypeError, ValueError):
        return False
