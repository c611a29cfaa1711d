"""Independent 1D reference solutions (plain numpy/scipy; nothing imported from ``cgfem``).

1. Steady permeation of a radially confined layer (the exact 1D reduction of the 3D bioreactor problem).
2. Drained confined equilibrium without flow (``equilibrium_1d``).
3. Terzaghi small-strain consolidation series.

Units: mm, s, MPa; permeability mm^2/(MPa s); Darcy flux mm/s (0.5 um/s = 5e-4 mm/s).

Steady permeation (derivation)
------------------------------
Lagrangian coordinate Z in [0, H0] from the drain (Z = 0, p = 0, fixed) to the supply face
(Z = H0, porous platen at current height h). F = diag(lam_r, lam_r, lam(Z)); steady state means the
solid is at rest, so the Darcy flux w = phi^f (v^f - v^s) is uniform (continuity) with magnitude v,
flowing from supply to drain (-z direction). Then

    equilibrium:  d/dz (T^s_zz - p) = 0      ->  T^s_zz(lam(Z)) = C + p(Z),  C uniform
    Darcy:        dp/dz = v / k(lam)         ->  dp/dZ = lam v / k(lam)     (dz = lam dZ)
    constraint:   int_0^H0 lam dZ = h

so with sigma = T_zz(lam):  d lam / dZ = lam v / (k(lam) T_zz'(lam))          ("Z form")
or equivalently              dZ / d lam = k(lam) T_zz'(lam) / (lam v)          ("lam form")
inside each row (T_zz is strictly increasing in lam). sigma = C + p is continuous across rows, lam
jumps where the material changes. C (= drain solid stress, since p(0) = 0) is found by shooting:
the height int lam dZ is strictly increasing in C (solutions of the autonomous ODE for sigma keep their
order), so the root is bracketed between the pore-collapse limit (lam -> phi_s_ref / lam_r^2, e -> 0 at
the drain) and C = max_i T_i(h / H0). If the height already exceeds h in the collapse limit, no
steady state exists and ``NoSteadyStateError`` is raised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .material_1d import Material1D

__all__ = [
    "NoSteadyStateError",
    "MaterialRow",
    "LinearRow",
    "day0_rows",
    "grown_row_spec",
    "make_rows",
    "solve_permeation",
    "PermeationResult",
    "equilibrium_1d",
    "EquilibriumResult",
    "max_steady_velocity",
    "terzaghi_pressure",
    "terzaghi_pressure_double",
    "terzaghi_degree_of_consolidation",
    "terzaghi_settlement",
]

H0_DEFAULT = 0.29  # mm, reference (day-0, stress-free) height
H_PLATEN_DEFAULT = 0.25  # mm, platen height in the bioreactor
COLLAPSE_MARGIN = 1e-9  # relative margin above lam_min used for the pore-collapse limit


class NoSteadyStateError(RuntimeError):
    """No steady permeation state exists for the requested flux and platen height."""


# =====================================================================================================
# Rows (layers of equal material)
# =====================================================================================================
class MaterialRow:
    """One layer of the cartilage model: diagonal H^p, H^c and solid volume per reference volume."""

    def __init__(self, material: Material1D, Hp_diag, Hc_diag, phi_s_ref: float, lam_r: float = 1.0):
        self.material = material
        self.Hp = tuple(float(x) for x in Hp_diag)
        self.Hc = tuple(float(x) for x in Hc_diag)
        self.phi_s_ref = float(phi_s_ref)
        self.lam_r = float(lam_r)
        # pore collapse: J = lam_r^2 lam = phi_s_ref  (e = 0)
        self.lam_min = self.phi_s_ref / (self.lam_r * self.lam_r)

    def Tzz(self, lam: float) -> float:
        return self.material._stress_scalar(lam, self.Hp, self.Hc, self.lam_r)[2]

    def Trr(self, lam: float) -> float:
        return self.material._stress_scalar(lam, self.Hp, self.Hc, self.lam_r)[0]

    def dTzz(self, lam: float) -> float:
        return self.material._dTzz_scalar(lam, self.Hp, self.Hc, self.lam_r)

    def k(self, lam: float) -> float:
        return self.material.permeability(lam, self.phi_s_ref, self.lam_r)

    def e(self, lam: float) -> float:
        return self.material.void_ratio(lam, self.phi_s_ref, self.lam_r)


class LinearRow:
    """Linear confined material T_zz = H_A (lam - 1) with Lai-Mow k = k0 exp(M (lam - 1)).

    Used for the classical small-strain closed-form checks. T_rr is reported as 0, e as lam - 1
    (the dilatation).
    """

    def __init__(self, H_A: float, k0: float, M: float, lam_min: float = 0.0):
        self.H_A, self.k0, self.M = float(H_A), float(k0), float(M)
        self.lam_min = float(lam_min)

    def Tzz(self, lam):
        return self.H_A * (lam - 1.0)

    def Trr(self, lam):
        return 0.0

    def dTzz(self, lam):
        return self.H_A

    def k(self, lam):
        return self.k0 * math.exp(self.M * (lam - 1.0))

    def e(self, lam):
        return lam - 1.0


def day0_rows(n_layers: int = 12, material: Material1D | None = None):
    """Row specs (Hp_diag, Hc_diag, phi_s_ref) of the homogeneous day-0 specimen."""
    mat = material or Material1D()
    return [((1.0, 1.0, 1.0), mat.prestretch(), mat.phi_s0) for _ in range(n_layers)]


def grown_row_spec(material: Material1D, g_p: float, g_c: float, phi_s_ref: float):
    """Row spec after isotropic growth: H^p = I / g_p, H^c = F0c / g_c (g = linear growth stretch)."""
    c = material.prestretch()
    return ((1.0 / g_p,) * 3, tuple(ci / g_c for ci in c), phi_s_ref)


def make_rows(rows, material: Material1D | None = None, lam_r: float = 1.0):
    """Turn specs (Hp_diag, Hc_diag, phi_s_ref) into row objects; row objects pass through."""
    mat = material or Material1D()
    out = []
    for r in rows:
        if hasattr(r, "Tzz"):
            out.append(r)
        else:
            Hp, Hc, phi = r
            out.append(MaterialRow(mat, Hp, Hc, phi, lam_r))
    return out


def _bounds(n: int, H0: float, thicknesses):
    if thicknesses is None:
        return np.linspace(0.0, H0, n + 1)
    t = np.asarray(thicknesses, dtype=float)
    if t.shape != (n,) or np.any(t <= 0):
        raise ValueError("thicknesses: expected one positive value per row")
    b = np.concatenate([[0.0], np.cumsum(t)])
    if not math.isclose(b[-1], H0, rel_tol=1e-12):
        raise ValueError(f"thicknesses: sum {b[-1]} != H0 {H0}")
    b[-1] = H0
    return b


def _lam_floor(row) -> float:
    return max(row.lam_min * (1.0 + COLLAPSE_MARGIN), 1e-9)


def _collapse_stress(row) -> float:
    return row.Tzz(_lam_floor(row))


def _lam_of_sigma(row, sigma: float):
    """Monotone inverse of T_zz on (lam_min, inf); None if sigma is below the pore-collapse stress."""
    lo = _lam_floor(row)
    t_lo = row.Tzz(lo)
    if sigma < t_lo:
        return None
    if sigma == t_lo:
        return lo
    hi = max(1.0, 2.0 * lo)
    while row.Tzz(hi) < sigma:
        hi *= 2.0
        if hi > 1e6:
            raise RuntimeError("inverse stress: no bracket (stress too large)")
    return brentq(lambda x: row.Tzz(x) - sigma, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=500)


# =====================================================================================================
# Marching one shooting trial
# =====================================================================================================
def _march_lam(C, rows, bounds, v, small_strain, rtol, atol):
    """Integrate in lam (dZ/dlam = k T' / (fac v)); robust up to pore collapse. Returns
    (height, supply_sigma) or None when some row is entered below its collapse stress."""
    sigma = C
    height = 0.0
    for i, row in enumerate(rows):
        lam_a = _lam_of_sigma(row, sigma)
        if lam_a is None:
            return None
        dZ = bounds[i + 1] - bounds[i]

        def rhs(lam, y, row=row):
            fac = 1.0 if small_strain else lam
            dZdl = row.k(lam) * row.dTzz(lam) / (fac * v)
            return [dZdl, lam * dZdl]

        def ev(lam, y, dZ=dZ):
            return y[0] - dZ

        ev.terminal = True
        ev.direction = 1.0

        g0 = rhs(lam_a, None)[0]
        span = 1.5 * dZ / g0 if g0 > 0 else 1.0
        span = min(max(span, 1e-12 * lam_a), 1.0)
        lam0, y0 = lam_a, [0.0, 0.0]
        for _ in range(200):
            sol = solve_ivp(rhs, (lam0, lam0 + span), y0, method="DOP853", rtol=rtol, atol=atol,
                            events=ev)
            if sol.status == -1:
                raise RuntimeError(f"lam-form integration failed: {sol.message}")
            if sol.t_events[0].size:
                lam_b = float(sol.t_events[0][0])
                z_b = float(sol.y_events[0][0][1])
                break
            lam0, y0 = float(sol.t[-1]), sol.y[:, -1].tolist()
            span *= 2.0
        else:
            raise RuntimeError("lam-form integration: row end not reached")
        height += z_b
        sigma = row.Tzz(lam_b)
    return height, sigma


@dataclass
class _Segment:
    row: int
    Za: float
    Zb: float
    sol: object  # OdeSolution over [Za, Zb], state [lam, z, p_int]


def _march_z(C, rows, bounds, v, small_strain, rtol, atol, substeps=1, max_step=np.inf, dense=False):
    """Integrate in Z (dlam/dZ = fac v / (k T')), state [lam, z, p_darcy]. Returns
    (height, supply_sigma, p_darcy_end, segments) or None if inadmissible."""
    sigma = C
    z = 0.0
    p_int = 0.0
    segs = []
    for i, row in enumerate(rows):
        lam = _lam_of_sigma(row, sigma)
        if lam is None:
            return None

        lam_floor = _lam_floor(row)

        def rhs(Z, y, row=row, lam_floor=lam_floor):
            # Runge-Kutta stages may probe slightly below the row's entry stretch; keep them above
            # pore collapse (the accepted solution is increasing in Z, so this never binds there).
            lam_ = max(y[0], lam_floor)
            fac = 1.0 if small_strain else lam_
            k = row.k(lam_)
            dp = fac * v / k
            return [dp / row.dTzz(lam_), lam_, dp]

        edges = np.linspace(bounds[i], bounds[i + 1], substeps + 1)
        y = [lam, z, p_int]
        for a, b in zip(edges[:-1], edges[1:]):
            sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=rtol, atol=atol, max_step=max_step,
                            dense_output=dense)
            if sol.status != 0:
                raise RuntimeError(f"Z-form integration failed: {sol.message}")
            y = sol.y[:, -1].tolist()
            if dense:
                segs.append(_Segment(i, float(a), float(b), sol.sol))
        lam, z, p_int = y
        sigma = row.Tzz(lam)
    return z, sigma, p_int, segs


# =====================================================================================================
# Results
# =====================================================================================================
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


@dataclass
class PermeationResult:
    v: float  # Darcy flux magnitude, mm/s
    h: float  # platen height, mm (current height of the layer)
    H0: float
    C: float  # uniform total axial stress = drain solid stress (p(0) = 0), MPa
    pressure_drop: float  # p at the supply face from the integrated Darcy law, MPa
    supply_stress: float  # T^s_zz at Z = H0, MPa
    rows: list
    Z_bounds: np.ndarray
    segments: list = field(repr=False)
    height: float = 0.0  # int lam dZ from the Z-form profile (should equal h)
    # p(H0) = T_zz(lam(H0)) - C from the equilibrium relation (equals pressure_drop to integration
    # accuracy; less precise at tiny flux, where it is a small difference of two stresses)
    pressure_drop_equilibrium: float = 0.0
    small_strain: bool = False
    centroid: dict = field(default_factory=dict)  # values at row-centroid Z
    average: dict = field(default_factory=dict)  # reference-volume (Z) averages per row

    @property
    def drain_stress(self) -> float:
        return self.C

    @property
    def n_rows(self) -> int:
        return len(self.rows)

    @property
    def Z_centroid(self) -> np.ndarray:
        return 0.5 * (self.Z_bounds[:-1] + self.Z_bounds[1:])

    # ----------------------------------------------------------------- pointwise evaluation
    def _seg_of(self, Z: float) -> _Segment:
        for s in self.segments:
            if Z <= s.Zb:
                return s
        return self.segments[-1]

    def state(self, Z):
        """[lam, z, p_darcy] at reference coordinate Z (scalar)."""
        Zf = float(min(max(Z, 0.0), self.H0))
        return self._seg_of(Zf).sol(Zf)

    def _field(self, Z, fn: Callable):
        if np.ndim(Z) == 0:
            Zf = float(min(max(Z, 0.0), self.H0))
            s = self._seg_of(Zf)
            lam = float(s.sol(Zf)[0])
            return fn(self.rows[s.row], lam, s.sol(Zf))
        return np.array([self._field(float(x), fn) for x in np.ravel(Z)]).reshape(np.shape(Z))

    def lam(self, Z):
        return self._field(Z, lambda r, l, y: l)

    def z(self, Z):
        return self._field(Z, lambda r, l, y: float(y[1]))

    def p(self, Z):
        """Pore pressure from equilibrium, p = T_zz(lam) - C."""
        return self._field(Z, lambda r, l, y: r.Tzz(l) - self.C)

    def p_darcy(self, Z):
        """Pore pressure from the integrated Darcy law (independent of the equilibrium relation)."""
        return self._field(Z, lambda r, l, y: float(y[2]))

    def T_zz(self, Z):
        return self._field(Z, lambda r, l, y: r.Tzz(l))

    def T_rr(self, Z):
        return self._field(Z, lambda r, l, y: r.Trr(l))

    def k(self, Z):
        return self._field(Z, lambda r, l, y: r.k(l))

    def e(self, Z):
        return self._field(Z, lambda r, l, y: r.e(l))

    def tresca(self, Z):
        """T_max - T_min of the solid stress (T_rr = T_tt): |T_rr - T_zz|."""
        return self._field(Z, lambda r, l, y: abs(r.Trr(l) - r.Tzz(l)))

    def profile(self, n_per_row: int = 20) -> dict:
        """Arrays sampled at n_per_row + 1 points in every row (row boundaries duplicated, so the
        lam jump at a material interface is visible)."""
        out = {k: [] for k in ("Z", "z", "lam", "p", "T_rr", "T_zz", "k", "e")}
        for s in self.segments:
            row = self.rows[s.row]
            for Z in np.linspace(s.Za, s.Zb, n_per_row + 1):
                y = s.sol(Z)
                lam = float(y[0])
                out["Z"].append(Z)
                out["z"].append(float(y[1]))
                out["lam"].append(lam)
                out["p"].append(row.Tzz(lam) - self.C)
                out["T_rr"].append(row.Trr(lam))
                out["T_zz"].append(row.Tzz(lam))
                out["k"].append(row.k(lam))
                out["e"].append(row.e(lam))
        return {k: np.asarray(v) for k, v in out.items()}

    def _fill_row_values(self):
        names = ("lam", "z", "p", "T_rr", "T_zz", "k", "e", "tresca")

        def vals(row, y):
            lam = float(y[0])
            trr, tzz = row.Trr(lam), row.Tzz(lam)
            return (lam, float(y[1]), tzz - self.C, trr, tzz, row.k(lam), row.e(lam), abs(trr - tzz))

        cen = {n: np.zeros(self.n_rows) for n in names}
        avg = {n: np.zeros(self.n_rows) for n in names}
        for i in range(self.n_rows):
            Za, Zb = self.Z_bounds[i], self.Z_bounds[i + 1]
            row = self.rows[i]
            Zc = 0.5 * (Za + Zb)
            for n, val in zip(names, vals(row, self.state(Zc))):
                cen[n][i] = val
            acc = np.zeros(len(names))
            for x, w in zip(_GL_X, _GL_W):
                Zq = Zc + 0.5 * (Zb - Za) * x
                # evaluate on the segment that owns this row (avoid boundary ambiguity)
                seg = [s for s in self.segments if s.row == i and s.Za <= Zq <= s.Zb][0]
                acc += 0.5 * w * np.asarray(vals(row, seg.sol(Zq)))
            for n, val in zip(names, acc):
                avg[n][i] = val
        self.centroid, self.average = cen, avg


@dataclass
class EquilibriumResult:
    h: float
    H0: float
    C: float  # uniform drained axial stress T_zz, MPa
    rows: list
    Z_bounds: np.ndarray
    lam: np.ndarray
    T_rr: np.ndarray
    T_zz: np.ndarray
    k: np.ndarray
    e: np.ndarray
    z_bounds: np.ndarray

    @property
    def tresca(self):
        return np.abs(self.T_rr - self.T_zz)


# =====================================================================================================
# Solvers
# =====================================================================================================
def _prepare(rows, material, n_layers, H0, thicknesses, lam_r):
    mat = material or Material1D()
    if rows is None:
        rows = day0_rows(n_layers, mat)
    rows = make_rows(rows, mat, lam_r)
    if not rows:
        raise ValueError("rows: expected at least one row")
    return rows, _bounds(len(rows), H0, thicknesses)


def _admissible_C_min(march, rows):
    """Smallest drain stress C for which every row is entered above its pore-collapse stress."""
    c0 = _collapse_stress(rows[0])
    if march(c0) is not None:
        return c0
    c_safe = max(_collapse_stress(r) for r in rows)  # sigma >= C everywhere, so this is admissible
    lo, hi = c0, c_safe
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if march(mid) is None:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-14 * max(1.0, abs(hi)):
            break
    return hi


def solve_permeation(v: float, rows=None, *, h: float = H_PLATEN_DEFAULT, H0: float = H0_DEFAULT,
                     material: Material1D | None = None, n_layers: int = 12, thicknesses=None,
                     lam_r: float = 1.0, supply: str = "platen", small_strain: bool = False,
                     shoot_form: str = "lam", rtol: float = 1e-11, atol: float = 1e-14,
                     substeps: int = 1, max_step: float = np.inf) -> PermeationResult:
    """Steady 1D permeation with Darcy flux magnitude ``v`` (mm/s) from the supply (Z = H0) to the
    drain (Z = 0, p = 0).

    rows: list of (Hp_diag, Hc_diag, phi_s_ref) specs or row objects (default: ``n_layers`` day-0 rows),
    ordered from the drain (row 0) to the supply face. thicknesses: reference row thicknesses
    (default equal, summing to H0).
    supply: "platen" -> int lam dZ = h (bioreactor); "free" -> traction-free solid at the supply face,
    T_zz(H0) = 0 (classical free-upstream permeation; h is then an output).
    small_strain: use dp/dZ = v / k (drop the lam factor of the current-configuration Darcy law).
    shoot_form: "lam" (integrate dZ/dlam; robust to pore collapse) or "z" (integrate dlam/dZ).
    Raises NoSteadyStateError when no steady state exists.
    """
    if not v > 0.0:
        raise ValueError("v: expected a positive Darcy flux (use equilibrium_1d for v = 0)")
    if supply not in ("platen", "free"):
        raise ValueError("supply: expected 'platen' or 'free'")
    rows, bounds = _prepare(rows, material, n_layers, H0, thicknesses, lam_r)

    if shoot_form == "lam":
        def march(C):
            return _march_lam(C, rows, bounds, v, small_strain, rtol, atol)
    elif shoot_form == "z":
        def march(C):
            r = _march_z(C, rows, bounds, v, small_strain, rtol, atol, substeps, max_step)
            return None if r is None else (r[0], r[1])
    else:
        raise ValueError("shoot_form: expected 'lam' or 'z'")

    if supply == "platen":
        lam_avg = h / H0
        for i, r in enumerate(rows):
            if lam_avg <= r.lam_min:
                raise NoSteadyStateError(
                    f"no steady state: platen stretch h/H0 = {lam_avg:.6g} is below the pore-collapse "
                    f"stretch {r.lam_min:.6g} of row {i}")

        def G(C):
            res = march(C)
            return res[0] - h
    else:
        def G(C):
            res = march(C)
            return res[1]  # supply solid stress, target 0

    C_min = _admissible_C_min(march, rows)
    G_min = G(C_min)
    if G_min > 0.0:
        what = (f"the current height would still be {G_min + h:.6g} mm > h = {h:.6g} mm"
                if supply == "platen" else
                f"the supply solid stress would still be {G_min:.6g} MPa > 0")
        raise NoSteadyStateError(
            f"no steady permeation state at v = {v * 1e3:.6g} um/s: even with the drain-side pores "
            f"collapsed (e -> 0 at the drain, drain solid stress {C_min:.6g} MPa) {what}; "
            f"the permeability law cannot carry this flux (see max_steady_velocity)")

    if supply == "platen":
        C_hi = max(r.Tzz(lam_avg) for r in rows)  # then lam(Z) >= h/H0 everywhere
    else:
        C_hi = 0.0  # supply stress = C + dp > 0
    C_hi = max(C_hi, C_min + 1e-12)
    step = 1e-3
    while G(C_hi) < 0.0:  # safety (should not trigger)
        C_hi += step
        step *= 2.0
    if G_min == 0.0:
        C = C_min
    else:
        C = brentq(G, C_min, C_hi, xtol=1e-15, rtol=1e-15, maxiter=500)

    out = _march_z(C, rows, bounds, v, small_strain, rtol, atol, substeps, max_step, dense=True)
    if out is None:
        raise NoSteadyStateError("profile integration entered a collapsed row (critical flux)")
    height, sigma_end, p_darcy, segs = out
    res = PermeationResult(v=v, h=h if supply == "platen" else height, H0=H0, C=C,
                           pressure_drop=p_darcy, supply_stress=sigma_end, rows=rows,
                           Z_bounds=bounds, segments=segs, height=height,
                           pressure_drop_equilibrium=sigma_end - C, small_strain=small_strain)
    res._fill_row_values()
    return res


def equilibrium_1d(h: float, rows=None, *, H0: float = H0_DEFAULT, material: Material1D | None = None,
                   n_layers: int = 12, thicknesses=None, lam_r: float = 1.0) -> EquilibriumResult:
    """Drained confined equilibrium without flow: uniform T_zz = C, sum_i lam_i dZ_i = h."""
    rows, bounds = _prepare(rows, material, n_layers, H0, thicknesses, lam_r)
    dZ = np.diff(bounds)

    def height(C):
        lams = [_lam_of_sigma(r, C) for r in rows]
        if any(l is None for l in lams):
            return -np.inf
        return float(np.dot(lams, dZ))

    C_lo = max(_collapse_stress(r) for r in rows)
    lam_avg = h / H0
    if any(lam_avg <= r.lam_min for r in rows) or height(C_lo) - h > 0.0:
        raise NoSteadyStateError(f"no drained equilibrium at h = {h} mm (pore collapse)")
    C_hi = max(r.Tzz(lam_avg) for r in rows)
    C_hi = max(C_hi, C_lo + 1e-12)
    f_hi = height(C_hi) - h
    if abs(f_hi) <= 1e-15 * h:  # homogeneous rows: lam = h/H0 exactly
        C = C_hi
    else:
        step = 1e-9
        while f_hi < 0.0:  # rounding in the inverse; widen slightly
            C_hi += step
            step *= 2.0
            f_hi = height(C_hi) - h
        C = brentq(lambda c: height(c) - h, C_lo, C_hi, xtol=1e-15, rtol=1e-15, maxiter=500)
    lam = np.array([_lam_of_sigma(r, C) for r in rows])
    return EquilibriumResult(
        h=h, H0=H0, C=C, rows=rows, Z_bounds=bounds, lam=lam,
        T_rr=np.array([r.Trr(l) for r, l in zip(rows, lam)]),
        T_zz=np.array([r.Tzz(l) for r, l in zip(rows, lam)]),
        k=np.array([r.k(l) for r, l in zip(rows, lam)]),
        e=np.array([r.e(l) for r, l in zip(rows, lam)]),
        z_bounds=np.concatenate([[0.0], np.cumsum(lam * dZ)]))


def max_steady_velocity(rows=None, *, h: float = H_PLATEN_DEFAULT, H0: float = H0_DEFAULT,
                        material: Material1D | None = None, n_layers: int = 12, thicknesses=None,
                        lam_r: float = 1.0, v_bracket=(1e-7, 1e-1), rtol: float = 1e-11,
                        atol: float = 1e-14, xtol: float = 1e-12) -> float:
    """Largest Darcy flux (mm/s) with a steady state: the flux at which the drain-side pore-collapse
    profile has exactly the platen height h (the collapse-limit height increases with v)."""
    rows, bounds = _prepare(rows, material, n_layers, H0, thicknesses, lam_r)

    def excess(v):
        march = lambda C: _march_lam(C, rows, bounds, v, False, rtol, atol)  # noqa: E731
        C_min = _admissible_C_min(march, rows)
        return march(C_min)[0] - h

    lo, hi = v_bracket
    if excess(lo) > 0.0:
        return 0.0
    while excess(hi) < 0.0:
        hi *= 10.0
        if hi > 1e3:
            return math.inf
    return brentq(excess, lo, hi, xtol=xtol, rtol=1e-12)


# =====================================================================================================
# Terzaghi consolidation
# =====================================================================================================
def terzaghi_pressure(z, t, H, c_v, p0, n_terms: int = 200):
    """Excess pore pressure of a layer of thickness H drained at z = H (loaded face, p = 0) and
    impermeable at z = 0 (z measured from the impermeable base), after a step load producing a uniform
    initial excess pressure p0; c_v = H_A k:

        p = sum_m (-1)^m 4 p0 / ((2m+1) pi) cos((2m+1) pi z / (2H)) exp(-(2m+1)^2 pi^2 c_v t / (4 H^2)).

    Each cos term vanishes at z = H and has zero slope at z = 0. NOTE the alternating sign: the
    cosine-series coefficient of the constant p0 is (2/H) int_0^H p0 cos(a_m z) dz = 2 p0 sin(a_m H)/(a_m H)
    = (-1)^m 4 p0 / ((2m+1) pi). Without (-1)^m the series diverges at z = 0, t = 0 (harmonic series).
    Equivalently, with zeta = H - z measured from the drained face: sum_m 4 p0/((2m+1) pi) sin(a_m zeta) ...
    (the classical textbook form).
    """
    z = np.asarray(z, dtype=float)
    m = np.arange(n_terms)
    a = (2 * m + 1) * np.pi / (2.0 * H)  # eigenvalues
    coef = (-1.0) ** m * 4.0 * p0 / ((2 * m + 1) * np.pi)
    decay = np.exp(-(a * a) * c_v * t)
    return np.tensordot(np.cos(np.multiply.outer(z, a)), coef * decay, axes=([-1], [0]))


def terzaghi_pressure_double(z, t, L, c_v, p0, n_terms: int = 200):
    """Layer of thickness L drained at both faces (p = 0 at z = 0 and z = L):
    p = sum_m 4 p0/((2m+1) pi) sin((2m+1) pi z / L) exp(-(2m+1)^2 pi^2 c_v t / L^2)."""
    z = np.asarray(z, dtype=float)
    m = np.arange(n_terms)
    a = (2 * m + 1) * np.pi / L
    coef = 4.0 * p0 / ((2 * m + 1) * np.pi)
    decay = np.exp(-(a * a) * c_v * t)
    return np.tensordot(np.sin(np.multiply.outer(z, a)), coef * decay, axes=([-1], [0]))


def terzaghi_degree_of_consolidation(T_v, n_terms: int = 200):
    """U(T_v) = 1 - sum_m 8/((2m+1)^2 pi^2) exp(-(2m+1)^2 pi^2 T_v / 4), T_v = c_v t / H_dr^2
    (H_dr = drainage path: H for one drained face, L/2 for both). U = 1 - mean(p)/p0."""
    T_v = np.asarray(T_v, dtype=float)
    m = np.arange(n_terms)
    n2 = (2 * m + 1) ** 2
    terms = 8.0 / (n2 * np.pi ** 2) * np.exp(-np.multiply.outer(T_v, n2) * np.pi ** 2 / 4.0)
    return 1.0 - terms.sum(axis=-1)


def terzaghi_settlement(t, H, c_v, p0, H_A, n_terms: int = 200, both_faces: bool = False):
    """Surface settlement s(t) = U(T_v) p0 H / H_A (small strain, linear confined modulus H_A)."""
    H_dr = 0.5 * H if both_faces else H
    return terzaghi_degree_of_consolidation(c_v * np.asarray(t, dtype=float) / H_dr ** 2, n_terms) * p0 * H / H_A
