"""Which sampled keys drive the spread of each outcome: Sobol' indices of a Saltelli study
(``cgfem sensitivity``).

Design (``design: saltelli`` in the study file, :func:`cgfem.study.sampling.saltelli_uniforms`):
N base samples (a power of 2) of the k sampled keys give N (2k + 2) cases in SALib's row order,
one block of 2k + 2 rows per base sample j: A_j, AB_j^1..AB_j^k (A_j with key i from B_j),
BA_j^1..BA_j^k (B_j with key i from A_j), B_j. The keys must be independent (the indices
decompose the variance of independent inputs), so grid axes, correlations and jointly drawn
(``from_fit``) keys are refused.

Indices (SALib, Herman & Usher, JOSS 2 (2017) 97; estimators of Saltelli et al., Comput Phys
Commun 181 (2010) 259-270, as ``SALib.analyze.sobol.analyze`` applies them): the first-order index
S1_i = V[E(Y | X_i)] / V(Y) (the share of the variance that key i explains alone) and the total
index ST_i = E[V(Y | X_~i)] / V(Y) (its share including every interaction; ST_i - S1_i is the part
through interactions), each with a bootstrap confidence interval at ``CONF_LEVEL`` over the base
samples (``NUM_RESAMPLES`` resamples, seeded by the study's seed + 1: SALib takes seed 0 for
"unseeded"). :func:`sobol_indices` runs SALib's own estimator functions with exactly the
normalisation, resampling and confidence rule of ``analyze(problem, Y, calc_second_order=True,
...)`` for S1, S1_conf, ST and ST_conf (the test suite checks the numbers are equal, to rounding in
the intervals, which it computes for several keys per call) but without its second-order bootstrap,
which costs k (k - 1) / 2 further estimators per outcome and is not reported.

Holes: only ``done`` cases have outcome values (as in ``cgfem power``); a case that is not done
(no_steady_state, failed, or not finished), or a done case without a finite value of the outcome,
is a hole. The estimator needs every row of a base sample's block, so for each outcome the base
samples with a hole are dropped with all their 2k + 2 rows: the indices come from the N' < N
complete base samples, still a valid estimator; ``n_missing`` is the number of rows dropped,
``n_cases`` the number used, and the note says how many holes of which status caused it and that
holes which depend on the inputs (e.g. every low-k0 case without a steady state) bias the
indices. With fewer than ``MIN_BASE_SAMPLES`` complete base samples the indices are not computed.
An outcome that does not vary (variance below ``CONSTANT_RTOL`` times its mean square, e.g. a
day-0 composition when only growth rates vary) has no variance to apportion: empty indices and a
note. Nothing is dropped silently: every outcome has one row per key, with its note.
"""

from __future__ import annotations

import fnmatch
import math
import warnings
from pathlib import Path

import numpy as np

from cgfem.errors import InputError

__all__ = ["CONF_LEVEL", "KEY_OUTCOMES", "NUM_RESAMPLES", "SENSITIVITY_COLUMNS", "key_label", "key_outcome_rows", "outcome_indices",
           "run_sensitivity", "saltelli_problems", "saltelli_record", "sensitivity_table", "sobol_indices"]

SENSITIVITY_COLUMNS = ["outcome", "day", "key", "S1", "S1_conf", "ST", "ST_conf", "n_cases", "n_missing", "note"]
NUM_RESAMPLES = 1000
CONF_LEVEL = 0.95
CONSTANT_RTOL = 1e-12
MIN_BASE_SAMPLES = 2
BOOTSTRAP_CHUNK = 4_000_000        # values per bootstrap array (32 MB): keys per estimator call
NOT_FINISHED = "not finished"

KEY_OUTCOMES = [  # the figure's panels, on the last day each outcome has
    ("slices.total.gag_per_wwi", "GAG/WWI, whole disk (mg/mg)"),
    ("slices.total.col_per_wwi", "COL/WWI, whole disk (mg/mg)"),
    ("slices.total.H_A_30_MPa", "H_A at 30 % strain, whole disk (MPa)"),
    ("release.diameter_mm", "released diameter (mm)"),
    ("release.edge_lift_um", "edge lift after release (um)"),
]


# ----------------------------------------------------------------------------------------- the design
def rows_per_base_sample(n_keys: int) -> int:
    """2k + 2: A, AB^1..AB^k, BA^1..BA^k, B."""
    return 2 * n_keys + 2


def saltelli_problems(spec) -> list[str]:
    """One-line problems of a ``design: saltelli`` study spec (besides the checks of every design)."""
    problems = []
    n = spec.samples
    if n is not None and (n < 2 or n & (n - 1)):
        problems.append(f"samples: expected a power of 2 >= 2 for design saltelli (N base samples of the "
                        f"Sobol' sequence, N (2k + 2) cases for k keys), got {n}")
    why = "(Sobol' indices decompose the variance of independent inputs)"
    if spec.correlation:
        problems.append(f"correlation: expected no correlation with design saltelli {why}, got "
                        f"{len(spec.correlation)} entries")
    for i, e in enumerate(spec.vary):
        if e.values is not None:
            problems.append(f"vary[{i}].values: expected a distribution with design saltelli {why}; a grid "
                            f"axis is not a random input (run one study per grid value), got a grid axis for "
                            f"{e.key!r}")
        if e.from_fit is not None:
            problems.append(f"vary[{i}].from_fit: expected no from_fit with design saltelli {why}; a fit's keys "
                            f"are drawn jointly, got {e.from_fit!r}")
    return problems


def saltelli_record(spec) -> dict:
    """The design as study.resolved.yaml records it (the analysis reads the keys and N from it)."""
    from importlib.metadata import version

    keys = [e.key for e in spec.vary if e.distribution is not None]
    return {"base_samples": spec.samples, "keys": keys, "rows_per_base_sample": rows_per_base_sample(len(keys)),
            "row_order": "SALib: per base sample A, AB_1..AB_k, BA_1..BA_k, B",
            "sampler": f"SALib {version('SALib')} SALib.sample.sobol.sample(calc_second_order=True, scramble=True, "
                       f"seed=seed) + 2^-31"}


# ----------------------------------------------------------------------------------------- the indices
def sobol_indices(Y: np.ndarray, n_keys: int, seed: int, num_resamples: int = NUM_RESAMPLES,
                  conf_level: float = CONF_LEVEL) -> dict[str, np.ndarray]:
    """S1, S1_conf, ST, ST_conf (arrays of n_keys) of outputs `Y` in SALib's Saltelli row order.

    The S1/ST part of ``SALib.analyze.sobol.analyze(problem, Y, calc_second_order=True,
    num_resamples, conf_level, seed)``, step by step with SALib's functions (the same numbers; the
    intervals to rounding), without the second-order indices. `seed` must be >= 1 (SALib does not
    seed its bootstrap for 0). Non-finite confidence values (a resample without variance) are NaN."""
    from scipy.stats import norm
    from SALib.analyze.sobol import first_order, separate_output_values, total_order

    if seed < 1:
        raise ValueError("seed: expected >= 1 (SALib leaves its bootstrap unseeded for 0)")
    Y = np.asarray(Y, dtype=float)
    step = rows_per_base_sample(n_keys)
    if Y.size % step or Y.size == 0:
        raise ValueError(f"Y: expected N (2k + 2) = N x {step} values, got {Y.size}")
    N = Y.size // step
    Y = (Y - Y.mean()) / Y.std()
    A, B, AB, _ = separate_output_values(Y, n_keys, N, True)
    r = np.random.default_rng(seed).integers(N, size=(N, num_resamples))
    Z = norm.ppf(0.5 + conf_level / 2)
    out = {k: np.zeros(n_keys) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    for j in range(n_keys):
        out["S1"][j] = first_order(A, AB[:, j], B)
        out["ST"][j] = total_order(A, AB[:, j], B)
    # the bootstrap: resample r of the base samples; several keys per call of SALib's estimators
    # (shape (N, resamples, keys): the same sums as one call per key, at a fraction of the cost)
    Ar, Br = A[r][..., None], B[r][..., None]
    if np.ptp(np.r_[Ar, Br]) != 0.0:
        per_call = max(1, BOOTSTRAP_CHUNK // max(1, N * num_resamples))
        with np.errstate(divide="ignore", invalid="ignore"):
            for j0 in range(0, n_keys, per_call):
                js = slice(j0, min(n_keys, j0 + per_call))
                ABr = AB[:, js][r]
                out["S1_conf"][js] = Z * first_order(Ar, ABr, Br).std(axis=0, ddof=1)
                out["ST_conf"][js] = Z * total_order(Ar, ABr, Br).std(axis=0, ddof=1)
    for k in ("S1_conf", "ST_conf"):
        out[k][~np.isfinite(out[k])] = np.nan
    return out


def _count_text(counts: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def outcome_indices(values: np.ndarray, status: np.ndarray, n_keys: int, seed: int,
                    num_resamples: int = NUM_RESAMPLES) -> tuple[dict | None, int, int, str]:
    """(indices or None, n_cases, n_missing, note) of one outcome.

    `values` and `status` are per row of the Saltelli matrix (N (2k + 2) rows, SALib order); rows
    whose status is not 'done' or whose value is not finite are holes (see the module doc)."""
    step = rows_per_base_sample(n_keys)
    values = np.asarray(values, dtype=float)
    n_rows = values.size
    N = n_rows // step
    done = np.asarray(status) == "done"
    ok = done & np.isfinite(values)
    complete = ok.reshape(N, step).all(axis=1)
    n_used = int(complete.sum())
    n_cases, n_missing = n_used * step, (N - n_used) * step
    notes = []
    if n_used < N:
        holes = ~ok
        counts: dict[str, int] = {}
        for s in np.asarray(status)[holes & ~done]:
            counts[str(s)] = counts.get(str(s), 0) + 1
        no_value = int((holes & done).sum())
        if no_value:
            counts["done without a value"] = no_value
        what = f"{int(holes.sum())} cases without a value ({_count_text(counts)})"
        if n_used < MIN_BASE_SAMPLES:
            return None, n_cases, n_missing, (f"{what}: only {n_used} of {N} base samples complete, indices not "
                                              f"computed (need >= {MIN_BASE_SAMPLES})")
        notes.append(f"{what}: {N - n_used} of {N} base samples dropped with all their {step} rows, indices from "
                     f"the other {n_used}; biased if the holes depend on the inputs (e.g. all at low k0)")
    Y = values.reshape(N, step)[complete].ravel()
    mean_sq = float(np.mean(Y ** 2))
    if float(np.var(Y)) <= CONSTANT_RTOL * mean_sq or np.ptp(Y) == 0:
        notes.append(f"does not vary across the {n_cases} cases (variance <= {CONSTANT_RTOL:g} x mean square): "
                     f"no variance to apportion, indices not computed")
        return None, n_cases, n_missing, "; ".join(notes)
    a_b = Y.reshape(n_used, step)[:, [0, step - 1]]            # the A and B rows
    if float(np.var(a_b)) <= CONSTANT_RTOL * float(np.mean(a_b ** 2)) or np.ptp(a_b) == 0:
        notes.append("does not vary across the A and B rows (the estimators' variance), only on cross-sampled "
                     "rows: indices not computed")
        return None, n_cases, n_missing, "; ".join(notes)
    from SALib.analyze.sobol import CONST_RESULT_MSG

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = sobol_indices(Y, n_keys, seed, num_resamples)
    if any(CONST_RESULT_MSG in str(w.message) for w in caught) or not all(
            np.isfinite(res[k]).all() for k in ("S1_conf", "ST_conf")):
        notes.append("some bootstrap resamples have no variance: confidence intervals not computed where empty")
    return res, n_cases, n_missing, "; ".join(notes)


# ----------------------------------------------------------------------------------------- the table
def _read_study(study_dir: Path):
    """(all rows of study.csv, the resolved spec, sampled keys, N) of a Saltelli study folder."""
    import pandas as pd

    from cgfem.study.power_run import load_study_table

    _, spec = load_study_table(study_dir)          # the same checks and messages as cgfem power
    resolved = Path(study_dir) / "study.resolved.yaml"
    if not isinstance(spec, dict):
        raise InputError(f"{resolved}: expected the mapping written by 'cgfem study', got {type(spec).__name__}")
    design = spec.get("design")
    if design != "saltelli":
        raise InputError(f"{study_dir}: expected a study of design saltelli (Sobol' indices need its sample "
                         f"matrix), got design {design} (cgfem power analyses it)")
    rec = spec.get("saltelli") or {}
    keys, N, n_cases = rec.get("keys"), rec.get("base_samples"), spec.get("cases")
    if (not isinstance(keys, list) or not keys or not isinstance(N, int) or not isinstance(n_cases, int)
            or n_cases != N * rows_per_base_sample(len(keys))):
        raise InputError(f"{resolved}: expected saltelli.keys, saltelli.base_samples = N and cases = N (2k + 2), "
                         f"got keys {keys!r}, N {N!r}, cases {n_cases!r}")
    df = pd.read_csv(Path(study_dir) / "study.csv")
    if "case" not in df.columns:
        raise InputError(f"{Path(study_dir) / 'study.csv'}: expected a case column, got "
                         f"{', '.join(map(str, df.columns[:5]))} ...")
    return df, spec, keys, N


def _row_index(df, n_rows: int, csv: Path) -> np.ndarray:
    idx = []
    for name in df["case"]:
        head, _, num = str(name).partition("_")
        if head != "case" or not num.isdigit() or int(num) >= n_rows:
            raise InputError(f"{csv}: expected case names case_0000 .. case_{n_rows - 1:04d}, got {name!r}")
        idx.append(int(num))
    if len(set(idx)) != len(idx):
        raise InputError(f"{csv}: expected each case once, got a repeated case name")
    return np.asarray(idx, dtype=int)


def sensitivity_table(df, keys: list[str], n_base: int, seed: int, patterns=(), num_resamples: int = NUM_RESAMPLES,
                      csv: Path = Path("study.csv")):
    """sensitivity.csv rows from the rows of study.csv of a Saltelli study with sampled `keys`."""
    import pandas as pd

    from cgfem.study.outcomes import order_outcome_columns, split_outcome

    n_rows = n_base * rows_per_base_sample(len(keys))
    idx = _row_index(df, n_rows, csv)
    status = np.full(n_rows, NOT_FINISHED, dtype=object)
    status[idx] = df["status"].astype(str).to_numpy()
    columns = order_outcome_columns([c for c in df.columns if split_outcome(c)])
    chosen = [c for c in columns if not patterns or any(fnmatch.fnmatchcase(split_outcome(c)[1], p) for p in patterns)]
    for p in patterns:
        if not any(fnmatch.fnmatchcase(split_outcome(c)[1], p) for c in columns):
            raise InputError(f"--outcome {p}: expected a pattern matching an outcome of {csv} without its day<d>. "
                             f"prefix (e.g. slices.total.gag_per_wwi or 'release.*'), got no match")
    if not chosen:
        raise InputError(f"{csv}: expected outcome columns day<d>.<name>, got none (no case finished?)")
    rows = []
    for c in chosen:
        day, outcome = split_outcome(c)
        values = np.full(n_rows, np.nan)
        values[idx] = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        res, n_cases, n_missing, note = outcome_indices(values, status, len(keys), seed, num_resamples)
        for j, key in enumerate(keys):
            got = {k: float(res[k][j]) for k in ("S1", "S1_conf", "ST", "ST_conf")} if res else {}
            rows.append({"outcome": outcome, "day": day, "key": key, **got, "n_cases": n_cases,
                         "n_missing": n_missing, "note": note})
    return pd.DataFrame(rows, columns=SENSITIVITY_COLUMNS)


def run_sensitivity(study_dir: Path, patterns=(), out_dir: Path | None = None, figures: bool = True,
                    num_resamples: int = NUM_RESAMPLES):
    """sensitivity.csv (+ sensitivity.png) for a Saltelli study folder; nothing is written on bad input."""
    study_dir = Path(study_dir)
    for p in patterns:
        if not str(p).strip():
            raise InputError(f"--outcome {p!r}: expected a glob pattern on the outcome name, e.g. "
                             f"slices.total.gag_per_wwi, got an empty pattern")
    out_dir = Path(out_dir) if out_dir is not None else study_dir
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: expected a folder, got an existing file")
    df, spec, keys, N = _read_study(study_dir)
    seed = int(spec.get("seed", 0)) + 1
    table = sensitivity_table(df, keys, N, seed, patterns, num_resamples, study_dir / "study.csv")
    out_dir.mkdir(parents=True, exist_ok=True)
    from cgfem.io.atomic import atomic_path

    path = out_dir / "sensitivity.csv"
    with atomic_path(path) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    figs = []
    if figures:
        fig = plot_sensitivity(table, out_dir / "sensitivity.png", N)
        figs = [fig] if fig else []
    return table, path, figs


# ----------------------------------------------------------------------------------------- the figure
_CONSTITUENT = {"gag": "GAG", "col": "COL", "water": "water", "other": "other"}
_SECTION = {"pg": "PG", "col": "COL", "permeability": "permeability"}


def key_label(key: str) -> str:
    """A readable name of a dotted config key (its unit stays in the name)."""
    parts = key.split(".")
    if parts[:2] == ["specimen", "composition"] and len(parts) == 4:
        return f"{_CONSTITUENT.get(parts[2], parts[2])} {parts[3].replace('_', ' ')} (-)"
    if parts[:3] == ["protocol", "growth", "rates_percent_per_day"] and len(parts) == 5:
        return f"{parts[3]} {parts[4].upper()} growth rate (%/day)"
    if parts[0] == "material" and len(parts) == 3:
        return f"{_SECTION.get(parts[1], parts[1])} {parts[2]}"
    return ".".join(parts[-2:])


def key_outcome_rows(table):
    """[(label, day, rows)] of the key outcomes on the last day each has in `table`."""
    out = []
    for outcome, label in KEY_OUTCOMES:
        g = table[table["outcome"] == outcome]
        if len(g):
            day = int(g["day"].max())
            out.append((label, day, g[g["day"] == day]))
    return out


def plot_sensitivity(table, path: Path, n_base: int) -> Path | None:
    """ST (with S1) per key, bars with their confidence intervals, one panel per key outcome."""
    panels = key_outcome_rows(table)
    if not panels:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(dict.fromkeys(panels[0][2]["key"]))
    labels = [key_label(k) for k in keys]
    ncol = min(3, len(panels))
    nrow = math.ceil(len(panels) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 0.34 * len(keys) * nrow + 1.6 * nrow), squeeze=False)
    y = np.arange(len(keys))
    for n, (ax, (label, day, g)) in enumerate(zip(axes.flat, panels)):
        g = g.set_index("key").reindex(keys)
        ax.set_title(f"{label}, day {day}", fontsize=9)
        ax.set_yticks(y, labels if n % ncol == 0 else [""] * len(keys), fontsize=7)
        ax.invert_yaxis()
        ax.set_xlabel("Sobol' index: share of the outcome's variance (-)", fontsize=8)
        if g["ST"].isna().all():
            note = str(g["note"].iloc[0])
            ax.text(0.5, 0.5, "\n".join(note[i:i + 45] for i in range(0, min(len(note), 225), 45)),
                    transform=ax.transAxes, ha="center", va="center", fontsize=7)
            ax.set_xlim(0, 1)
            continue
        err = lambda c: np.nan_to_num(g[c].to_numpy(dtype=float))
        ax.barh(y - 0.2, g["ST"], 0.4, xerr=err("ST_conf"), color="tab:blue", ecolor="k", capsize=2,
                error_kw={"lw": 0.7}, label="ST total (alone + interactions)")
        ax.barh(y + 0.2, g["S1"], 0.4, xerr=err("S1_conf"), color="tab:orange", ecolor="k", capsize=2,
                error_kw={"lw": 0.7}, label="S1 first order (alone)")
        ax.axvline(0, color="k", lw=0.6)
        lo = np.nanmin(np.r_[g["S1"] - err("S1_conf"), g["ST"] - err("ST_conf")])
        hi = np.nanmax(np.r_[g["S1"] + err("S1_conf"), g["ST"] + err("ST_conf")])
        ax.set_xlim(min(-0.05, float(lo) - 0.02), max(1.05, float(hi) + 0.02))
        ax.grid(True, axis="x", alpha=0.3)
        if n == 0:
            ax.legend(fontsize=7, loc="lower right")
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    n_cases = int(panels[0][2]["n_cases"].iloc[0] + panels[0][2]["n_missing"].iloc[0])
    fig.suptitle(f"Sobol' indices with {CONF_LEVEL:.0%} bootstrap intervals (N = {n_base} base samples, "
                 f"{n_cases} cases; SALib, Saltelli et al. 2010)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
