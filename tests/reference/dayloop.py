"""Independent 1D growth day loop with per-day protocol schedules, and material-point growth.

Plain numpy/scipy on top of `material_1d` and `oned` (nothing imported from ``cgfem``).

1. `schedule_loop_1d`: the radially confined column (outer radius held, frictionless platens, drain
   fixed) with rows of equal growth is exactly 1D. Day d runs at velocity v[d] with the platen at
   h[d] (v = 0: a rest day, the drained equilibrium at h[d], zero flux); the trigger at the row
   centroids selects each row's rates, J_g^alpha *= 1 + c^alpha dt (Eq. 18), H^p = I / g_p,
   H^c = F0c / g_c, phi_s_ref = sum_alpha phi_alpha J_g^alpha (Others constant). The 1D material is
   elastic, so a platen move between days and the drained re-equilibration need no separate step:
   the day's state depends only on the grown rows, v[d] and h[d]. The rates may change by
   increment: each of the four may be a list of `days` values (entry t for day t -> t + 1), and
   `decay_days` = tau multiplies every rate of increment t by exp(-t dt / tau). Two permeation solvers:
   `exact` (the ODE of oned.solve_permeation) and `discrete` (the equations the linear FE reduces
   to in 1D, see `solve_discrete`).
2. `stress_free_stretch`: the stress-free configuration diag(a, a, b) of one homogeneous element
   with diagonal constituent maps (T^p + T^c = 0, both components), any material constants.
3. `feedback_masses`: the closed-form recursion of the matrix-feedback rate law for homogeneous
   growth, m_{k+1} = m_k (1 + c (rho_0 / rho_k)^n dt), rho_k = m_k / (V0 det U_k), with det U_k from
   the material-point growth of (2) and optional collagen remodeling (constants x s^k).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq, fsolve

from . import oned
from .material_1d import Material1D

__all__ = ["Day1D", "schedule_loop_1d", "solve_discrete", "discrete_capacity", "stress_free_stretch",
           "feedback_masses", "remodeled"]


def solve_discrete(v, rows, h, H0):
    """The 1D equations of the linear FE for rows (drain first), flux v (mm/s, may be 0):
    per element e (constant stretch lam_e, linear p, Z from the drain)
        Darcy          p_top - p_bot = v lam_e dZ / k(lam_e)
        equilibrium    T_zz(lam_e) - (p_bot + p_top)/2 = C        (Galerkin, uniform C)
        platen         sum_e lam_e dZ = h
    Returns dict(C, dp, lam, p_mid, z_mid, tresca, supply_stress). C is found by a downward scan
    from C_hi = max_i T_zz,i(h/H0) (there every lam_e >= h/H0, height >= h) to the first sign
    change of height - h: that is the largest root, the physical branch (at much lower C the
    drain element can absorb any pressure and a spurious second root exists)."""
    rows = oned.make_rows(rows)
    dZ = H0 / len(rows)

    def march(C):
        p, lam, pm = 0.0, [], []
        for r in rows:
            # T_zz(lam) - C - p - v lam dZ / (2 k(lam)) is increasing in lam (lam/k(lam) decreases)
            f = lambda x: r.Tzz(x) - C - p - 0.5 * v * x * dZ / r.k(x)   # noqa: E731
            x = brentq(f, r.lam_min * (1 + 1e-12), 5.0, xtol=1e-15, rtol=1e-15)
            dp = v * x * dZ / r.k(x)
            lam.append(x)
            pm.append(p + 0.5 * dp)
            p += dp
        return np.array(lam), p, np.array(pm)

    G = lambda C: march(C)[0].sum() * dZ - h                                # noqa: E731
    hi = max(r.Tzz(h / H0) for r in rows)
    lo = hi - 0.01
    while G(lo) > 0.0:
        hi, lo = lo, lo - 0.01
    C = brentq(G, lo, hi, xtol=1e-15, rtol=1e-15)
    lam, dp, pm = march(C)
    zb = np.concatenate([[0.0], np.cumsum(lam * dZ)])
    tres = np.array([abs(r.Trr(x) - r.Tzz(x)) for r, x in zip(rows, lam)])
    return dict(C=C, dp=dp, lam=lam, p_mid=pm, z_mid=0.5 * (zb[:-1] + zb[1:]), tresca=tres,
                supply_stress=C + dp)


def _march_height(rows, dZ, v, C):
    """The element march of `solve_discrete` at uniform total stress C: the current height
    sum lam_e dZ, or None if an element has no admissible stretch (its pores would close)."""
    p, height = 0.0, 0.0
    for r in rows:
        lo = r.lam_min * (1.0 + 1e-12)

        def f(x, r=r, p=p):
            return r.Tzz(x) - C - p - 0.5 * v * x * dZ / r.k(x)

        if not f(lo) < 0.0:
            return None
        hi = 1.5
        while f(hi) < 0.0:
            hi *= 2.0
        x = brentq(f, lo, hi, xtol=1e-15, rtol=1e-15)
        p += v * x * dZ / r.k(x)
        height += x * dZ
    return height


def _min_height(rows, dZ, v, h_platen, H0):
    """The smallest height of the discrete column at flux v over the stresses C where the march
    exists: a steady state at platen height h exists iff it is <= h (the height is continuous in C
    and exceeds h for large C)."""
    from scipy.optimize import minimize_scalar

    c_hi = max(r.Tzz(h_platen / H0) for r in rows) + 0.05
    lo = c_hi - 0.05
    while _march_height(rows, dZ, v, lo) is not None and lo > -1e3:
        lo -= 0.05 + abs(lo)
    a, b = lo, c_hi
    for _ in range(80):                              # the admissible limit, by bisection
        mid = 0.5 * (a + b)
        if _march_height(rows, dZ, v, mid) is None:
            a = mid
        else:
            b = mid
    res = minimize_scalar(lambda C: _march_height(rows, dZ, v, C) or np.inf, bounds=(b, c_hi),
                          method="bounded", options={"xatol": 1e-12})
    return min(res.fun, _march_height(rows, dZ, v, b))


def discrete_capacity(rows, h_platen, H0, material=None, rtol=1e-7):
    """Largest flux (mm/s) with a steady state of the discrete 1D equations of `solve_discrete`
    (equal rows of thickness H0/n, drain first, platen at h_platen): bisection on the flux of the
    existence test `_min_height <= h_platen`. Covers both limits, the fold of the flux (the
    throttling drain layer) and the closing of the drain-side pores."""
    rows = oned.make_rows(rows, material)
    dZ = H0 / len(rows)
    lo, hi = 1e-6, 1e-3
    while _min_height(rows, dZ, hi, h_platen, H0) <= h_platen:
        lo, hi = hi, 2.0 * hi
    while hi / lo - 1.0 > rtol:
        mid = np.sqrt(lo * hi)
        if _min_height(rows, dZ, mid, h_platen, H0) <= h_platen:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass
class Day1D:
    day: int
    v_um_per_s: float
    h_mm: float
    dp: float
    supply_stress: float
    tresca: np.ndarray
    stim: np.ndarray
    lam: np.ndarray
    z: np.ndarray
    p: np.ndarray
    Jp: np.ndarray            # cumulative growth ratios after `day` increments
    Jc: np.ndarray
    phis: np.ndarray | None = None   # (n,) solid volume per reference volume
    rows: list | None = None         # the day's row specs (oned.grown_row_spec)


def _rate(value, t: int) -> float:
    """A rate of increment t: a number, or entry t of a per-increment list."""
    return float(value[t]) if isinstance(value, (list, tuple)) else float(value)


def schedule_loop_1d(mat: Material1D, *, n: int, days: int, dt: float, v_um_per_s, h_mm, H0: float,
                     phi: dict, rates: dict, trigger: str, threshold: float | None,
                     scheme: str = "discrete", decay_days: float | None = None) -> list[Day1D]:
    """The day loop of the module docstring. v_um_per_s, h_mm: per-day lists (days + 1 values).
    phi: day-0 volume fractions {gag, col, other}; rates: {"stimulated": (pg, col),
    "unstimulated": (pg, col)} in %/day, each a number or a list of `days` values (increment t);
    decay_days: None (constant in time) or tau (day); trigger: none | tresca (difference) |
    permeation_velocity."""
    Jp, Jc = np.ones(n), np.ones(n)
    out = []
    for day in range(days + 1):
        v = v_um_per_s[day] * 1e-3
        h = h_mm[day]
        phis = phi["gag"] * Jp + phi["col"] * Jc + phi["other"]
        rows = [oned.grown_row_spec(mat, np.cbrt(Jp[i]), np.cbrt(Jc[i]), phis[i]) for i in range(n)]
        if scheme == "discrete":
            r = solve_discrete(v, oned.make_rows(rows, mat), h, H0)
            res = dict(dp=r["dp"], supply_stress=r["supply_stress"], tresca=r["tresca"], lam=r["lam"],
                       z=r["z_mid"], p=r["p_mid"])
        elif v == 0.0:
            eq = oned.equilibrium_1d(h, rows, H0=H0, material=mat)
            zb = eq.z_bounds
            res = dict(dp=0.0, supply_stress=eq.C, tresca=np.abs(eq.T_rr - eq.T_zz), lam=eq.lam,
                       z=0.5 * (zb[:-1] + zb[1:]), p=np.zeros(n))
        else:
            r = oned.solve_permeation(v, rows, h=h, H0=H0, material=mat)
            cen = r.centroid
            res = dict(dp=r.pressure_drop, supply_stress=r.supply_stress, tresca=cen["tresca"],
                       lam=cen["lam"], z=cen["z"], p=cen["p"])
        if trigger == "tresca":
            stim = np.asarray(res["tresca"]) > threshold
        elif trigger == "permeation_velocity":
            stim = np.full(n, v * 1e3 > threshold)          # uniform Darcy flux v in every row
        else:
            stim = np.zeros(n, dtype=bool)
        out.append(Day1D(day, v * 1e3, h, res["dp"], res["supply_stress"], np.asarray(res["tresca"]),
                         stim, np.asarray(res["lam"]), np.asarray(res["z"]), np.asarray(res["p"]),
                         Jp.copy(), Jc.copy(), phis, rows))
        if day == days:
            break
        f = 1.0 if decay_days is None else np.exp(-day * dt / decay_days)
        (sp, sc), (up, uc) = ([_rate(c, day) * f for c in rates[k]] for k in ("stimulated", "unstimulated"))
        Jp = Jp * np.where(stim, 1 + sp / 100 * dt, 1 + up / 100 * dt)
        Jc = Jc * np.where(stim, 1 + sc / 100 * dt, 1 + uc / 100 * dt)
    return out


# ---------------------------------------------------------------------------- material point
def remodeled(mat: Material1D, s: float) -> Material1D:
    """The material with the collagen constants (mu, gamma1-3, delta) times s; the day-0 prestretch
    F0c is NOT recomputed by callers (pass Hc explicitly)."""
    return replace(mat, mu=mat.mu * s, gamma1=mat.gamma1 * s, gamma2=mat.gamma2 * s,
                   gamma3=mat.gamma3 * s, delta=mat.delta * s, _cache={})


def stress_free_stretch(mat: Material1D, Hp_diag, Hc_diag, guess=(1.0, 1.0)):
    """(a, b): U = diag(a, a, b) with T^p(U Hp) + T^c(U Hc) = 0 (rr and zz components)."""
    def resid(x):
        a, b = x
        t = mat.stress_diag(b, Hp_diag, Hc_diag, lam_r=a)
        return [t[0], t[2]]

    sol, info, ier, msg = fsolve(resid, list(guess), xtol=1e-14, full_output=True)
    if max(abs(r) for r in resid(sol)) > 1e-13:
        raise RuntimeError(f"stress_free_stretch: fsolve failed ({msg})")
    return float(sol[0]), float(sol[1])


def feedback_masses(mat: Material1D, *, days: int, dt: float, rates: tuple, n_exp: float,
                    rho0: tuple, remodeling_per_day: float = 0.0):
    """Homogeneous growth (every element at the same table rates `rates` = (c_pg, c_col) %/day)
    under the matrix-feedback law: per-volume masses m_k / V0 = (gag, col) and det U_k, k = 0..days.

    rho_k = m_k / (V0 det U_k); c_k = c_table (rho_0 / rho_k)^n; m_{k+1} = m_k (1 + c_k dt) (Eq. 18).
    det U_k from `stress_free_stretch` with H^p = I / g_p, H^c = F0c / g_c (g^3 = cumulative J_g)
    and the collagen constants scaled by s^k, s = (1 - r/100)^dt."""
    F0c = mat.prestretch()
    s = (1.0 - remodeling_per_day / 100.0) ** dt
    m = np.array(rho0, float)          # mass per day-0 volume (mg/mm^3): m_0 / V0 = rho_0
    Jg = np.ones(2)
    out_m, out_detU = [m.copy()], [1.0]
    guess = (1.0, 1.0)
    detU = 1.0
    for k in range(days):
        rho = m / detU
        c = np.asarray(rates, float) * (np.asarray(rho0) / rho) ** n_exp
        J = 1.0 + c / 100.0 * dt
        m = m * J
        Jg = Jg * J
        gp, gc = np.cbrt(Jg)
        matk = remodeled(mat, s ** (k + 1))
        a, b = stress_free_stretch(matk, (1 / gp,) * 3, tuple(ci / gc for ci in F0c), guess)
        guess = (a, b)
        detU = a * a * b
        out_m.append(m.copy())
        out_detU.append(detU)
    return np.array(out_m), np.array(out_detU)
