"""Specimens per group needed to detect the predicted differences (`cgfem power`): the tests and the table.

The test assumed: a **two-sided, two-sample Student t-test with pooled variance and equal group
sizes n** (independent specimens in each group, e.g. day-0 controls vs day-d grown specimens; the
biochemical and CC tests are destructive). With group means mu_a, mu_b and SDs s_a, s_b (the
Monte Carlo spread of the model outcome across specimens combined with the measurement error,
s^2 = s_model^2 + s_meas^2), the statistic has df = 2n - 2 and noncentrality
ncp = |mu_b - mu_a| / sqrt((s_a^2 + s_b^2) / n); the power is
P(|T| > t_{1-alpha/2, df}) for T ~ noncentral t(df, ncp) (scipy.stats.nct), and n is the
smallest n >= 2 whose power reaches the target. For s_a = s_b this is the exact power of the
test; for unequal SDs it is the usual pooled approximation (equal n keeps it close).
The drain-vs-supply comparison is given twice: ``drain_vs_supply`` with the same unpaired test,
and ``drain_vs_supply_paired``, the paired t-test of the within-specimen differences D - S
(df = n - 1, ncp = |mean(D - S)| sqrt(n) / sd(D - S)), since both slices come from the same
disk: specimen-to-specimen variability then cancels. A daily bioreactor measure (the pressure drop)
is read on the same disk every day: ``day_vs_day0_paired`` is the paired t-test of its within-disk
differences day d - day 0 (df = n - 1; SD of the differences over the cases, each reading with its
own measurement error: sd^2 = var(x_d - x_0) + 2 s_meas^2).

Pilot spreads (``cgfem power --pilot PILOT.csv``, :class:`PilotSpreads` from
:class:`cgfem.fit.pilot.Pilot`): for an outcome the pilot measured, the group SD on any day is
CV_p x that day's model mean (the pilot's values already contain the assay error: no measurement
SD is added; on a day the pilot measured with a mean indistinguishable from zero, that day's pilot
SD; for an outcome whose every pilot day has such a mean, no CV exists and its pooled SD applies on
every day), ``sd_source`` = pilot, ``cv_pilot`` and ``df_pilot`` its pooled CV (empty where an SD
applies) and degrees of freedom (of group b's outcome; a drain-vs-supply row takes slice S's own CV
for group a). Paired rows take the SD of within-disk differences from the pilot where it has them
(D - S, day d - day 0, pooled over the pilot's days). ``n_upper`` uses the one-sided 80 % upper confidence limit of the SD,
CV_p sqrt(df / chi2_{0.20, df}) with chi2_{0.20, df} the 20th percentile (Browne, J Appl Stat 22
(1995) 1001-1009). For a parameter-uncertainty study (``kind: parameter_uncertainty``: every case
one plausible parameter set drawn from a fit), ``assurance`` is the mean over the done cases of the
power at ``n_per_group``, each case with its own two means and SDs CV_p x those means, and
``n_assurance`` the smallest n in 2..n_max whose assurance reaches the target power (O'Hagan &
Stevens, Med Decis Making 21 (2001) 219-230). For any other study (its cases are specimens, not
parameter sets) and for outcomes without pilot spreads both are empty.
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass
import numpy as np

from cgfem.errors import InputError
from cgfem.study.outcomes import split_outcome

__all__ = ["DEFAULT_MEASUREMENT_SD", "KEY_OUTCOMES", "POWER_COLUMNS", "PilotSpreads", "PowerOptions", "assurance",
           "measurement_sd", "n_assurance", "n_paired", "n_per_group", "power_paired", "power_table",
           "power_two_sample", "sd_upper", "sd_value"]

TEST = "two-sided two-sample Student t-test, pooled variance, equal n (noncentral t)"
TEST_PAIRED = "two-sided paired t-test of within-specimen D - S differences, n specimens (noncentral t)"
TEST_PAIRED_DAYS = "two-sided paired t-test of within-specimen day d - day 0 differences, n specimens (noncentral t)"
UPPER_PERCENTILE = 0.20      # chi2_{0.20, df}: the one-sided 80 % upper confidence limit of an SD

# Measurement error SDs per measure (first matching pattern wins; user values come first). A number
# is in the outcome's unit, "P%" is P percent of the group-a mean. Conservative choices, see docs/guide-study.md.
DEFAULT_MEASUREMENT_SD: list[tuple[str, float | str]] = [
    ("release.edge_lift_um", 10.0),        # optical edge-lift measurement, um
    ("release.height_mm", 0.01),           # current-sensing micrometer / optical height, mm
    ("release.cc_height_mm", 0.01),
    ("release.diameter_mm", 0.02),         # optical diameter, mm
    ("*ww*_mg", "2%"),                     # wet weights (blotting)
    ("*gag*", "5%"),                       # DMMB assay (GAG mass, content, concentration)
    ("*col*", "5%"),                       # hydroxyproline assay (COL)
    ("*phi_pg", "5%"), ("*phi_col", "5%"),
    ("slices.*.H_A_*", "10%"),             # confined-compression moduli
    ("slices.*.k0_*", "20%"),              # permeability from CC
    ("slices.*.M", "10%"),
    ("slices.*.void_ratio_ref", "5%"),
    ("daily.pressure_drop_MPa", "2%"),     # pressure transducer on the supply side
    ("daily.*", 0.0),                      # model-internal quantities (not measured)
]

POWER_COLUMNS = ["outcome", "comparison", "day", "grid_point", "group_a", "group_b", "n_cases_a", "n_cases_b",
                 "mean_a", "mean_b", "effect", "effect_percent", "sd_a", "sd_b", "measurement_sd",
                 "sd_diff", "alpha", "power", "n_per_group", "first_day_n_within_max", "test",
                 "sd_source", "cv_pilot", "df_pilot", "n_upper", "assurance", "n_assurance"]

KEY_OUTCOMES = [  # the figures: (outcome, comparison, label)
    ("slices.total.gag_per_wwi", "day_vs_day0", "GAG/WWI (mg/mg), day d vs 0"),
    ("slices.total.col_per_wwi", "day_vs_day0", "COL/WWI (mg/mg), day d vs 0"),
    ("slices.total.H_A_30_MPa", "day_vs_day0", "H_A at 30 % (MPa), day d vs 0"),
    ("release.edge_lift_um", "day_vs_day0", "edge lift (um), day d vs 0"),
    ("slices.D.gag_per_wwi", "drain_vs_supply", "GAG/WWI (mg/mg), slice D vs S"),
    ("slices.D.col_per_wwi", "drain_vs_supply", "COL/WWI (mg/mg), slice D vs S"),
    ("slices.D.H_A_30_MPa", "drain_vs_supply", "H_A at 30 % (MPa), slice D vs S"),
    ("release.edge_lift_um", "between_studies", "edge lift (um), study A vs B"),
]


# ----------------------------------------------------------------------------------------- the test
def power_two_sample(n, delta: float, sd_a: float, sd_b: float, alpha: float):
    """Power of the two-sided pooled two-sample t-test with n per group (array n allowed)."""
    from scipy import stats

    n = np.asarray(n, dtype=float)
    df = 2 * n - 2
    ncp = abs(delta) / np.sqrt((sd_a ** 2 + sd_b ** 2) / n)
    tc = stats.t.ppf(1 - alpha / 2, df)
    # the lower rejection tail is negligible for large ncp, where scipy's nct.cdf can return NaN
    return stats.nct.sf(tc, df, ncp) + np.nan_to_num(stats.nct.cdf(-tc, df, ncp), nan=0.0)


def power_paired(n, delta: float, sd_diff: float, alpha: float):
    """Power of the two-sided paired t-test (one-sample t-test of the n within-specimen differences)."""
    from scipy import stats

    n = np.asarray(n, dtype=float)
    df = n - 1
    ncp = abs(delta) / (sd_diff / np.sqrt(n))
    tc = stats.t.ppf(1 - alpha / 2, df)
    return stats.nct.sf(tc, df, ncp) + np.nan_to_num(stats.nct.cdf(-tc, df, ncp), nan=0.0)


def n_paired(delta: float, sd_diff: float, alpha: float = 0.05, power: float = 0.8, n_max: int = 30) -> int | None:
    """Smallest number of specimens (pairs) in 2..n_max for the paired test, or None."""
    if not all(map(math.isfinite, (delta, sd_diff))) or delta == 0:
        return None
    if sd_diff == 0:
        return 2
    n = np.arange(2, int(n_max) + 1)
    ok = np.nonzero(power_paired(n, delta, sd_diff, alpha) >= power)[0]
    return int(n[ok[0]]) if ok.size else None


def n_per_group(delta: float, sd_a: float, sd_b: float, alpha: float = 0.05, power: float = 0.8,
                n_max: int = 30) -> int | None:
    """Smallest n in 2..n_max with power >= target, or None (not reachable within n_max)."""
    if not all(map(math.isfinite, (delta, sd_a, sd_b))) or delta == 0:
        return None
    if sd_a == 0 and sd_b == 0:
        return 2
    n = np.arange(2, int(n_max) + 1)
    ok = np.nonzero(power_two_sample(n, delta, sd_a, sd_b, alpha) >= power)[0]
    return int(n[ok[0]]) if ok.size else None


def sd_upper(sd: float, df: int, percentile: float = UPPER_PERCENTILE) -> float:
    """The one-sided upper confidence limit sd sqrt(df / chi2_{percentile, df}) of an SD (or CV)
    estimated with df degrees of freedom (80 % for the 20th percentile; Browne 1995)."""
    from scipy import stats

    return float(sd * math.sqrt(df / stats.chi2.ppf(percentile, df)))


def assurance(n, delta, sd_a, sd_b, alpha: float, paired: bool = False):
    """The mean power over cases (arrays `delta`, `sd_a`, `sd_b`; `sd_b` unused when paired, where
    `sd_a` is the SD of the differences) at n specimens per group; an array `n` gives one assurance
    per n."""
    delta = np.atleast_1d(np.asarray(delta, dtype=float))
    sd_a = np.broadcast_to(np.asarray(sd_a, dtype=float), delta.shape)
    sd_b = np.broadcast_to(np.asarray(sd_b, dtype=float), delta.shape)
    scalar = np.ndim(n) == 0
    nn = np.atleast_1d(np.asarray(n, dtype=float))[:, None]          # (n values, cases)
    scale = sd_a if paired else np.hypot(sd_a, sd_b)
    with np.errstate(divide="ignore", invalid="ignore"):
        pw = (power_paired(nn, delta, sd_a, alpha) if paired else power_two_sample(nn, delta, sd_a, sd_b, alpha))
    pw = np.where(scale > 0, pw, np.where(delta != 0, 1.0, alpha))    # no spread: certain unless no effect
    out = np.mean(pw, axis=1)
    return float(out[0]) if scalar else out


def n_assurance(delta, sd_a, sd_b, alpha: float = 0.05, power: float = 0.8, n_max: int = 30,
                paired: bool = False) -> int | None:
    """The smallest n in 2..n_max whose assurance reaches `power`, or None."""
    n = np.arange(2, int(n_max) + 1)
    ok = np.flatnonzero(assurance(n, delta, sd_a, sd_b, alpha, paired) >= power)
    return int(n[ok[0]]) if ok.size else None


@dataclass
class PilotSpreads:
    """What `cgfem power --pilot` takes from a pilot (:class:`cgfem.fit.pilot.Pilot`): per outcome
    (no day prefix) its pooled CV, df and the SDs (with their df) of days with a zero mean; per
    (comparison, outcome) the pooled SD and df of within-disk differences."""
    cv: dict              # outcome -> (cv, df, {day: (sd, df)})
    paired: dict          # (drain_vs_supply | day_vs_day0, outcome) -> (sd, df)

    @classmethod
    def from_pilot(cls, pilot) -> "PilotSpreads":
        cv = {}
        for p in pilot.pooled().values():
            zero = {d: (sd, pilot.groups[(p.table, p.measure, p.slice, d)].n - 1)
                    for d, sd in p.zero_mean_days.items()}
            if math.isfinite(p.cv) or zero:
                cv[p.outcome] = (p.cv, p.df, zero)
        return cls(cv, {key: (q.sd, q.df) for key, q in pilot.paired().items()})

    def spread(self, outcome: str, day: int):
        """(kind, value, df) of `outcome` on `day`: ("cv", CV_p, df), ("sd", SD, df) for a pilot day
        whose mean is zero, or, for an outcome without any day of nonzero mean, ("sd", the pooled SD
        of its days, their df); None without pilot spread."""
        if outcome not in self.cv:
            return None
        cv, df, zero = self.cv[outcome]
        if math.isfinite(cv):
            return ("sd", *zero[day]) if day in zero else ("cv", cv, df)
        dfs = sum(d for _, d in zero.values())
        return "sd", math.sqrt(sum(d * sd ** 2 for sd, d in zero.values()) / dfs), dfs

    def sd(self, outcome: str, day: int, mean, upper: bool = False):
        """The group SD of `outcome` on `day` at model mean(s) `mean` (None: no pilot spread);
        `upper`: with the one-sided 80 % upper confidence limit of the CV or SD."""
        sp = self.spread(outcome, day)
        if sp is None:
            return None
        kind, v, df = sp
        v = sd_upper(v, df) if upper else v
        m = np.asarray(mean, dtype=float)
        return v * np.abs(m) if kind == "cv" else np.full_like(m, v)


# ----------------------------------------------------------------------------------------- inputs
def measurement_sd(outcome: str, mean_a: float, user: dict | None = None) -> float:
    """Measurement error SD of `outcome` (no day prefix) in its unit, from `user` then the defaults."""
    rules = list((user or {}).items()) + DEFAULT_MEASUREMENT_SD
    for pattern, value in rules:
        if fnmatch.fnmatchcase(outcome, pattern):
            return sd_value(value, mean_a, pattern)
    return 0.0


def sd_value(value, mean_a: float, pattern: str) -> float:
    if isinstance(value, str):
        text = value.strip()
        if not text.endswith("%"):
            raise InputError(f"measurement_sd.{pattern}: expected a number or 'P%', got {value!r}")
        try:
            pct = float(text[:-1])
        except ValueError:
            raise InputError(f"measurement_sd.{pattern}: expected a number or 'P%', got {value!r}") from None
        if pct < 0:
            raise InputError(f"measurement_sd.{pattern}: expected a percentage >= 0, got {value!r}")
        return abs(mean_a) * pct / 100
    if not isinstance(value, (int, float)) or isinstance(value, bool) or value < 0:
        raise InputError(f"measurement_sd.{pattern}: expected a number >= 0, got {value!r}")
    return float(value)


def _outcomes(df) -> dict[tuple[int, str], np.ndarray]:
    out = {}
    for c in df.columns:
        sp = split_outcome(c)
        if sp is None:
            continue
        v = np.asarray(df[c], dtype=float) if df[c].dtype.kind in "fiu" else None
        if v is not None:
            out[sp] = v[np.isfinite(v)]
    return out


# ----------------------------------------------------------------------------------------- the table
@dataclass
class PowerOptions:
    alpha: float = 0.05
    power: float = 0.8
    n_max: int = 30
    measurement_sd: dict | None = None
    pilot: PilotSpreads | None = None
    uncertainty: bool = False          # a parameter-uncertainty study: assurance and n_assurance


def _pilot_row(r: dict, outcome_a: str, day_a: int, outcome: str, day: int, pairs, opt: PowerOptions) -> None:
    """Replace the SDs, n and the pilot columns of an unpaired row `r` by the pilot's where it has
    both groups' spreads; `pairs`: (values a, values b) of the same cases (for the assurance) or None."""
    pl = opt.pilot
    sa, sb = pl.sd(outcome_a, day_a, r["mean_a"]), pl.sd(outcome, day, r["mean_b"])
    if sa is None or sb is None:
        return
    ua, ub = pl.sd(outcome_a, day_a, r["mean_a"], True), pl.sd(outcome, day, r["mean_b"], True)
    kind, v, df = pl.spread(outcome, day)
    delta = r["effect"]
    n = n_per_group(delta, float(sa), float(sb), opt.alpha, opt.power, opt.n_max)
    r.update({"sd_a": float(sa), "sd_b": float(sb), "measurement_sd": 0.0, "n_per_group": n,
              "sd_source": "pilot", "cv_pilot": v if kind == "cv" else float("nan"), "df_pilot": df,
              "n_upper": n_per_group(delta, float(ua), float(ub), opt.alpha, opt.power, opt.n_max)})
    if opt.uncertainty and pairs is not None and len(pairs[0]):
        xa, xb = pairs
        da, db = pl.sd(outcome_a, day_a, xa), pl.sd(outcome, day, xb)
        r["assurance"] = assurance(n, xb - xa, da, db, opt.alpha) if n is not None else float("nan")
        r["n_assurance"] = n_assurance(xb - xa, da, db, opt.alpha, opt.power, opt.n_max)


def _row(outcome, comparison, day, ga, gb, a, b, opt: PowerOptions, grid_point: str = "", g=None,
         outcome_a: str | None = None, day_a: int | None = None):
    mean_a, mean_b = float(np.mean(a)), float(np.mean(b))
    sd_a = float(np.std(a, ddof=1)) if a.size > 1 else 0.0
    sd_b = float(np.std(b, ddof=1)) if b.size > 1 else 0.0
    meas = measurement_sd(outcome, mean_a, opt.measurement_sd)
    ta, tb = math.hypot(sd_a, meas), math.hypot(sd_b, meas)
    delta = mean_b - mean_a
    n = n_per_group(delta, ta, tb, opt.alpha, opt.power, opt.n_max)
    r = {"outcome": outcome, "comparison": comparison, "day": day, "grid_point": grid_point, "group_a": ga, "group_b": gb,
            "n_cases_a": int(a.size), "n_cases_b": int(b.size), "mean_a": mean_a, "mean_b": mean_b,
            "effect": delta,
            # relative to group a; empty where group a is zero (e.g. the edge lift of day-0 disks)
            "effect_percent": 100 * delta / mean_a if abs(mean_a) > 1e-9 * abs(mean_b) else float("nan"),
            "sd_a": sd_a, "sd_b": sd_b, "measurement_sd": meas, "sd_diff": None, "alpha": opt.alpha, "power": opt.power,
            "n_per_group": n, "first_day_n_within_max": None, "test": TEST,
            "sd_source": "model", "cv_pilot": float("nan"), "df_pilot": None, "n_upper": None,
            "assurance": float("nan"), "n_assurance": None}
    if opt.pilot is not None:
        pairs = None
        if g is not None and ga in g.columns and gb in g.columns:
            both = g[[ga, gb]].apply(lambda c: np.asarray(c, dtype=float)).dropna()
            pairs = (both[ga].to_numpy(), both[gb].to_numpy())
        _pilot_row(r, outcome_a or outcome, day if day_a is None else day_a, outcome, day, pairs, opt)
    return r


def _paired_row(df, outcome, day, col, opt, label):
    """D vs S of the same specimens: the paired test on per-specimen differences. Each slice
    carries its own measurement error, so the difference gets sqrt(2) x the measurement SD."""
    return _paired(df, outcome, "drain_vs_supply_paired", day, f"day{day}.slices.S.{col}",
                   f"day{day}.slices.D.{col}", opt, label, TEST_PAIRED, ("drain_vs_supply", outcome))


def _paired(df, outcome, comparison, day, ca, cb, opt, label, test, pilot_key):
    """The paired row of columns ca (a) and cb (b) of the same cases: SD of the differences over the
    cases with each reading's measurement error, or the pilot's SD of within-disk differences."""
    if ca not in df.columns or cb not in df.columns:
        return None
    both = df[[ca, cb]].apply(lambda s: np.asarray(s, dtype=float)).dropna()
    if len(both) < 2:
        return None
    a, b = both[ca].to_numpy(), both[cb].to_numpy()
    pilot, opt_unpaired = opt.pilot, PowerOptions(opt.alpha, opt.power, opt.n_max, opt.measurement_sd)
    r = _row(outcome, comparison, day, ca, cb, a, b, opt_unpaired, label)
    sd_d = math.sqrt(float(np.var(b - a, ddof=1)) + 2 * r["measurement_sd"] ** 2)
    r.update({"sd_diff": float(np.std(b - a, ddof=1)), "test": test,
              "n_per_group": n_paired(r["effect"], sd_d, opt.alpha, opt.power, opt.n_max)})
    if pilot is not None and pilot_key in pilot.paired:
        sd, dfp = pilot.paired[pilot_key]
        n = n_paired(r["effect"], sd, opt.alpha, opt.power, opt.n_max)
        r.update({"sd_diff": sd, "measurement_sd": 0.0, "n_per_group": n, "sd_source": "pilot",
                  "df_pilot": dfp, "n_upper": n_paired(r["effect"], sd_upper(sd, dfp), opt.alpha, opt.power,
                                                       opt.n_max)})
        if opt.uncertainty:
            r["assurance"] = (assurance(n, b - a, sd, sd, opt.alpha, paired=True) if n is not None
                              else float("nan"))
            r["n_assurance"] = n_assurance(b - a, sd, sd, opt.alpha, opt.power, opt.n_max, paired=True)
    return r


def _grid_groups(df, grid_keys):
    """[(label, rows)] per grid point ('' and all rows without grid axes)."""
    keys = [k for k in grid_keys if k in df.columns]
    if not keys or not len(df):
        return [("", df)]
    out = []
    for vals, g in df.groupby(keys, sort=True):
        vals = vals if isinstance(vals, tuple) else (vals,)
        out.append((" ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in zip(keys, vals)), g))
    return out


def power_table(df_a, df_b=None, opt: PowerOptions | None = None, grid_keys=(), grid_keys_b=()):
    """power.csv rows from the done rows of one study (and optionally a second one). With grid axes
    (`grid_keys`), every grid point is its own population (its sampled specimens)."""
    import pandas as pd

    opt = opt or PowerOptions()
    rows = []
    groups_a = _grid_groups(df_a, grid_keys)
    for label, g in groups_a:
        A = _outcomes(g)
        for (day, outcome), b in sorted(A.items()):
            if day > 0 and (0, outcome) in A and b.size and A[(0, outcome)].size:
                rows.append(_row(outcome, "day_vs_day0", day, f"day0.{outcome}", f"day{day}.{outcome}",
                                 A[(0, outcome)], b, opt, label, g, outcome, 0))
                if outcome.startswith("daily."):          # read on the same disk every day
                    pair = _paired(g, outcome, "day_vs_day0_paired", day, f"day0.{outcome}", f"day{day}.{outcome}",
                                   opt, label, TEST_PAIRED_DAYS, ("day_vs_day0", outcome))
                    if pair:
                        rows.append(pair)
            parts = outcome.split(".")
            if parts[0] == "slices" and len(parts) == 3 and parts[1] == "D" and (day, f"slices.S.{parts[2]}") in A:
                a = A[(day, f"slices.S.{parts[2]}")]
                if a.size and b.size:
                    rows.append(_row(outcome, "drain_vs_supply", day, f"day{day}.slices.S.{parts[2]}",
                                     f"day{day}.{outcome}", a, b, opt, label, g, f"slices.S.{parts[2]}", day))
                    pair = _paired_row(g, outcome, day, parts[2], opt, label)
                    if pair:
                        rows.append(pair)
    if df_b is not None:
        groups_b = dict(_grid_groups(df_b, grid_keys_b))
        pairs = ([(la, ga, groups_b[la]) for la, ga in groups_a if la in groups_b]
                 or [("", df_a, df_b)])
        for label, ga, gb in pairs:
            A, B = _outcomes(ga), _outcomes(gb)
            for (day, outcome), a in sorted(A.items()):
                b = B.get((day, outcome))
                if b is not None and a.size and b.size:
                    rows.append(_row(outcome, "between_studies", day, f"A:day{day}.{outcome}",
                                     f"B:day{day}.{outcome}", a, b, opt, label, None, outcome, day))
    table = pd.DataFrame(rows, columns=POWER_COLUMNS)
    if len(table):
        first = {}
        for key, g in table.groupby(["outcome", "comparison", "grid_point"], sort=False):
            ok = g[g["n_per_group"].notna()]
            first[key] = int(ok["day"].min()) if len(ok) else None
        table["first_day_n_within_max"] = [first[k] for k in zip(table["outcome"], table["comparison"],
                                                                  table["grid_point"])]
        table = table.sort_values(["comparison", "grid_point", "outcome", "day"], kind="stable").reset_index(drop=True)
        for col in ("n_per_group", "first_day_n_within_max", "df_pilot", "n_upper", "n_assurance"):
            table[col] = table[col].astype("Int64")
    return table
