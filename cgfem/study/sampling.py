"""Designs and distributions of a study: grid axes x sampled specimens.

A sampled key has a distribution (normal, lognormal or uniform) with optional truncation to
[low, high]. Draws go through the inverse CDF of the truncated distribution, so truncation is
exact (no rejection loop, no value outside the bounds) and a design only has to supply
uniform numbers u in (0, 1):

* ``monte_carlo``: independent uniforms from ``numpy.random.default_rng(seed)``;
* ``latin_hypercube``: for each key, one uniform in each of the ``samples`` equal strata of (0, 1),
  the strata in an independent random order per key (McKay, Beckman & Conover 1979);
* ``saltelli``: Saltelli's cross-sampled matrix of a scrambled Sobol' sequence
  (``SALib.sample.sobol.sample``, seeded by ``seed``) for the Sobol' indices of
  :mod:`cgfem.study.sensitivity`: ``samples`` = N base samples give N (2k + 2) rows for k keys, in
  SALib's row order (A, AB_1..AB_k, BA_1..BA_k, B per base sample), which that analysis relies on.

Correlated keys (the study file's ``correlation:`` section, a matrix R over the sampled keys,
:func:`correlate_uniforms`): for ``monte_carlo`` a Gaussian copula, R the correlation of the normal
scores Phi^-1(u): z = Phi^-1(u) L^T with L L^T = R, u' = Phi(z) (the same uniforms as without
correlation when R = I); for ``latin_hypercube`` the Iman-Conover method (Iman & Conover, Commun
Stat Simul Comput 11 (1982) 311-334), R the target rank (Spearman) correlation: the columns of
the design are rearranged to the ranks of van der Waerden scores with the Pearson correlation
2 sin(pi R / 6) (the Pearson correlation of a bivariate normal whose Spearman correlation is R,
Pearson 1907), so each key keeps exactly its strata and marginal values.

``mean`` and ``cv``/``sd`` describe the untruncated distribution. For ``lognormal`` they are the
mean and SD of the value itself (not of its logarithm): sigma^2 = ln(1 + cv^2),
mu = ln(mean) - sigma^2 / 2.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Dist", "correlate_uniforms", "correlation_matrix", "design_uniforms", "grid_points", "saltelli_uniforms",
           "sample_values", "spearman_to_pearson"]


@dataclass(frozen=True)
class Dist:
    kind: str                 # normal | lognormal | uniform
    mean: float | None = None
    sd: float | None = None
    low: float | None = None
    high: float | None = None

    def frozen(self):
        from scipy import stats

        if self.kind == "normal":
            return stats.norm(loc=self.mean, scale=self.sd)
        if self.kind == "lognormal":
            s2 = math.log1p((self.sd / self.mean) ** 2)
            return stats.lognorm(s=math.sqrt(s2), scale=math.exp(math.log(self.mean) - s2 / 2))
        return stats.uniform(loc=self.low, scale=self.high - self.low)

    def cdf_bounds(self) -> tuple[float, float]:
        d = self.frozen()
        lo = 0.0 if self.low is None else float(d.cdf(self.low))
        hi = 1.0 if self.high is None else float(d.cdf(self.high))
        return lo, hi

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at uniforms `u` of the distribution truncated to [low, high]."""
        lo, hi = self.cdf_bounds()
        x = self.frozen().ppf(lo + np.asarray(u, dtype=float) * (hi - lo))
        if self.low is not None:
            x = np.maximum(x, self.low)
        if self.high is not None:
            x = np.minimum(x, self.high)
        return x


def design_uniforms(design: str, samples: int, n_keys: int, seed: int) -> np.ndarray:
    """(samples, n_keys) uniforms in (0, 1) for `design` (monte_carlo | latin_hypercube); for saltelli,
    (samples (2 n_keys + 2), n_keys) (see :func:`saltelli_uniforms`)."""
    if design == "saltelli":
        return saltelli_uniforms(samples, n_keys, seed)
    rng = np.random.default_rng(seed)
    if design == "latin_hypercube":
        u = np.empty((samples, n_keys))
        for j in range(n_keys):
            u[:, j] = (rng.permutation(samples) + rng.random(samples)) / samples
        return u
    return rng.random((samples, n_keys))


def saltelli_uniforms(n_base: int, n_keys: int, seed: int) -> np.ndarray:
    """Saltelli's sample matrix on the unit hypercube, (n_base (2 n_keys + 2), n_keys).

    SALib's scrambled Sobol' points are multiples of 2^-30 in [0, 1); half a cell (2^-31) is added
    so that every value is the centre of its dyadic cell, strictly inside (0, 1): no inverse CDF is
    evaluated at 0 (minus infinity for an untruncated normal). The design's structure is unchanged."""
    from SALib.sample import sobol

    # names as an array: SALib 1.5.1 passes them to pandas.unique, which takes no list in pandas 3
    problem = {"num_vars": n_keys, "names": np.array([f"x{j}" for j in range(n_keys)], dtype=object),
               "bounds": [[0.0, 1.0]] * n_keys}
    u = sobol.sample(problem, n_base, calc_second_order=True, scramble=True, seed=seed)
    return u + 2.0 ** -31


def correlation_matrix(keys: list[str], pairs) -> np.ndarray:
    """The (k, k) correlation matrix over `keys` from (key_a, key_b, r) pairs (others 0)."""
    R = np.eye(len(keys))
    for a, b, r in pairs:
        i, j = keys.index(a), keys.index(b)
        R[i, j] = R[j, i] = float(r)
    return R


def spearman_to_pearson(R: np.ndarray) -> np.ndarray:
    """2 sin(pi R / 6): the normal-score correlation whose rank correlation is R (diagonal 1)."""
    P = 2.0 * np.sin(np.pi * np.asarray(R, dtype=float) / 6.0)
    np.fill_diagonal(P, 1.0)
    return P


def correlate_uniforms(u: np.ndarray, design: str, R: np.ndarray, seed: int) -> np.ndarray:
    """The design's uniforms `u` (samples, k) with the correlation R (module doc): Gaussian copula
    for monte_carlo, Iman-Conover for latin_hypercube (random scores from
    ``numpy.random.default_rng((seed, 2))``). R must be positive definite (checked by the study
    spec)."""
    from scipy.stats import norm

    if design == "monte_carlo":
        tiny = 2.0 ** -53
        z = norm.ppf(np.clip(u, tiny, 1.0 - tiny)) @ np.linalg.cholesky(R).T
        return norm.cdf(z)
    if design != "latin_hypercube":
        raise ValueError(f"no correlated sampling for design {design}")
    n, k = u.shape
    rng = np.random.default_rng((seed, 2))
    scores = norm.ppf(np.arange(1, n + 1) / (n + 1))
    S = np.column_stack([rng.permutation(scores) for _ in range(k)])
    E = np.corrcoef(S, rowvar=False).reshape(k, k)
    P = np.linalg.cholesky(spearman_to_pearson(R))
    Q = np.linalg.cholesky(E)
    T = S @ np.linalg.inv(Q).T @ P.T           # Pearson correlation exactly spearman_to_pearson(R)
    out = np.empty_like(u)
    for j in range(k):
        out[:, j] = np.sort(u[:, j])[np.argsort(np.argsort(T[:, j], kind="stable"), kind="stable")]
    return out


def sample_values(dists: list[Dist], design: str, samples: int, seed: int,
                  correlation: np.ndarray | None = None) -> np.ndarray:
    """(samples, len(dists)) sampled values ((samples (2k + 2), k) for saltelli); `correlation`: the
    (k, k) matrix of :func:`correlate_uniforms` (None: independent keys)."""
    u = design_uniforms(design, samples, len(dists), seed)
    if correlation is not None and not np.allclose(correlation, np.eye(len(dists))):
        u = correlate_uniforms(u, design, correlation, seed)
    out = np.empty_like(u)
    for j, d in enumerate(dists):
        out[:, j] = d.ppf(u[:, j])
    return out


def grid_points(axes: list[list]) -> list[tuple]:
    """Every combination of the grid axes (first axis slowest); one empty point without axes."""
    return list(itertools.product(*axes))
