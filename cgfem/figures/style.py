"""The figures' look: sizes, colours per slice and day, rc settings, the Agg figure and its atomic save.

matplotlib is imported only inside the functions, and without pyplot: each figure is a
``matplotlib.figure.Figure`` on its own Agg canvas, so no global backend or figure registry is touched.
"""

from __future__ import annotations

from pathlib import Path

from cgfem.errors import InputError
from cgfem.io.atomic import atomic_path

DPI = 150
FIGSIZE = {  # inches; the PNG is FIGSIZE * DPI pixels (constrained layout, no tight bbox)
    "fig7_profiles": (11.0, 4.4),
    "fig7_pressure_drop": (6.4, 5.6),
    "fig8_cc": (12.0, 5.0),
    "fig9_geometry": (10.0, 4.0),
    "fig10_biochem": (10.0, 7.4),
    "fig11_pg": (10.0, 3.8),
    "fig12_col": (10.0, 3.8),
}
SLICE_ORDER = ("total", "S", "M", "D")
SLICE_LABEL = {"total": "total", "S": "S (supply)", "M": "M (middle)", "D": "D (drain)"}
SLICE_COLOR = {"total": "#6a3d9a", "S": "#1f77b4", "M": "#2ca02c", "D": "#d62728"}
EXTRA_COLORS = ("#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf", "#ff7f0e")
RC = {"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 9,
      "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.titlesize": 12, "axes.titlelocation": "left"}


def figure(name: str):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGSIZE[name], dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig, out: Path | str) -> Path:
    out = Path(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    return out


def rc():
    import matplotlib

    return matplotlib.rc_context(RC)


def require(df, columns, what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise InputError(f"{what}: missing column(s) {', '.join(missing)}")


def shade(color, i: int, n: int):
    """Earlier days lighter: day index i of n mixed with white (last day = the full colour)."""
    from matplotlib.colors import to_rgb

    rgb = to_rgb(color)
    f = 0.0 if n <= 1 else 0.7 * (n - 1 - i) / (n - 1)
    return tuple(c + (1.0 - c) * f for c in rgb)


def slices_in(df) -> list[str]:
    present = list(dict.fromkeys(df["slice"].astype(str)))
    return [s for s in SLICE_ORDER if s in present] + [s for s in present if s not in SLICE_ORDER]


def slice_color(s: str, slices: list[str]) -> str:
    if s in SLICE_COLOR:
        return SLICE_COLOR[s]
    extra = [x for x in slices if x not in SLICE_COLOR]
    return EXTRA_COLORS[extra.index(s) % len(EXTRA_COLORS)]


def select_days(df, days):
    if days is None:
        return df
    return df[df["day"].isin(list(days))]


def day_legend(days, color="#555555"):
    from matplotlib.patches import Patch

    return [Patch(facecolor=shade(color, i, len(days)), edgecolor="0.2", linewidth=0.5, label=f"day {d}")
            for i, d in enumerate(days)]


def slice_legend(slices):
    from matplotlib.patches import Patch

    return [Patch(facecolor=slice_color(s, slices), edgecolor="0.2", linewidth=0.5,
                  label=SLICE_LABEL.get(s, s)) for s in slices]


def z_label() -> str:
    return "height z (mm)   [drain z = 0  \u2192  supply]"

