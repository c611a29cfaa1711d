"""results/paper/REPORT.md: every quantitative statement of the paper's Results and Discussion,
the paper's value, ours (exponential law and the printed Eq. 6 = holmes_mow), and the difference.

The paper's values here are the published numbers being compared with; nothing in the code or the
tests uses them as inputs or expected values.
"""

from __future__ import annotations

import math
from pathlib import Path

TRIGGER_MPA = 0.07


def _read(run_dir: Path, table: str):
    import pandas as pd

    p = Path(run_dir) / "tables" / f"{table}.csv"
    return pd.read_csv(p) if p.exists() else None


def _val(df, day, col, **eq):
    if df is None:
        return None
    sel = df[df["day"] == day]
    for k, v in eq.items():
        sel = sel[sel[k] == v]
    return float(sel[col].iloc[0]) if len(sel) else None


class Runs:
    """Tables of the paper runs, by key and law."""

    def __init__(self, root: Path):
        self.root = Path(root)

    def t(self, key, table):
        return _read(self.root / key, table)


#: values that are zero up to round-off by symmetry (a homogeneous specimen has no edge lift):
#: printed as 0 below a tolerance, so the table does not change with the last bits of a run
ROUND_OFF_ZERO = {"lift_perm": 1e-9}


def _fmt(v, digits=3, key=None):
    if v is None:
        return "n/a"
    tol = ROUND_OFF_ZERO.get(key)
    if tol is not None and isinstance(v, float) and abs(v) < tol:
        return f"0 (below {tol:g}: round-off)"
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e4):
        return f"{v:.{digits}e}"
    return f"{v:.{digits}g}"


def _rel(ours, paper):
    if not isinstance(ours, (int, float)) or isinstance(ours, bool) or ours is None:
        return ""
    if not isinstance(paper, (int, float)) or isinstance(paper, bool) or paper == 0:
        return ""
    return f"{(ours - paper) / abs(paper):+.1%}"


def _pct(a, b):
    if a is None or b is None or b == 0:
        return None
    return 100.0 * (a / b - 1.0)


def measures(R: Runs, suffix: str = "", D: int = 12) -> dict:
    """All compared quantities of one law (suffix '' exponential, '_holmes_mow'), at growth
    day D (the paper's 12)."""
    m = {}
    sh_d, pe_d = R.t("shear" + suffix, "daily"), R.t("permeation" + suffix, "daily")
    sh_p = R.t("shear" + suffix, "profiles")
    day0_sl, day0_rel = R.t("day0" + suffix, "slices"), R.t("day0" + suffix, "release")
    m["dp0"] = _val(sh_d, 0, "pressure_drop_MPa")
    m["dp12"] = _val(sh_d, D, "pressure_drop_MPa")
    if sh_p is not None and len(sh_p):
        counts = sh_p.groupby("day").apply(lambda g: int((g["tresca_MPa"] > TRIGGER_MPA).sum()),
                                           include_groups=False)
        m["rows0"] = int(counts.get(0, 0))
        L = sh_p[sh_p["day"] == 0]["layer"].max()
        m["zone_depth"] = m["rows0"] * 0.29 / L if L else None
        m["rows_range"] = f"{counts.min()}-{counts.max()} (days {counts.index.min()}-{counts.index.max()})"
        first_rows = sh_p[sh_p["day"] == 0].sort_values("layer")
        above = first_rows[first_rows["tresca_MPa"] > TRIGGER_MPA]["layer"].tolist()
        m["rows_adjacent_drain"] = above == list(range(1, len(above) + 1))
    for key, d in (("shear", sh_d), ("permeation", pe_d)):
        if d is not None and len(d):
            upto = d[d["day"] <= D]
            m[f"contact_{key}"] = bool((upto["supply_stress_zz_MPa"] < 0).all())
            m[f"supply_max_{key}"] = float(upto["supply_stress_zz_MPa"].max())
    # confined compression
    cases, minima = 0, 0
    for key in ("day0", "shear", "permeation"):
        sl = R.t(key + suffix, "slices")
        if sl is None:
            continue
        cols = [c for c in sl.columns if c.startswith("H_A_") and c.endswith("_MPa")]
        for _, row in sl.iterrows():
            vals = [row[c] for c in cols]
            if all(isinstance(v, float) and math.isfinite(v) for v in vals) and len(vals) == 3:
                cases += 1
                minima += int(vals.index(min(vals)) == 1)
    m["ha_min30"] = f"{minima} of {cases}" if cases else None
    sh_sl, pe_sl = R.t("shear" + suffix, "slices"), R.t("permeation" + suffix, "slices")
    for s in ("S", "M", "D", "total"):
        m[f"ha30_shear_{s}"] = _val(sh_sl, D, "H_A_30_MPa", slice=s)
    if m.get("ha30_shear_D") is not None:
        others = [m[f"ha30_shear_{s}"] for s in ("S", "M")]
        m["drain_highest"] = all(m["ha30_shear_D"] > o for o in others)
        m["sm_equal"] = _pct(m["ha30_shear_M"], m["ha30_shear_S"])
    k00 = _val(day0_sl, 0, "k0_m2_per_Pa_s", slice="total")
    m["k0_day0"] = k00
    for key, sl in (("perm", pe_sl), ("shear", sh_sl)):
        k12 = _val(sl, D, "k0_m2_per_Pa_s", slice="total")
        m[f"k0_ratio_{key}"] = (k12 / k00) if (k12 is not None and k00) else None
        m[f"M_{key}"] = _val(sl, D, "M", slice="total")
    for s in ("S", "M", "D"):
        m[f"M_shear_{s}"] = _val(sh_sl, D, "M", slice=s)
    # release
    h0 = _val(day0_rel, 0, "height_mm")
    d0 = _val(day0_rel, 0, "diameter_mm")
    for key in ("perm", "shear"):
        rel = R.t(("permeation" if key == "perm" else "shear") + suffix, "release")
        m[f"dh_{key}"] = _pct(_val(rel, D, "height_mm"), h0)
        m[f"dd_{key}"] = _pct(_val(rel, D, "diameter_mm"), d0)
        m[f"lift_{key}"] = _val(rel, D, "edge_lift_um")
    if m.get("dh_perm") is not None and m.get("dh_shear") is not None:
        m["perm_taller_wider"] = bool(m["dh_perm"] > m["dh_shear"] and m["dd_perm"] > m["dd_shear"])
    # biochemistry (total slice), relative to the day-0 specimen
    for key, sl in (("perm", pe_sl), ("shear", sh_sl)):
        for q in ("gag_per_wwi", "col_per_wwi", "gag_per_wwf", "col_per_wwf"):
            m[f"{q}_{key}"] = _pct(_val(sl, D, q, slice="total"), _val(day0_sl, 0, q, slice="total"))
    for q in ("gag_per_wwi", "col_per_wwi"):
        m[f"DS_{q}"] = _pct(_val(sh_sl, D, q, slice="D"), _val(sh_sl, D, q, slice="S"))
    if pe_d is not None and len(pe_d):
        import json

        last = int(pe_d["day"].max())
        info = Path(R.root / ("permeation" + suffix) / "run.json")
        status = json.loads(info.read_text()).get("status") if info.exists() else None
        m["last_steady_day"] = last if status != "done" else f">= {last} (no failure up to day {last})"
    cap = R.t("permeation" + suffix, "capacity")
    if cap is not None and len(cap):
        def _cap(r):
            conv = getattr(r, "converged_flux_um_per_s", math.nan)
            tail = f" (mesh-converged {conv:.2f})" if math.isfinite(conv) else ""
            return f"day {int(r.day)}: {r.max_flux_um_per_s:.2f} um/s{tail}"

        m["capacity"] = "; ".join(_cap(r) for r in cap.itertuples())
    tr = R.t("day0_transient" + suffix, "daily")
    st = R.t("day0" + suffix, "daily")
    m["dp0_steady"] = _val(st, 0, "pressure_drop_MPa")
    m["dp0_transient"] = _val(tr, 0, "pressure_drop_MPa")
    if m["dp0_steady"] and m["dp0_transient"]:
        m["modes_agree"] = f"{abs(m['dp0_transient'] / m['dp0_steady'] - 1):.1e}"
    return m


# (label, paper value, key in measures, unit)
ROWS = [
    ("Pressure drop, day 0 (shear)", 0.29, "dp0", "MPa"),
    ("Pressure drop, day 0, steady mode (day-0 specimen)", 0.29, "dp0_steady", "MPa"),
    ("Pressure drop, day 0, 500 s ramp + hold", 0.29, "dp0_transient", "MPa"),
    ("Transient vs steady day-0 pressure drop (relative)", "-", "modes_agree", ""),
    ("Pressure drop, day 12 (shear)", 0.54, "dp12", "MPa"),
    ("Rows above the Tresca trigger (0.07 MPa), day 0", 3, "rows0", "rows"),
    ("Depth of the stimulated zone, day 0 (reference mm)", "3 x 0.0242", "zone_depth", "mm"),
    ("Rows above the trigger, all days", "3 (stationary)", "rows_range", ""),
    ("Stimulated rows adjacent to the drain", True, "rows_adjacent_drain", ""),
    ("Supply face in compression every day (shear)", True, "contact_shear", ""),
    ("Supply face in compression every day (permeation)", True, "contact_permeation", ""),
    ("Largest supply-face stress_zz, days 0-12 (shear)", "small compressive", "supply_max_shear", "MPa"),
    ("H_A minimum at 30% strain (cases)", "every case", "ha_min30", ""),
    ("Shear day 12: drain slice has the highest H_A", True, "drain_highest", ""),
    ("Shear day 12: H_A(M) vs H_A(S) at 30%", "equal", "sm_equal", "%"),
    ("k0 day 12 / day 0 (permeation)", "< 1", "k0_ratio_perm", ""),
    ("k0 day 12 / day 0 (shear)", "< 1", "k0_ratio_shear", ""),
    ("M, permeation trigger (day 12)", 8.69, "M_perm", ""),
    ("M, shear trigger (day 12)", 8.74, "M_shear", ""),
    ("M, shear-S", 8.78, "M_shear_S", ""),
    ("M, shear-M", 8.78, "M_shear_M", ""),
    ("M, shear-D", 8.67, "M_shear_D", ""),
    ("Height change, permeation (day 12)", "increase", "dh_perm", "%"),
    ("Height change, shear (day 12)", "increase", "dh_shear", "%"),
    ("Diameter change, permeation (day 12)", "increase", "dd_perm", "%"),
    ("Diameter change, shear (day 12)", "increase", "dd_shear", "%"),
    ("Permeation specimen taller and wider than shear", True, "perm_taller_wider", ""),
    ("Edge lift, shear (day 12; + = edges toward supply)", 47, "lift_shear", "um"),
    ("Edge lift, permeation (day 12)", "~0 (homogeneous)", "lift_perm", "um"),
    ("GAG content change GAG/WWI, permeation", 61, "gag_per_wwi_perm", "%"),
    ("GAG content change, shear", 40, "gag_per_wwi_shear", "%"),
    ("COL content change COL/WWI, permeation", 7, "col_per_wwi_perm", "%"),
    ("COL content change, shear", 6, "col_per_wwi_shear", "%"),
    ("GAG concentration change GAG/WWF, permeation", 37, "gag_per_wwf_perm", "%"),
    ("COL concentration change COL/WWF, permeation", "decrease", "col_per_wwf_perm", "%"),
    ("COL concentration change, shear", "decrease", "col_per_wwf_shear", "%"),
    ("Shear: GAG content drain vs supply slice", 6.6, "DS_gag_per_wwi", "%"),
    ("Shear: COL content drain vs supply slice", 2.6, "DS_col_per_wwi", "%"),
    ("Permeation trigger: last day with a steady state", 13, "last_steady_day", "day"),
    ("Permeation trigger: largest steady flux of the specimen", "-", "capacity", "um/s"),
]


# One-line reasons for the differences, each from a measurement (docs/verification_*.md, tests).
NOTES = {
    "dp0": "mesh: the exact 1D solution of the same model is 0.2947 MPa (-1.6 % from the paper); "
           "the 12-layer FE is +2.5 % above it (24 layers: +0.56 %, second order)",
    "dp0_transient": "the ramp + hold ends on the direct steady state (next row)",
    "dp12": "the exact 1D day loop gives ~0.580 MPa (FE +2.5-2.9 % each day at 12 layers); the rest "
            "(+7 % vs the paper) is not discretisation",
    "rows_range": "row 3 sits at 0.069-0.071 MPa, on the threshold, and toggles (on 5 of 12 days), "
                  "in the exact 1D model too",
    "rows0": "holmes_mow column: 48-layer column mesh, so rows are 4x thinner",
    "sm_equal": "S and M are unstimulated alike; only D differs",
    "M_shear_D": "same ordering as the paper (D lowest); M' = M (1+e0')/(1+e0) from the slice void ratio",
    "col_per_wwi_perm": "1.0053^12 - 1 = 6.55 % exactly from Table 1; the paper rounds to 7 %",
    "col_per_wwi_shear": "mass arithmetic with 2-3 stimulated drain rows",
    "DS_gag_per_wwi": "mass arithmetic: 3 stimulated rows every day give at most +6.1 %; row 3 is "
                      "stimulated on 5 of 12 days (literature choice 17)",
    "DS_col_per_wwi": "at most +1.4 % with 3 stimulated rows every day (literature choice 17)",
    "lift_shear": "mesh-dependent: 12 x 6 mesh 39.7 um, 12 x 26 mesh 45.9 um",
    "last_steady_day": "exponential law: no failure to day 20; with Eq. 6 the 48-layer column "
                       "mesh cannot carry 0.5 um/s on day 2, the specimen can (mesh verdict: "
                       "0.497 um/s on this mesh, 0.52 um/s mesh-converged)",
    "capacity": "pressure-controlled continuation on the checkpoints (this mesh; mesh-converged on "
                "refined confined columns): the flux the grown specimen can carry rises (H_A at 30 % "
                "rises 0.49 -> 0.82 MPa while k0 falls 14 %), so the paper's day-14 divergence is "
                "not a loss of the steady state in this model",
}


def final_day(R: Runs) -> int:
    """The growth day compared with the paper's day 12: the last postgrowth day of the shear run."""
    sl = R.t("shear", "slices")
    return int(sl["day"].max()) if sl is not None and len(sl) else 12


def _run_of(key: str) -> str:
    if key in ("dp0_steady",):
        return "day0"
    if key in ("dp0_transient", "modes_agree"):
        return "day0_transient"
    if key.endswith("perm") or key.startswith(("contact_permeation", "supply_max_permeation",
                                               "last_steady", "capacity", "k0_ratio_perm")):
        return "permeation"
    return "shear"


def _why_missing(R: Runs, key: str, suffix: str):
    """'no steady state (day d)' where the run behind a row stopped, else None."""
    import json

    path = R.root / (_run_of(key) + suffix) / "run.json"
    if not path.exists():
        return "not run"
    info = json.loads(path.read_text())
    if info.get("status") == "numerical_failure":
        msg = info.get("failure") or ""
        day = len(info.get("days_completed", []))
        what = ("mesh limit" if ": mesh: " in msg else "no steady state" if "steady state" in msg
                else "stopped")
        return f"{what} on day {day}"
    return None


def report_markdown(root: Path, runs=None, notes: dict | None = None) -> str:
    R = Runs(root)
    D = final_day(R)
    ex, hm = measures(R, "", D), measures(R, "_holmes_mow", D)
    notes = NOTES if notes is None else notes
    lines = ["| quantity | unit | paper | cgfem, exponential | rel. diff. | cgfem, holmes_mow (Eq. 6) "
             "| note |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for label, paper, key, unit in ROWS:
        ours, theirs = ex.get(key), hm.get(key)
        if ours is None:
            ours = _why_missing(R, key, "")
        if theirs is None:
            theirs = _why_missing(R, key, "_holmes_mow")
        label = label.replace("day 12", f"day {D}").replace("days 0-12", f"days 0-{D}")
        lines.append(f"| {label} | {unit} | {_fmt(paper)} | {_fmt(ours, key=key)} | {_rel(ours, paper)} | "
                     f"{_fmt(theirs, key=key)} | {notes.get(key, '')} |")
    out = ["# cgfem vs the paper (Ficklin, Davol, Klisch 2009, DOI 10.1115/1.3049856)", "",
           "Generated by `cgfem paper` from the run folders beside this file; regenerate with "
           "`make paper`. 'n/a' = the run or table does not exist (e.g. no steady state).", ""]
    out += lines
    rows = ([(r.key, r.status, r.wall_s, r.message) for r in runs] if runs else _runs_on_disk(root))
    if rows:
        out += ["", "## Runs", "", "| run | status | wall time (s) | message |", "| --- | --- | --- | --- |"]
        for key, status, wall, msg in rows:
            out.append(f"| {key} | {status} | {wall:.0f} | {(msg or '')[:300]} |")
    return "\n".join(out) + "\n"


def _runs_on_disk(root: Path):
    import json

    rows = []
    for info in sorted(Path(root).glob("*/run.json")):
        d = json.loads(info.read_text())
        rows.append((info.parent.name, d.get("status"), float(d.get("wall_s", 0.0)), d.get("failure")))
    return rows


def write_report(root: Path, runs=None, notes=None) -> Path:
    path = Path(root) / "REPORT.md"
    from cgfem.io.atomic import atomic_write_text

    return atomic_write_text(path, report_markdown(root, runs, notes))
