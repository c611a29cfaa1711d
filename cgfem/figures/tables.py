"""The paper's Figs. 7-10 from a run's CSV tables (profiles, daily, slices, release).

One function per figure, each taking DataFrames with the interface columns (so tests and scripts can pass
their own tables) and the output path, returning the path:
``fig7_profiles(profiles, out, trigger=None)``, ``fig7_pressure_drop(daily, out)``,
``fig8_cc(slices, out, days=None, k0_day0=None)``, ``fig9_geometry(release, out, day0=None, days=None)``,
``fig10_biochem(slices, out, reference=None, days=None)``. A table without a required column raises
InputError.
"""

from __future__ import annotations

import re
from pathlib import Path

from cgfem.errors import InputError
from cgfem.figures.style import (SLICE_LABEL, day_legend, figure, rc, require, save, select_days, shade,
                                 slice_color, slice_legend, slices_in, z_label)

__all__ = ["fig7_pressure_drop", "fig7_profiles", "fig8_cc", "fig9_geometry", "fig10_biochem"]

_HA = re.compile(r"^H_A_(\d+(?:[._p]\d+)?)_MPa$")


# --------------------------------------------------------------------------- Fig. 7
def fig7_profiles(profiles, out, trigger: dict | None = None, daily=None, supply_z_mm: float | None = None) -> Path:
    """(a) pore pressure and (b) Tresca stress vs height z for every permeation day (colour = day).

    Profiles are layer averages at element centroids. With ``daily`` (daily.csv) and ``supply_z_mm``
    (the supply platen height, protocol.precompression.height_mm) the pressure curves are closed by the
    face values: p = 0 at the drain (z = 0) and p = pressure_drop_MPa at the supply face.
    ``trigger``: {"kind": ..., "threshold_MPa": ..., "tresca": "difference"|"half"} (the config's
    protocol.growth.trigger); the threshold is drawn in (b) when kind is tresca.
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.ticker import MaxNLocator

    require(profiles, ["day", "z_mm", "pressure_MPa", "tresca_MPa"], "profiles.csv")
    trigger = trigger or {}
    days = sorted(int(d) for d in profiles["day"].unique())
    lo, hi = (days[0] - 0.5, days[0] + 0.5) if len(days) == 1 else (days[0], days[-1])
    norm = Normalize(lo, hi)
    cmap = matplotlib.colormaps["viridis"]
    with rc():
        fig = figure("fig7_profiles")
        ax_p, ax_t = fig.subplots(1, 2)
        drop = {}
        if daily is not None and supply_z_mm is not None and {"day", "pressure_drop_MPa"} <= set(daily.columns):
            drop = {int(r.day): float(r.pressure_drop_MPa) for r in daily.itertuples(index=False)}
        # per-day platen schedules: the day's height (daily.csv column, or the config's list)
        platen = ({int(r.day): float(r.platen_height_mm) for r in daily.itertuples(index=False)}
                  if daily is not None and "platen_height_mm" in daily.columns else {})
        if isinstance(supply_z_mm, (list, tuple)):
            platen = {**{i: float(h) for i, h in enumerate(supply_z_mm)}, **platen}
            supply_z_mm = float(supply_z_mm[0])
        for d in days:
            g = profiles[profiles["day"] == d].sort_values("z_mm")
            kw = dict(color=cmap(norm(d)), marker="o", markersize=3, linewidth=1.2)
            z, p = list(g["z_mm"]), list(g["pressure_MPa"])
            if d in drop:  # face values: drain p = 0, supply p = pressure drop (no marker: not a centroid)
                ax_p.plot([0.0, z[0]], [0.0, p[0]], color=kw["color"], linewidth=1.2, linestyle=":")
                ax_p.plot([z[-1], platen.get(d, supply_z_mm)], [p[-1], drop[d]], color=kw["color"], linewidth=1.2,
                          linestyle=":")
            ax_p.plot(z, p, **kw)
            ax_t.plot(g["z_mm"], g["tresca_MPa"], **kw)
        if drop:
            ax_p.plot([], [], color="0.3", marker="o", markersize=3, label="layer centroids")
            ax_p.plot([], [], color="0.3", linestyle=":", label="face values: 0 at drain, drop at supply")
            ax_p.legend(loc="lower right")
        ax_p.set_title("(a) Pore pressure")
        ax_p.set_xlabel(z_label())
        ax_p.set_ylabel("pore pressure p (MPa)")
        convention = {"difference": "\u03c3$_{max}$ \u2212 \u03c3$_{min}$",
                      "half": "(\u03c3$_{max}$ \u2212 \u03c3$_{min}$)/2"}.get(trigger.get("tresca"))
        ax_t.set_title("(b) Tresca stress of the solid")
        ax_t.set_xlabel(z_label())
        ax_t.set_ylabel("Tresca stress (MPa)" + (f"  [{convention}]" if convention else ""))
        thr = trigger.get("threshold_MPa")
        if trigger.get("kind") == "tresca" and thr is not None:
            ax_t.axhline(float(thr), color="k", linestyle="--", linewidth=1.2,
                         label=f"trigger threshold {float(thr):g} MPa")
            ax_t.legend(loc="upper right")
        for ax in (ax_p, ax_t):
            ax.grid(True, alpha=0.3)
            ax.set_xlim(left=0)
        ax_p.set_ylim(bottom=0)
        ax_t.set_ylim(bottom=0)
        ax_t.set_xlim(ax_p.get_xlim())
        sm = ScalarMappable(norm=norm, cmap=cmap)
        cb = fig.colorbar(sm, ax=[ax_p, ax_t], label="day", aspect=30, pad=0.02)
        cb.locator = MaxNLocator(integer=True)
        cb.update_ticks()
        return save(fig, out)


def fig7_pressure_drop(daily, out) -> Path:
    """Pressure drop across the specimen and supply-face solid stress sigma_zz vs day (daily.csv)."""
    from matplotlib.ticker import MaxNLocator

    require(daily, ["day", "pressure_drop_MPa", "supply_stress_zz_MPa"], "daily.csv")
    d = daily.sort_values("day")
    with rc():
        fig = figure("fig7_pressure_drop")
        ax_p, ax_s = fig.subplots(2, 1, sharex=True)
        ax_p.plot(d["day"], d["pressure_drop_MPa"], "o-", color="#1f77b4")
        ax_p.set_ylabel("pressure drop (MPa)")
        ax_p.set_title("(a) Pore pressure drop across the specimen")
        ax_s.plot(d["day"], d["supply_stress_zz_MPa"], "s-", color="#d62728")
        ax_s.axhline(0.0, color="k", linewidth=0.8, linestyle="--",
                     label="\u03c3$_{zz}$ = 0: supply face leaves the platen")
        ax_s.set_ylabel("supply-face solid \u03c3$_{zz}$ (MPa)")
        ax_s.set_title("(b) Solid stress at the supply face (< 0: compression, in contact)")
        ax_s.set_xlabel("day")
        ax_s.legend(loc="best")
        ax_s.xaxis.set_major_locator(MaxNLocator(integer=True))
        for ax in (ax_p, ax_s):
            ax.grid(True, alpha=0.3)
        return save(fig, out)


# --------------------------------------------------------------------------- Fig. 8
def _ha_columns(df) -> list[tuple[str, float, str]]:
    found = []
    for col in df.columns:
        m = _HA.match(str(col))
        if m:
            label = m.group(1).replace("p", ".").replace("_", ".")
            found.append((label, float(label), col))
    return sorted(found, key=lambda t: t[1])


def _grouped_bars(ax, groups, slices, days, value, annotate=None, inside=False, by_slice=False):
    """Bars at x = group index; within a group one cluster per slice, one bar per day inside it.

    ``by_slice``: the groups are the slices themselves (one cluster per group: its own days).
    ``value(group, slice, day)`` -> float or None. ``annotate(group, slice, day, v)`` -> text or None,
    written above the bar (or inside its top with ``inside``)."""
    n = (1 if by_slice else len(slices)) * len(days)
    width = 0.84 / max(n, 1)
    for gi, grp in enumerate(groups):
        for si, s in enumerate([grp] if by_slice else slices):
            for di, d in enumerate(days):
                v = value(grp, s, d)
                if v is None:
                    continue
                x = gi - 0.42 + (si * len(days) + di + 0.5) * width
                face = shade(slice_color(s, slices), di, len(days))
                ax.bar(x, v, width * 0.92, color=face, edgecolor="0.2", linewidth=0.4)
                text = annotate(grp, s, d, v) if annotate else None
                if isinstance(text, tuple):  # (text, y): written above y instead of above the bar
                    text, y = text
                else:
                    y = v
                if text:
                    up = (v >= 0) != inside
                    dark = inside and (0.299 * face[0] + 0.587 * face[1] + 0.114 * face[2]) < 0.5
                    ax.annotate(text, (x, y), xytext=(0, 2 if up else -2), textcoords="offset points",
                                ha="center", va="bottom" if up else "top", rotation=90, fontsize=7,
                                color="white" if dark else "black")
    ax.set_xticks(range(len(groups)))
    ax.set_xlim(-0.5, len(groups) - 0.5)


def _lookup(df, col):
    table = {(int(r.day), str(r.slice)): getattr(r, col) for r in df.itertuples(index=False)}

    def value(s, d):
        v = table.get((int(d), s))
        return None if v is None or v != v else float(v)

    return value


def fig8_cc(slices, out, days=None, k0_day0: float | None = None) -> Path:
    """(a) H_A at each confined-compression strain, (b) k0 at 0 % strain; per postgrowth day and slice."""
    require(slices, ["day", "slice", "k0_m2_per_Pa_s"], "slices.csv")
    ha = _ha_columns(slices)
    if not ha:
        raise InputError("slices.csv: missing columns H_A_<pct>_MPa (e.g. H_A_15_MPa)")
    df = select_days(slices, days).copy()
    df["slice"] = df["slice"].astype(str)
    day_list = sorted(int(d) for d in df["day"].unique())
    sl = slices_in(df)
    with rc():
        fig = figure("fig8_cc")
        ax_h, ax_k = fig.subplots(1, 2, width_ratios=[3, 2])
        getters = {col: _lookup(df, col) for _, _, col in ha}
        _grouped_bars(ax_h, [col for _, _, col in ha], sl, day_list, lambda col, s, d: getters[col](s, d))
        ax_h.set_xticklabels([f"{label} % strain" for label, _, _ in ha])
        ax_h.set_ylabel("aggregate modulus H$_A$ (MPa)")
        ax_h.set_title("(a) Secant aggregate modulus H$_A$ in confined compression")
        k0 = _lookup(df, "k0_m2_per_Pa_s")
        M = _lookup(df, "M") if "M" in df.columns else None
        _grouped_bars(ax_k, sl, sl, day_list, lambda g, s, d: k0(s, d), by_slice=True, inside=True,
                      annotate=(lambda g, s, d, v: f"M = {M(s, d):.2f}" if M and M(s, d) is not None else None))
        ax_k.set_xticklabels([SLICE_LABEL.get(s, s) for s in sl])
        ax_k.set_ylabel("k$_0$ (m$^2$/(Pa s))")
        ax_k.set_title("(b) Permeability k$_0$ at 0 % strain")
        ax_k.ticklabel_format(axis="y", style="sci", scilimits=(0, 0), useMathText=True)
        if k0_day0 is not None:
            ax_k.axhline(k0_day0, color="k", linestyle="--", linewidth=1.0, label="day-0 k$_0$ (config)")
            ax_k.legend(loc="lower right", framealpha=0.9)
        if M is not None:
            ax_k.text(0.99, 1.01, "bar labels: permeability exponent M", transform=ax_k.transAxes,
                      ha="right", va="bottom", fontsize=8, color="0.3")
        for ax in (ax_h, ax_k):
            ax.grid(True, axis="y", alpha=0.3)
            ax.set_axisbelow(True)
        handles = slice_legend(sl) + day_legend(day_list)
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 9), frameon=False)
        return save(fig, out)


# --------------------------------------------------------------------------- Fig. 9
def fig9_geometry(release, out, day0: dict | None = None, days=None) -> Path:
    """Free-swelling height and diameter change (%) and edge lift change (um) vs the day-0 specimen.

    The day-0 values come from release.csv's day-0 row, else from ``day0`` (height_mm, diameter_mm,
    edge_lift_um; see :func:`day0_reference`); InputError if neither has them."""
    from matplotlib.ticker import MaxNLocator

    cols = ["height_mm", "diameter_mm", "edge_lift_um"]
    require(release, ["day"] + cols, "release.csv")
    rel = release.sort_values("day")
    row0 = rel[rel["day"] == 0]
    if len(row0):
        ref, source = {c: float(row0.iloc[0][c]) for c in cols}, "release.csv day 0"
        if abs(ref["edge_lift_um"]) < 1e-6:  # round-off of a flat disk (e.g. -3.5e-14 um): exactly flat
            ref["edge_lift_um"] = 0.0
    elif day0 and all(c in day0 for c in cols):
        ref, source = {c: float(day0[c]) for c in cols}, "day-0 specimen (config)"
    else:
        raise InputError("release.csv has no day-0 row and no day-0 specimen geometry was given")
    shown = rel[rel["day"] != 0]
    if days is not None:
        shown = shown[shown["day"].isin(list(days))]
    if not len(shown):
        raise InputError("release.csv: no grown (day > 0) specimen to compare with day 0")
    day_list = [int(d) for d in shown["day"]]
    panels = [("height_mm", "(a) Height", "height change (%)", lambda v, r: 100.0 * (v / r - 1.0), "%+.2f %%",
               "(%.3f mm)", f"day 0: {ref['height_mm']:.3f} mm"),
              ("diameter_mm", "(b) Diameter", "diameter change (%)", lambda v, r: 100.0 * (v / r - 1.0),
               "%+.2f %%", "(%.3f mm)", f"day 0: {ref['diameter_mm']:.3f} mm"),
              ("edge_lift_um", "(c) Edge lift", "edge lift change (\u00b5m)", lambda v, r: v - r, "%+.1f \u00b5m",
               "(%.1f \u00b5m)", f"day 0: {ref['edge_lift_um']:.1f} \u00b5m")]
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    colors = [cmap(0.25 + 0.5 * i / max(len(day_list) - 1, 1)) for i in range(len(day_list))]
    with rc():
        fig = figure("fig9_geometry")
        axes = fig.subplots(1, 3)
        for ax, (col, title, ylabel, change, fmt, absfmt, note) in zip(axes, panels):
            raw = [float(v) for v in shown[col]]
            vals = [change(v, ref[col]) for v in raw]
            bars = ax.bar(range(len(vals)), vals, 0.6, color=colors, edgecolor="0.2", linewidth=0.5)
            ax.bar_label(bars, labels=[fmt % c + ("\n" + absfmt % v if ref[col] else "") for c, v in zip(vals, raw)],
                         padding=2, fontsize=8)
            ax.axhline(0.0, color="k", linewidth=0.8)
            ax.set_xticks(range(len(vals)), [f"day {d}" for d in day_list])
            ax.set_title(title)
            ax.set_ylabel(ylabel)
            ax.text(0.02, 0.98, note, transform=ax.transAxes, ha="left", va="top", fontsize=8, color="0.3")
            ax.margins(y=0.25)
            ax.yaxis.set_major_locator(MaxNLocator(nbins=6))
            ax.grid(True, axis="y", alpha=0.3)
            ax.set_axisbelow(True)
            if len(vals) == 1:
                ax.set_xlim(-0.8, 0.8)
        fig.suptitle(f"Released (free-swelling) specimen relative to day 0  [reference: {source}]")
        return save(fig, out)


# --------------------------------------------------------------------------- Fig. 10
def fig10_biochem(slices, out, reference: dict | None = None, days=None) -> Path:
    """GAG and COL per initial (WWI, content) and final (WWF, concentration) wet weight, per slice and day.

    Each slice's day-0 value is its day-0 row when slices.csv has one, else ``reference`` (gag_per_ww,
    col_per_ww from :func:`day0_reference`); drawn as a dashed mark over the slice's bars, and the bars of
    later days are labelled with their change from it."""
    quantities = ["gag_per_wwi", "gag_per_wwf", "col_per_wwi", "col_per_wwf"]
    require(slices, ["day", "slice"] + quantities, "slices.csv")
    df = select_days(slices, days).copy()
    df["slice"] = df["slice"].astype(str)
    all_rows = slices.copy()
    all_rows["slice"] = all_rows["slice"].astype(str)
    day_list = sorted(int(d) for d in df["day"].unique())
    sl = slices_in(df)
    reference = reference or {}
    scale = 1e3  # mg/mg -> mg/g
    titles = {"gag_per_wwi": "(a) GAG content  (GAG / WWI)", "gag_per_wwf": "(b) GAG concentration  (GAG / WWF)",
              "col_per_wwi": "(c) COL content  (COL / WWI)", "col_per_wwf": "(d) COL concentration  (COL / WWF)"}
    ylabels = {"gag_per_wwi": "GAG / WWI (mg/g)", "gag_per_wwf": "GAG / WWF (mg/g)",
               "col_per_wwi": "COL / WWI (mg/g)", "col_per_wwf": "COL / WWF (mg/g)"}
    from matplotlib.lines import Line2D

    with rc():
        fig = figure("fig10_biochem")
        axes = fig.subplots(2, 2).ravel()
        any_ref = False
        for ax, q in zip(axes, quantities):
            get = _lookup(df, q)
            get0 = _lookup(all_rows, q)
            cfg_ref = reference.get(q[:3] + "_per_ww")

            def ref_of(s, get0=get0, cfg_ref=cfg_ref):
                v = get0(s, 0)
                return v if v is not None else cfg_ref

            def label(g, s, d, v, ref_of=ref_of):
                r = ref_of(s)  # above the bar or the reference mark, whichever is higher
                return None if d == 0 or not r else (f"{100.0 * (v / scale / r - 1.0):+.1f}%", max(v, r * scale))

            _grouped_bars(ax, sl, sl, day_list,
                          lambda g, s, d, get=get: None if get(s, d) is None else get(s, d) * scale,
                          annotate=label, by_slice=True)
            for gi, s in enumerate(sl):
                r = ref_of(s)
                if r:
                    any_ref = True
                    ax.hlines(r * scale, gi - 0.45, gi + 0.45, colors="k", linestyles="--", linewidth=1.1)
            ax.set_xticklabels([SLICE_LABEL.get(s, s) for s in sl])
            ax.set_title(titles[q])
            ax.set_ylabel(ylabels[q])
            ax.margins(y=0.15)
            lo, hi = ax.get_ylim()
            ax.set_ylim(0, hi * 1.1)
            ax.grid(True, axis="y", alpha=0.3)
            ax.set_axisbelow(True)
        handles = slice_legend(sl) + day_legend(day_list)
        if any_ref:
            handles.append(Line2D([], [], color="k", linestyle="--", label="day 0 (reference)"))
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 9), frameon=False)
        fig.suptitle("GAG and COL normalised by initial (WWI) and final (WWF) wet weight; "
                     "bar labels: change from day 0")
        return save(fig, out)
