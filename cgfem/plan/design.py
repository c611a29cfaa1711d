"""Fisher information, design criteria and the optimal allocation of disks to harvest days.

Pure numpy/scipy on given Jacobians (no model run), so every step can be checked on its own.

Model of the experiment: a disk harvested on day d yields measures m = 1..M, each with an
independent Gaussian error of SD sd_dm; the model's mean disk is the same for every disk, so the
information of one disk of day d is I_d = sum_m J_dm J_dm^T / sd_dm^2 (J_dm = d measure / d theta),
and an allocation n = (n_d) of N disks (n_d >= fixed_d, sum n_d = N) has I(n) = sum_d n_d I_d;
the covariance of the estimates is I(n)^-1 (Cramer-Rao; the SDs taken as known).

Scaling and identifiability: the keys are scaled by s_i = |theta_i| (or a typical size where
theta_i = 0), I~ = S I S. The identifiable part of the parameter space is the range of the scaled
information of all candidate days together (eigenvalues above `RANK_TOL` times the largest: the
singular values of the whitened, scaled Jacobian above 1e-6 of the largest, as in `cgfem fit`).
A key whose unit vector has a projection of norm > `NULL_COMPONENT` on the null space is not
identifiable at any allocation: it gets no SE (NaN). Every criterion is computed in the
coordinates of the identifiable subspace (basis V_r): M(n) = V_r^T I~(n) V_r, r x r. When the
non-identifiable keys are those no measure depends on (a zero Jacobian column), this is exactly the
information of the identifiable keys. A design whose M(n) is singular (smallest eigenvalue <=
`RANK_TOL` x the largest) cannot estimate every identifiable key: its criterion is the worst value
(D: -inf, A and se: +inf) and its SEs are inf.

Criteria (each as a loss to minimise):
* ``D``: maximise log det M(n) (reported: log det of the scaled information on the identifiable
  subspace; D-efficiency of a against b: (det M_a / det M_b)^(1/r));
* ``A``: minimise sum_i Var(theta_i) / theta_i^2 over the identifiable keys = tr(W M^-1),
  W = V_r^T E V_r (E selects the identifiable keys);
* ``se:<key>``: minimise the SE of one key (reported in the key's unit); loss its scaled variance
  tr(W M^-1) with W = V_r^T e_k e_k^T V_r.

Optimisation over integer allocations: exhaustive enumeration of every allocation of the
N' = N - sum(fixed) free disks over the K days (C(N' + K - 1, K - 1) of them) when that number is at
most `ENUMERATION_LIMIT`; otherwise the continuous optimum (weights w on the simplex, n = fixed +
N' w) by the multiplicative algorithm (D; Titterington 1976, Silvey, Titterington & Torsney 1978)
or SLSQP (A, se), rounded by efficient apportionment (Pukelsheim & Rieder 1992, Biometrika 79),
then improved by exchanges (move one disk, then two disks, from one day to another while the
criterion improves; fixed minima respected), started also from the equal and last-day designs.
The continuous optimum is a bound on every integer design; it is reported with a certificate from
the convexity of the criterion (the Frank-Wolfe duality gap), and the integer result's efficiency
against it says how close the result is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Designer", "Identifiability", "Optimum", "baseline_designs", "compositions", "day_information",
           "efficiency", "efficient_rounding", "identifiability", "measurement_sd", "optimal_allocation"]

RANK_TOL = 1e-12          # eigenvalue / largest eigenvalue below this: a null direction
NULL_COMPONENT = 0.1      # a key with a null-space projection of larger norm is not identifiable
ENUMERATION_LIMIT = 1_000_000
CHUNK = 50_000            # allocations per batch of the enumeration
SUPPORT_TOL = 1e-6        # continuous weights below this are outside the support when rounding
TWO_MOVE_MAX_DAYS = 40    # two-disk exchanges only up to this many candidate days (K^4 / 4 moves)


# ------------------------------------------------------------------------------ information
def measurement_sd(values: np.ndarray, sd: np.ndarray, relative: np.ndarray) -> np.ndarray:
    """(K, M) SDs: `sd` (M,) absolute, or the fraction `sd` of |model value| where `relative`."""
    values = np.asarray(values, float)
    sd = np.asarray(sd, float)[None, :]
    return np.where(np.asarray(relative, bool)[None, :], sd * np.abs(values), sd + 0.0 * values)


def day_information(J: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """I_d = sum_m J_dm J_dm^T / sd_dm^2 for J (K, M, p) and sd (K, M); a zero or non-finite sd drops
    that measurement of that day (it carries no information). Returns (K, p, p)."""
    J = np.asarray(J, float)
    sd = np.asarray(sd, float)
    ok = np.isfinite(sd) & (sd > 0)
    w = np.where(ok, 1.0 / np.where(ok, sd, 1.0), 0.0)
    Jw = J * w[..., None]
    return np.einsum("kmi,kmj->kij", Jw, Jw)


@dataclass
class Identifiability:
    scale: np.ndarray              # (p,) s_i
    eigenvalues: np.ndarray        # (p,) of the scaled total information / its largest, descending
    basis: np.ndarray              # (p, r) orthonormal basis of the identifiable subspace
    identifiable: np.ndarray       # (p,) bool
    null_projection: np.ndarray    # (p,) norm of each key's projection on the null space
    null_vectors: np.ndarray       # (p, p - r)
    tol: float = RANK_TOL

    @property
    def rank(self) -> int:
        return int(self.basis.shape[1])


def identifiability(I_days: np.ndarray, scale: np.ndarray, tol: float = RANK_TOL) -> Identifiability:
    """Rank and null space of the scaled information of all candidate days together (module doc)."""
    scale = np.asarray(scale, float)
    total = np.asarray(I_days, float).sum(axis=0) * np.outer(scale, scale)
    total = 0.5 * (total + total.T)
    lam, V = np.linalg.eigh(total)
    order = np.argsort(lam)[::-1]
    lam, V = lam[order], V[:, order]
    lmax = lam[0] if lam.size and lam[0] > 0 else 0.0
    keep = lam > tol * lmax if lmax > 0 else np.zeros(lam.size, bool)
    N = V[:, ~keep]
    proj = np.sqrt((N ** 2).sum(axis=1))
    rel = lam / lmax if lmax > 0 else np.zeros_like(lam)
    return Identifiability(scale, rel, V[:, keep], proj <= NULL_COMPONENT, proj, N, tol)


# ------------------------------------------------------------------------------ criteria
class Designer:
    """Criteria of allocations for given per-day information matrices (K, p, p)."""

    def __init__(self, I_days: np.ndarray, scale: np.ndarray, criterion: str = "D", key: int | None = None,
                 ident: Identifiability | None = None):
        self.I_days = np.asarray(I_days, float)
        self.K, p, _ = self.I_days.shape
        self.scale = np.asarray(scale, float)
        self.ident = ident if ident is not None else identifiability(self.I_days, self.scale)
        if self.ident.rank == 0:
            raise ValueError("no estimated key is identifiable from these measures on the candidate days")
        Vr = self.ident.basis
        self.Vr = Vr
        S = np.outer(self.scale, self.scale)
        R = np.einsum("ia,kij,jb->kab", Vr, self.I_days * S[None], Vr)
        self.R = 0.5 * (R + np.transpose(R, (0, 2, 1)))          # (K, r, r)
        self.criterion, self.key = criterion, key
        if criterion == "D":
            self.W = None
        elif criterion == "A":
            E = np.diag(self.ident.identifiable.astype(float))
            self.W = Vr.T @ E @ Vr
        elif criterion == "se":
            if key is None or not self.ident.identifiable[key]:
                raise ValueError("the se criterion's key is not identifiable")
            c = Vr[key]
            self.W = np.outer(c, c)
        else:
            raise ValueError(f"unknown criterion {criterion!r}")

    @property
    def r(self) -> int:
        return self.R.shape[1]

    # --- matrices and losses
    def matrix(self, n) -> np.ndarray:
        return np.tensordot(np.asarray(n, float), self.R, axes=(0, 0))

    def losses(self, Ms: np.ndarray) -> np.ndarray:
        """Loss of a batch (B, r, r): -log det (D) or tr(W M^-1) (A, se); +inf where singular."""
        lam, Q = np.linalg.eigh(Ms)
        lmax = lam[:, -1]
        sing = ~(lmax > 0) | ~(lam[:, 0] > RANK_TOL * np.where(lmax > 0, lmax, 1.0))
        safe = np.where(sing[:, None], 1.0, lam)
        if self.W is None:
            out = -np.log(safe).sum(axis=1)
        else:
            d = np.einsum("bij,ik,bkj->bj", Q, self.W, Q)
            out = (d / safe).sum(axis=1)
        return np.where(sing, np.inf, out)

    def loss(self, n) -> float:
        return float(self.losses(self.matrix(n)[None])[0])

    def value(self, loss: float) -> float:
        """The reported criterion from a loss: log det (D), sum of relative variances (A), SE (se)."""
        if self.criterion == "D":
            return -loss
        if self.criterion == "A":
            return loss
        return float(self.scale[self.key] * math.sqrt(loss)) if math.isfinite(loss) else math.inf

    def standard_errors(self, n) -> np.ndarray:
        """SE of every key (its unit) for allocation n: NaN for non-identifiable keys, inf if singular."""
        M = self.matrix(n)
        out = np.full(self.scale.size, np.nan)
        ok = self.ident.identifiable
        if not _regular(M):
            out[ok] = np.inf
            return out
        C = self.Vr @ np.linalg.inv(M) @ self.Vr.T
        out[ok] = self.scale[ok] * np.sqrt(np.maximum(np.diag(C)[ok], 0.0))
        return out

    def information(self, n) -> np.ndarray:
        """I(n) = sum_d n_d I_d in the keys' units (p, p)."""
        return np.tensordot(np.asarray(n, float), self.I_days, axes=(0, 0))


def _regular(M: np.ndarray) -> bool:
    lam = np.linalg.eigvalsh(M)
    return bool(lam[-1] > 0 and lam[0] > RANK_TOL * lam[-1])


def efficiency(designer: Designer, loss_a: float, loss_b: float) -> float:
    """Efficiency of design a relative to b (1 = as good; < 1 = a is worse): the fraction of b's disks
    that would give a's criterion when there are no fixed disks (D: (det_a/det_b)^(1/r); A, se:
    loss_b / loss_a)."""
    if designer.criterion == "D":
        if not math.isfinite(loss_a):
            return 0.0
        return float(math.exp((loss_b - loss_a) / designer.r))
    if not math.isfinite(loss_a):
        return 0.0
    return float(loss_b / loss_a)


# ------------------------------------------------------------------------------ allocations
def compositions(n: int, k: int) -> np.ndarray:
    """Every (a_1..a_k) of integers >= 0 with sum n, (C(n + k - 1, k - 1), k), lexicographic."""
    if k < 1:
        raise ValueError("k must be >= 1")
    rows = np.zeros((1, 0), dtype=np.int32)
    rem = np.array([n], dtype=np.int64)
    for _ in range(k - 1):
        cnt = rem + 1
        parent = np.repeat(np.arange(rows.shape[0]), cnt)
        start = np.cumsum(cnt) - cnt
        vals = np.arange(int(cnt.sum())) - np.repeat(start, cnt)
        rows = np.column_stack([rows[parent], vals.astype(np.int32)])
        rem = rem[parent] - vals
    return np.column_stack([rows, rem.astype(np.int32)])


def count_allocations(n_free: int, k: int) -> int:
    return math.comb(n_free + k - 1, k - 1)


def _water_fill(n: np.ndarray, extra: int, where: np.ndarray) -> np.ndarray:
    """Add `extra` disks one by one to the day (among `where`) with the fewest; ties: the latest day."""
    n = n.copy()
    idx = np.flatnonzero(where)
    for _ in range(extra):
        j = idx[::-1][np.argmin(n[idx][::-1])]
        n[j] += 1
    return n


def baseline_designs(days: list[int], N: int, fixed: np.ndarray) -> tuple[dict, list[str]]:
    """The comparison designs: last_day, equal, paper (module doc of cgfem.plan.compute)."""
    days = list(days)
    fixed = np.asarray(fixed, int)
    extra = N - int(fixed.sum())
    out, notes = {}, []
    last = fixed.copy()
    last[-1] += extra
    out["last_day"] = last
    out["equal"] = _water_fill(fixed, extra, np.ones(len(days), bool))
    if all(d in days for d in (0, 6, 12)):
        where = np.isin(days, (0, 6, 12))
        out["paper"] = _water_fill(fixed, extra, where)
    else:
        missing = [d for d in (0, 6, 12) if d not in days]
        notes.append(f"design paper (days 0, 6 and 12) omitted: day(s) {', '.join(map(str, missing))} "
                     f"not among the candidate days")
    return out, notes


def efficient_rounding(w: np.ndarray, n: int) -> np.ndarray:
    """Efficient apportionment of n units to weights w (Pukelsheim & Rieder 1992): n_i =
    ceil((n - l/2) w_i) on the support (l points), then +1 where n_j/w_j is smallest or -1 where
    (n_k - 1)/w_k is largest until the sum is n."""
    w = np.asarray(w, float)
    supp = w > SUPPORT_TOL
    if not supp.any():
        supp = w >= w.max()
    ws = np.where(supp, w, 0.0)
    ws = ws / ws.sum()
    ell = int(supp.sum())
    m = np.where(supp, np.maximum(np.ceil((n - ell / 2.0) * ws), 0), 0).astype(int)
    while m.sum() < n:
        ratio = np.where(supp, m / np.where(supp, ws, 1.0), np.inf)
        m[int(np.argmin(ratio))] += 1
    while m.sum() > n:
        ratio = np.where(supp & (m > 0), (m - 1) / np.where(supp, ws, 1.0), -np.inf)
        m[int(np.argmax(ratio))] -= 1
    return m


# ------------------------------------------------------------------------------ optimisation
@dataclass
class Optimum:
    n: np.ndarray                      # (K,) the chosen allocation (fixed included)
    loss: float
    method: str                        # enumeration | exchange
    allocations: int                   # C(N' + K - 1, K - 1)
    evaluated: int                     # allocations whose criterion was computed
    continuous_weights: np.ndarray     # (K,) w of the continuous optimum (of the free disks)
    continuous_n: np.ndarray           # fixed + N' w
    continuous_loss: float
    continuous_bound: float            # certified bound on the continuous optimum's loss (<=)
    efficiency_vs_continuous: float
    efficiency_vs_bound: float
    starts: dict = field(default_factory=dict)   # exchange: start name -> (allocation, final loss)


def _enumerate(designer: Designer, N: int, fixed: np.ndarray):
    free = N - int(fixed.sum())
    allocs = compositions(free, designer.K) + fixed[None, :]
    best_loss, best = math.inf, None
    R = designer.R.reshape(designer.K, -1)
    for a in range(0, allocs.shape[0], CHUNK):
        block = allocs[a:a + CHUNK]
        Ms = (block.astype(float) @ R).reshape(-1, designer.r, designer.r)
        ls = designer.losses(Ms)
        i = int(np.argmin(ls))
        if ls[i] < best_loss:
            best_loss, best = float(ls[i]), block[i].astype(int)
    if best is None:                    # every allocation singular: report the first (loss inf)
        best = allocs[0].astype(int)
    return best, best_loss, allocs.shape[0]


def _moves(K: int, n: np.ndarray, fixed: np.ndarray, two: bool):
    """Moves as (remove counts, add counts) index arrays: every one-disk move i -> j, or every move
    of two disks (from i, k to j, l) that is not a one-disk move or no move."""
    spare = n - fixed
    if not two:
        i, j = np.meshgrid(np.arange(K), np.arange(K), indexing="ij")
        ok = (i != j) & (spare[i] >= 1)
        return i[ok][:, None], j[ok][:, None]
    pairs = np.array([(a, b) for a in range(K) for b in range(a, K)])
    rem_ok = np.array([(spare[a] >= 2) if a == b else (spare[a] >= 1 and spare[b] >= 1) for a, b in pairs])
    rem = pairs[rem_ok]
    ri, ai = np.meshgrid(np.arange(len(rem)), np.arange(len(pairs)), indexing="ij")
    r_, a_ = rem[ri.ravel()], pairs[ai.ravel()]
    # no common day between removal and addition (those are one-disk moves or nothing)
    common = ((r_[:, :1] == a_[:, :1]) | (r_[:, :1] == a_[:, 1:]) | (r_[:, 1:] == a_[:, :1])
              | (r_[:, 1:] == a_[:, 1:])).ravel()
    return r_[~common], a_[~common]


def exchange(designer: Designer, n0: np.ndarray, fixed: np.ndarray, max_steps: int = 100_000):
    """Steepest exchange from n0: the best one-disk move while it improves, then the best two-disk
    move; stops when neither improves the loss. Returns (n, loss, evaluated)."""
    n = np.asarray(n0, int).copy()
    M = designer.matrix(n)
    loss = designer.losses(M[None])[0]
    evaluated = 1
    R = designer.R
    for _ in range(max_steps):
        improved = False
        for two in ((False, True) if designer.K <= TWO_MOVE_MAX_DAYS else (False,)):
            rem, add = _moves(designer.K, n, fixed, two)
            if not len(rem):
                continue
            best_l, best_m = math.inf, None
            for a in range(0, len(rem), CHUNK):
                r_, d_ = rem[a:a + CHUNK], add[a:a + CHUNK]
                Ms = M[None] + R[d_].sum(axis=1) - R[r_].sum(axis=1)
                ls = designer.losses(Ms)
                evaluated += len(ls)
                i = int(np.argmin(ls))
                if ls[i] < best_l:
                    best_l, best_m = float(ls[i]), (r_[i], d_[i])
            better = best_l < loss - 1e-13 * max(1.0, abs(loss)) if math.isfinite(loss) else best_l < loss
            if best_m is not None and better:
                np.subtract.at(n, best_m[0], 1)
                np.add.at(n, best_m[1], 1)
                M = designer.matrix(n)
                loss = best_l
                improved = True
                break
        if not improved:
            break
    return n, float(loss), evaluated


def continuous_optimum(designer: Designer, N: int, fixed: np.ndarray, max_iter: int = 20_000,
                       gap_tol: float = 1e-10):
    """Weights w on the simplex minimising the loss of fixed + N' w; returns (w, loss, bound) with
    bound <= the continuous optimum's loss (convexity certificate)."""
    K = designer.K
    free = N - int(fixed.sum())
    F = designer.matrix(fixed)
    w = np.full(K, 1.0 / K)
    if free == 0:
        ls = designer.loss(fixed)
        return w, ls, ls
    R = designer.R

    def loss_grad(w):
        M = F + free * np.tensordot(w, R, axes=(0, 0))
        if not _regular(M):
            return math.inf, np.zeros(K)
        Minv = np.linalg.inv(M)
        if designer.W is None:
            sign, logdet = np.linalg.slogdet(M)
            g = -free * np.einsum("ij,kji->k", Minv, R)             # d(-logdet)/dw
            return -logdet, g
        B = Minv @ designer.W @ Minv
        return float(np.trace(designer.W @ Minv)), -free * np.einsum("ij,kji->k", B, R)

    if designer.W is None:                                          # multiplicative algorithm (D)
        for _ in range(max_iter):
            ls, g = loss_grad(w)
            gain = -g                                               # >= 0
            gap = float(gain.max() - w @ gain)
            if gap <= gap_tol * max(1.0, designer.r):
                break
            w = w * gain / (w @ gain)
        ls, g = loss_grad(w)
    else:                                                           # SLSQP on the simplex (A, se)
        from scipy.optimize import minimize

        scale = max(loss_grad(w)[0], 1e-300)

        def fun(z):
            ls_, g_ = loss_grad(z)
            if not math.isfinite(ls_):
                return 1e30, np.zeros(K)
            return ls_ / scale, g_ / scale

        res = minimize(fun, w, jac=True, method="SLSQP", bounds=[(0.0, 1.0)] * K,
                       constraints=[{"type": "eq", "fun": lambda z: z.sum() - 1.0,
                                     "jac": lambda z: np.ones(K)}],
                       options={"maxiter": 1000, "ftol": 1e-14})
        z = np.clip(res.x, 0.0, None)
        z = z / z.sum()
        if loss_grad(z)[0] < loss_grad(w)[0]:
            w = z
        ls, g = loss_grad(w)
    bound = ls + float(g.min() - w @ g) if math.isfinite(ls) else -math.inf
    if designer.W is not None:
        bound = max(bound, 0.0)                                     # a variance is >= 0
    return w, float(ls), float(min(bound, ls))


def optimal_allocation(designer: Designer, N: int, fixed, limit: int = ENUMERATION_LIMIT,
                       extra_starts: dict | None = None) -> Optimum:
    """The best integer allocation (module doc): enumeration if at most `limit` allocations, else
    efficient rounding of the continuous optimum + exchange (also from `extra_starts`)."""
    fixed = np.asarray(fixed, int)
    free = N - int(fixed.sum())
    if free < 0:
        raise ValueError("more fixed disks than specimens")
    count = count_allocations(free, designer.K)
    w, c_loss, c_bound = continuous_optimum(designer, N, fixed)
    starts = {}
    if count <= limit:
        n, loss, evaluated = _enumerate(designer, N, fixed)
        method = "enumeration"
    else:
        method = "exchange"
        cand = {"rounded continuous optimum": fixed + efficient_rounding(w, free)}
        for name, a in (extra_starts or {}).items():
            cand[name] = np.asarray(a, int)
        evaluated = 0
        n, loss = None, math.inf
        for name, a in cand.items():
            na, la, ev = exchange(designer, a, fixed)
            evaluated += ev
            starts[name] = (a.tolist(), la)
            if la < loss or n is None:
                n, loss = na, la
    cont_n = fixed + free * w
    return Optimum(n, loss, method, count, evaluated, w, cont_n, c_loss, c_bound,
                   efficiency(designer, loss, c_loss), efficiency(designer, loss, c_bound), starts)
