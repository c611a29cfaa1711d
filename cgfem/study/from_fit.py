"""Parameter uncertainty from a fit: the study file's ``vary: [{from_fit: FIT_DIR}]``.

FIT_DIR (relative to the study file) is a `cgfem fit` output folder. Its identifiable keys are drawn
jointly from the normal distribution N(estimate, Cov) with the fit's estimates and the covariance
behind its ``standard_error`` column, Cov = (J^T J)^-1 with the data sd taken as known (fit.json
``covariance``; for a fit.json written before that entry, Cov = D R D from the ``standard_error``
column D and the ``correlation`` matrix R), not the chi-square-scaled one. The draws are truncated
to the keys' schema bounds (:func:`cgfem.config.keys.bounds`) by rejection: a draw with any key
outside is discarded and drawn again, so the accepted draws follow the truncated joint normal
exactly; the rejected fraction is stated in study.resolved.yaml and by the command. Keys the fit
reports as not identifiable are not drawn: every case keeps the fitted config's value
(config.fitted.yaml keeps the starting value, fit.json's ``initial``). Draws come from
``numpy.random.default_rng((seed, 1))``, a stream independent of the other sampled keys, in
batches: x = estimate + L z with z standard normal and L L^T = Cov (L from the symmetric
eigendecomposition, so a covariance of rank < k is allowed).

A study whose ``vary`` holds only ``from_fit`` is a parameter-uncertainty study: each case is one
plausible parameter set (study.resolved.yaml ``kind: parameter_uncertainty``; `cgfem power --pilot`
computes the assurance of such a study).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cgfem.config.keys import bounds, key_type, schema_field, unknown_key

__all__ = ["FitDraws", "MAX_DRAWS_FACTOR", "load_from_fit"]

MAX_DRAWS_FACTOR = 1000          # at most this many draws per accepted case (acceptance >= 0.1 %)
PSD_TOL = 1e-10                  # eigenvalues above -PSD_TOL x the largest count as >= 0
BATCH = 256


@dataclass
class FitDraws:
    folder: Path
    at: str                        # vary[i]
    keys: list                     # drawn (identifiable) keys
    mean: np.ndarray
    cov: np.ndarray
    fixed: dict                    # not identifiable key -> the fitted config's value
    lower: np.ndarray
    upper: np.ndarray
    lower_open: np.ndarray
    upper_open: np.ndarray
    covariance_source: str
    drawn: int = 0
    rejected: int = 0
    values: np.ndarray | None = field(default=None, repr=False)

    @property
    def rejected_fraction(self) -> float:
        return self.rejected / self.drawn if self.drawn else 0.0

    def inside_keys(self, x: np.ndarray) -> np.ndarray:
        """(rows, k) True where a key's value is inside its schema bounds."""
        lo = np.where(self.lower_open, x > self.lower, x >= self.lower)
        hi = np.where(self.upper_open, x < self.upper, x <= self.upper)
        return lo & hi

    def draw(self, n: int, seed: int) -> np.ndarray:
        """(n, k) accepted draws (module doc); ConfigError if the acceptance is below 1/MAX_DRAWS_FACTOR.
        Sets `drawn` (the draws up to the n-th accepted one) and `rejected`."""
        from cgfem.errors import ConfigError

        w, V = np.linalg.eigh(self.cov)
        L = V * np.sqrt(np.maximum(w, 0.0))
        rng = np.random.default_rng((seed, 1))
        parts, drawn, accepted = [], 0, 0
        while accepted < n:
            if drawn >= MAX_DRAWS_FACTOR * n:
                raise ConfigError(f"{self.at}.from_fit: expected a fit whose normal distribution puts some "
                                  f"probability inside the keys' schema bounds, got {accepted} of {drawn} draws "
                                  f"inside")
            x = self.mean + rng.standard_normal((BATCH, len(self.keys))) @ L.T
            idx = np.flatnonzero(np.all(self.inside_keys(x), axis=1))
            need = n - accepted
            if idx.size >= need:
                parts.append(x[idx[:need]])
                drawn += int(idx[need - 1]) + 1
                accepted = n
            else:
                parts.append(x[idx])
                drawn += BATCH
                accepted += idx.size
        self.values = np.concatenate(parts) if parts else np.empty((0, len(self.keys)))
        self.drawn, self.rejected = drawn, drawn - n
        return self.values

    def record(self) -> dict:
        """What study.resolved.yaml states about the draws."""
        return {"folder": str(self.folder), "keys": list(self.keys),
                "estimate": [float(v) for v in self.mean],
                "covariance": [[float(v) for v in row] for row in self.cov],
                "covariance_source": self.covariance_source,
                "not_drawn": {k: float(v) for k, v in self.fixed.items()},
                "truncation": "the keys' schema bounds, by rejection",
                "draws": int(self.drawn), "rejected": int(self.rejected),
                "rejected_fraction": float(self.rejected_fraction),
                "sampler": "numpy.random.default_rng((seed, 1)): estimate + L z, L L^T = covariance"}


def load_from_fit(folder: Path, at: str) -> tuple[FitDraws | None, list[str]]:
    """The draws of a ``from_fit`` entry (`at` = vary[i]) from the fit folder: (FitDraws, []) or
    (None, one-line problems)."""
    where = f"{at}.from_fit"
    path = Path(folder) / "fit.json"
    if not path.is_file():
        return None, [f"{where}: expected a cgfem fit folder with fit.json (relative to the study file), got "
                      f"{str(folder)!r} (no such file: {path})"]
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
        params = info["parameters"]
        keys = [str(p["key"]) for p in params]
        ident = [bool(p["identifiable"]) for p in params]
        est = [p["estimate"] for p in params]
        init = [float(p["initial"]) for p in params]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        return None, [f"{where}: expected the fit.json of cgfem fit, got {path} that cannot be read ({exc})"]
    problems = []
    for k in keys:
        msg = unknown_key(k)
        if msg:
            problems.append(f"{where}: expected keys of this cgfem version, got {msg}")
        elif schema_field(k) is None or key_type(k) not in ("float", "per_day"):
            problems.append(f"{where}: expected real-valued config keys, got {k!r}")
    if problems:
        return None, problems
    drawn = [i for i, ok in enumerate(ident) if ok]
    if not drawn:
        return None, [f"{where}: expected a fit with at least one identifiable key, got none in {path}"]
    try:
        cov_full, source = _covariance(info, params, keys)
        mean = np.array([float(est[i]) for i in drawn])
        cov = np.array([[float(cov_full[i][j]) for j in drawn] for i in drawn])
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        return None, [f"{where}: expected the estimates and covariance of the identifiable keys in {path}, got "
                      f"incomplete values ({exc})"]
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        return None, [f"{where}: expected finite estimates and covariance of the identifiable keys in {path}, got "
                      f"non-finite values"]
    if not np.allclose(cov, cov.T, rtol=1e-9, atol=0.0):
        return None, [f"{where}: expected a symmetric covariance matrix in {path}, got an asymmetric one"]
    w = np.linalg.eigvalsh(cov)
    if w.min() < -PSD_TOL * max(w.max(), 0.0) or w.max() <= 0:
        return None, [f"{where}: expected a positive semidefinite covariance matrix in {path}, got the eigenvalue "
                      f"{w.min():.3g}"]
    b = [bounds(keys[i]) for i in drawn]
    fixed = {keys[i]: init[i] for i, ok in enumerate(ident) if not ok}
    fd = FitDraws(Path(folder), at, [keys[i] for i in drawn], mean, cov, fixed,
                  np.array([x.lower for x in b]), np.array([x.upper for x in b]),
                  np.array([x.lower_open for x in b]), np.array([x.upper_open for x in b]), source)
    outside = [k for k, ok in zip(fd.keys, fd.inside_keys(mean[None, :])[0]) if not ok]
    if outside:
        return None, [f"{where}: expected estimates inside the keys' schema bounds, got {', '.join(outside)}"]
    return fd, []


def _covariance(info: dict, params: list, keys: list) -> tuple[list, str]:
    """The fit's covariance (fit.json ``covariance``, else D R D from the SEs and correlations)."""
    cov = (info.get("covariance") or {}).get("matrix")
    if cov is not None:
        if list((info.get("covariance") or {}).get("keys", keys)) != keys:
            raise ValueError("covariance keys differ from the parameters")
        return [[math.nan if v is None else v for v in row] for row in cov], "fit.json covariance"
    R = info["correlation"]["matrix"]
    se = [p["standard_error"] for p in params]
    out = [[math.nan if (R[i][j] is None or se[i] is None or se[j] is None) else
            float(se[i]) * float(R[i][j]) * float(se[j]) for j in range(len(keys))] for i in range(len(keys))]
    return out, "fit.json standard_error and correlation (D R D)"
