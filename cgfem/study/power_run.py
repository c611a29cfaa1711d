"""`cgfem power STUDY_DIR [OTHER_DIR]`: read the study folders, write power.csv and the figures.

The statistics are :mod:`cgfem.study.power`, the figures :mod:`cgfem.study.power_plots`. Only the
`done` rows enter the statistics; power.json beside power.csv states, per study, how many cases
there were and the number and fraction of each verdict (done, no_steady_state, contact_lost,
failed), so that the population the numbers describe is explicit (`verdict_summary`).
"""

from __future__ import annotations

from pathlib import Path

from cgfem.errors import InputError
from cgfem.io.atomic import atomic_path
from cgfem.study.power import PowerOptions, power_table, sd_value
from cgfem.study.power_plots import plot_power

__all__ = ["VERDICTS", "load_study_table", "run_power", "verdict_summary"]

#: the status words of study.csv, in the order they are reported
VERDICTS = ("done", "no_steady_state", "contact_lost", "failed")


def verdict_summary(status, label: str = "", study_dir=None) -> dict:
    """{study, dir, n_cases_total, n_<verdict>, fraction_<verdict>} of a study.csv status column
    (every verdict of VERDICTS, and any other status word found)."""
    import pandas as pd

    counts = pd.Series(status, dtype=object).value_counts()
    words = list(VERDICTS) + sorted(str(w) for w in counts.index if w not in VERDICTS)
    n = int(counts.sum())
    out = {"study": label, "dir": str(study_dir) if study_dir is not None else "", "n_cases_total": n}
    for w in words:
        out[f"n_{w}"] = int(counts.get(w, 0))
    for w in words:
        out[f"fraction_{w}"] = (out[f"n_{w}"] / n) if n else float("nan")
    return out


def load_study_table(study_dir: Path):
    """(done rows of study.csv, the study's resolved mapping); the verdict counts of all rows
    (`verdict_summary`) are in the done rows' ``attrs["verdicts"]``."""
    import pandas as pd
    import yaml

    study_dir = Path(study_dir)
    csv, resolved = study_dir / "study.csv", study_dir / "study.resolved.yaml"
    if not csv.is_file() or not resolved.is_file():
        raise InputError(f"{study_dir}: expected a study folder (study.csv and study.resolved.yaml from "
                         f"'cgfem study'), got none")
    try:
        df = pd.read_csv(csv)
        spec = yaml.safe_load(resolved.read_text(encoding="utf-8"))
    except (ValueError, yaml.YAMLError) as exc:
        raise InputError(f"{csv}: corrupt study table ({exc})") from None
    if "status" not in df.columns:
        raise InputError(f"{csv}: expected a status column, got {', '.join(df.columns[:5])} ...")
    done = df[df["status"] == "done"].reset_index(drop=True)
    done.attrs["verdicts"] = verdict_summary(df["status"], study_dir=study_dir)
    return done, spec



def load_pilot_spreads(pilot_path: Path, spec: dict, study_dir: Path):
    """The spreads of PILOT.csv, checked against the study's base config (study.resolved.yaml)."""
    from cgfem.config import load_config_dict
    from cgfem.errors import ConfigError
    from cgfem.fit.pilot import load_pilot
    from cgfem.study.power import PilotSpreads

    base = (spec or {}).get("base_config")
    if not isinstance(base, dict):
        raise InputError(f"{study_dir}/study.resolved.yaml: expected the study's base_config (to check the pilot "
                         f"against), got none")
    try:
        cfg = load_config_dict(base)
    except ConfigError as exc:
        raise InputError(f"{study_dir}/study.resolved.yaml: base_config: {exc.messages[0]}") from None
    return PilotSpreads.from_pilot(load_pilot(pilot_path, cfg))


def run_power(study_dir: Path, other_dir: Path | None = None, out_dir: Path | None = None,
              alpha: float | None = None, power: float | None = None, n_max: int | None = None,
              measurement: dict | None = None, figures: bool = True, pilot: Path | None = None):
    """power.csv (+ figures) for a study folder (and a second one to compare with); `pilot`: a
    PILOT.csv whose spreads replace the model's (and give n_upper, and for a parameter-uncertainty
    study the assurance: :mod:`cgfem.study.power`)."""
    df_a, spec = load_study_table(study_dir)
    df_b = load_study_table(other_dir)[0] if other_dir is not None else None
    ps = (spec or {}).get("power") or {}
    user = dict(measurement or {})
    for k, v in (ps.get("measurement_sd") or {}).items():
        user.setdefault(k, v)
    opt = PowerOptions(alpha if alpha is not None else ps.get("alpha", 0.05),
                       power if power is not None else ps.get("power", 0.8),
                       n_max if n_max is not None else ps.get("n_max", 30), user)
    if not 0 < opt.alpha < 1:
        raise InputError(f"--alpha: expected a number in (0, 1), got {opt.alpha}")
    if not 0 < opt.power < 1:
        raise InputError(f"--power: expected a number in (0, 1), got {opt.power}")
    if opt.n_max < 2:
        raise InputError(f"--n-max: expected an integer >= 2, got {opt.n_max}")
    if len(df_a) < 2:
        raise InputError(f"{study_dir}: expected at least 2 finished ('done') cases for SDs, got {len(df_a)}")
    for k, v in user.items():
        sd_value(v, 1.0, k)               # bad values fail before anything is written
    if pilot is not None:
        opt.pilot = load_pilot_spreads(pilot, spec, study_dir)
        opt.uncertainty = (spec or {}).get("kind") == "parameter_uncertainty"
    grid = lambda sp: [e["key"] for e in (sp or {}).get("vary", []) if "values" in e]  # noqa: E731
    spec_b = load_study_table(other_dir)[1] if other_dir is not None else None
    table = power_table(df_a, df_b, opt, grid(spec), grid(spec_b))
    verdicts = [{**df_a.attrs["verdicts"], "study": "A"}]
    if df_b is not None:
        verdicts.append({**df_b.attrs["verdicts"], "study": "B"})
    table.attrs["verdicts"] = verdicts
    out_dir = Path(out_dir) if out_dir is not None else Path(study_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "power.csv"
    with atomic_path(path) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    _write_verdicts(out_dir / "power.json", verdicts)
    figs = plot_power(table, out_dir, opt) if figures and len(table) else []
    return table, path, figs, opt


def _write_verdicts(path: Path, verdicts: list[dict]) -> None:
    """power.json: the verdict counts of the studies behind power.csv (study A, and B if given)."""
    import json

    from cgfem.io.atomic import atomic_write_text

    doc = {"note": "power.csv uses the done rows of each study only; the other verdicts are counted here",
           "studies": verdicts}
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")
