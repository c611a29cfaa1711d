"""Independent reference implementation of the solid-matrix material for DIAGONAL deformations.

Written from the seed paper's Appendix (Eqs. A2-A6) and Tables 2-3, without importing anything from
the ``cgfem`` package, so that the 3D finite-element code can be verified against it.

Units: mm, s, MPa (permeability in mm^2/(MPa s) = m^2/(Pa s) * 1e12).

Model
-----
Solid-matrix Cauchy stress (stress-balance hypothesis, Eq. 11):

    T^s = T^p(F_e^p) + T^c(F_e^c)

* PG (A2):   T^p = -alpha1 (det F_e^p)^(-alpha2) I
* COL (A3-A6): T^c = J^-1 mu (B - I)
                    + J^-1 F { sum_a k_a (lambda_a^2 - 1)^2 H(lambda_a - 1) a (x) a } F^T,
  J = det F_e^c, B = F_e^c F_e^cT, lambda_a^2 = a . (F^T F) a, nine fibre families
  E1 (gamma1), E2 (gamma2), E3 (gamma3), E+-12, E+-13, E+-23 (delta each).

For F_e = diag(f1, f2, f3):
    lambda_a^2 = sum_i f_i^2 a_i^2,
    [F a (x) a F^T]_ii = f_i^2 a_i^2,
and the off-diagonal terms of each +- pair cancel exactly (both members have the same stretch), so the
COL stress is diagonal as well:
    T^c_ii = ( mu (f_i^2 - 1) + sum_a k_a g(lambda_a^2) f_i^2 a_i^2 ) / (f1 f2 f3),
    g(x) = (x - 1)^2 H(x - 1).

Kinematics used by the 1D reference: F = diag(lam_r, lam_r, lam_z) from the FE reference, and per
layer/element constituent maps F_e^p = F H^p, F_e^c = F H^c with diagonal H (day 0: H^p = I,
H^c = F0c, the COL pre-stretch solving T^p(I) + T^c(F0c) = 0). Under isotropic growth
H^p = I / g_p and H^c = F0c / g_c.

Permeability (void ratio e = J / phi_s_ref - 1, J = lam_r^2 lam_z, e0 = phi_f0/phi_s0):
* "exponential" (Lai-Mow type):  k = k0 exp(M (e - e0) / (1 + e0))
* "holmes_mow"  (seed Eq. 6):     k = k0 (e/e0)^2 exp(M/2 [((1+e)/(1+e0))^2 - 1])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.optimize import fsolve

__all__ = ["Material1D", "fiber_families"]


def _g(x: float) -> float:
    """(x - 1)^2 H(x - 1) with x = lambda^2 (tension-only fibre term)."""
    return (x - 1.0) ** 2 if x > 1.0 else 0.0


def _dg(x: float) -> float:
    """d g / d x."""
    return 2.0 * (x - 1.0) if x > 1.0 else 0.0


def fiber_families(gamma1, gamma2, gamma3, delta, phi12_deg, phi13_deg, phi23_deg):
    """The nine fibre families as (modulus, a1^2, a2^2, a3^2, label).

    Only the squares of the direction components enter for diagonal F; the +/- members of each
    secondary pair are listed separately (each carries its own delta).
    """
    c12, s12 = math.cos(math.radians(phi12_deg)), math.sin(math.radians(phi12_deg))
    c13, s13 = math.cos(math.radians(phi13_deg)), math.sin(math.radians(phi13_deg))
    c23, s23 = math.cos(math.radians(phi23_deg)), math.sin(math.radians(phi23_deg))
    fams = [
        (gamma1, 1.0, 0.0, 0.0, "E1"),
        (gamma2, 0.0, 1.0, 0.0, "E2"),
        (gamma3, 0.0, 0.0, 1.0, "E3"),
    ]
    for sign in ("+", "-"):
        # E+-12 = cos(phi12) E1 +- sin(phi12) E2
        fams.append((delta, c12 * c12, s12 * s12, 0.0, f"E{sign}12"))
    for sign in ("+", "-"):
        # E+-13 = cos(phi13) E1 +- sin(phi13) E3
        fams.append((delta, c13 * c13, 0.0, s13 * s13, f"E{sign}13"))
    for sign in ("+", "-"):
        # E+-23 = cos(phi23) E2 +- sin(phi23) E3
        fams.append((delta, 0.0, c23 * c23, s23 * s23, f"E{sign}23"))
    return tuple(fams)


@dataclass(frozen=True)
class Material1D:
    """Day-0 material constants (seed Tables 2-3) and the diagonal stress / permeability functions."""

    alpha1: float = 0.046  # MPa
    alpha2: float = 2.02
    mu: float = 0.11  # MPa
    gamma1: float = 0.53  # MPa
    gamma2: float = 0.53  # MPa
    gamma3: float = 0.27  # MPa
    delta: float = 0.53  # MPa, each of the six secondary families
    phi12_deg: float = 45.0
    phi13_deg: float = 35.0
    phi23_deg: float = 35.0
    k0: float = 2.46e-3  # mm^2/(MPa s)  (= 2.46e-15 m^2/(Pa s))
    M: float = 8.88
    phi_s0: float = 0.114  # day-0 solid volume fraction (Table 2: 0.064 + 0.014 + 0.036)
    law: str = "exponential"  # "exponential" | "holmes_mow"
    _cache: dict = field(default_factory=dict, compare=False, repr=False, hash=False)

    def __post_init__(self):
        if self.law not in ("exponential", "holmes_mow"):
            raise ValueError(f"law: expected 'exponential' or 'holmes_mow', got {self.law!r}")

    # ------------------------------------------------------------------ constants
    @property
    def e0(self) -> float:
        """Day-0 void ratio e0 = phi_f0 / phi_s0 = 0.886 / 0.114."""
        return (1.0 - self.phi_s0) / self.phi_s0

    @cached_property
    def families(self):
        return fiber_families(self.gamma1, self.gamma2, self.gamma3, self.delta,
                              self.phi12_deg, self.phi13_deg, self.phi23_deg)

    # ------------------------------------------------------------------ constituent stresses
    def pg_stress(self, Jp: float) -> float:
        """PG partial stress (A2), the scalar multiplying I."""
        return -self.alpha1 * Jp ** (-self.alpha2)

    def col_stress_diag(self, f1: float, f2: float, f3: float):
        """Diagonal of T^c for F_e^c = diag(f1, f2, f3) (A3, A4, A6)."""
        J = f1 * f2 * f3
        q = (f1 * f1, f2 * f2, f3 * f3)
        t = [self.mu * (q[0] - 1.0), self.mu * (q[1] - 1.0), self.mu * (q[2] - 1.0)]
        for k, s1, s2, s3, _ in self.families:
            x = q[0] * s1 + q[1] * s2 + q[2] * s3  # lambda_a^2
            w = k * _g(x)
            if w != 0.0:
                t[0] += w * q[0] * s1
                t[1] += w * q[1] * s2
                t[2] += w * q[2] * s3
        return (t[0] / J, t[1] / J, t[2] / J)

    # ------------------------------------------------------------------ total solid stress
    def _stress_scalar(self, lam_z, Hp, Hc, lam_r):
        fp = (lam_r * Hp[0], lam_r * Hp[1], lam_z * Hp[2])
        fc = (lam_r * Hc[0], lam_r * Hc[1], lam_z * Hc[2])
        tp = self.pg_stress(fp[0] * fp[1] * fp[2])
        tc = self.col_stress_diag(*fc)
        return (tp + tc[0], tp + tc[1], tp + tc[2])

    def stress_diag(self, lam_z, Hp_diag=(1.0, 1.0, 1.0), Hc_diag=None, lam_r=1.0):
        """(T_rr, T_tt, T_zz) of the total solid-matrix Cauchy stress for F = diag(lam_r, lam_r, lam_z).

        ``Hc_diag`` defaults to the day-0 pre-stretch F0c. ``lam_z`` may be an array (then three
        arrays are returned).
        """
        Hp = tuple(float(x) for x in Hp_diag)
        Hc = self.prestretch() if Hc_diag is None else tuple(float(x) for x in Hc_diag)
        if np.ndim(lam_z) == 0:
            return self._stress_scalar(float(lam_z), Hp, Hc, float(lam_r))
        lz = np.asarray(lam_z, dtype=float)
        out = np.empty((3,) + lz.shape)
        for idx, v in np.ndenumerate(lz):
            out[(slice(None),) + idx] = self._stress_scalar(float(v), Hp, Hc, float(lam_r))
        return out[0], out[1], out[2]

    def _dTzz_scalar(self, lam_z, Hp, Hc, lam_r):
        # PG: T^p = -a1 Jp^-a2 with Jp proportional to lam_z  ->  dT/dlam = a1 a2 Jp^-a2 / lam_z
        Jp = lam_r * Hp[0] * lam_r * Hp[1] * lam_z * Hp[2]
        d_pg = self.alpha1 * self.alpha2 * Jp ** (-self.alpha2) / lam_z
        # COL: T_zz = N / J with f3 = lam_z Hc3, J = f1 f2 f3
        f1, f2, f3 = lam_r * Hc[0], lam_r * Hc[1], lam_z * Hc[2]
        q1, q2, q3 = f1 * f1, f2 * f2, f3 * f3
        J = f1 * f2 * f3
        N = self.mu * (q3 - 1.0)
        dN = 2.0 * self.mu * f3
        for k, s1, s2, s3, _ in self.families:
            if s3 == 0.0:
                continue
            x = q1 * s1 + q2 * s2 + q3 * s3
            g = _g(x)
            if x <= 1.0:
                continue
            N += k * g * q3 * s3
            # d/df3 [k g(x) f3^2 s3] = k [ g'(x) 2 f3 s3 * f3^2 s3 + g(x) 2 f3 s3 ]
            dN += k * (_dg(x) * 2.0 * f3 * s3 * q3 * s3 + g * 2.0 * f3 * s3)
        d_col = Hc[2] * (dN / J - N / (J * f3))
        return d_pg + d_col

    def dTzz_dlam(self, lam_z, Hp_diag=(1.0, 1.0, 1.0), Hc_diag=None, lam_r=1.0):
        """Analytic d T_zz / d lam_z at fixed lam_r (the confined tangent modulus)."""
        Hp = tuple(float(x) for x in Hp_diag)
        Hc = self.prestretch() if Hc_diag is None else tuple(float(x) for x in Hc_diag)
        if np.ndim(lam_z) == 0:
            return self._dTzz_scalar(float(lam_z), Hp, Hc, float(lam_r))
        lz = np.asarray(lam_z, dtype=float)
        return np.vectorize(lambda v: self._dTzz_scalar(float(v), Hp, Hc, float(lam_r)))(lz)

    # ------------------------------------------------------------------ day-0 pre-stretch
    def prestretch(self):
        """F0c = diag(c1, c1, c3) solving T^p(I) + T^c(F0c) = 0, i.e. T^c(F0c) = alpha1 I.

        Returns the diagonal as a tuple (c1, c1, c3). Solved once (2 unknowns, fsolve) and cached.
        """
        if "F0c" not in self._cache:
            def resid(x):
                c1, c3 = x
                t = self.col_stress_diag(c1, c1, c3)
                tp = self.pg_stress(1.0)
                return [tp + t[0], tp + t[2]]

            sol, info, ier, msg = fsolve(resid, [1.05, 1.05], xtol=1e-13, full_output=True)
            # fsolve may report "no further improvement" at machine precision; judge by the residual.
            if max(abs(r) for r in resid(sol)) > 1e-13:
                raise RuntimeError(f"prestretch: fsolve failed ({msg})")
            c1, c3 = float(sol[0]), float(sol[1])
            self._cache["F0c"] = (c1, c1, c3)
        return self._cache["F0c"]

    # ------------------------------------------------------------------ permeability
    def void_ratio(self, lam_z, phi_s_ref=None, lam_r=1.0):
        """e = J / phi_s_ref - 1 with J = lam_r^2 lam_z (phi_s_ref: solid volume per reference volume)."""
        phi = self.phi_s0 if phi_s_ref is None else phi_s_ref
        return lam_r * lam_r * lam_z / phi - 1.0

    def permeability_from_e(self, e):
        """k(e) in mm^2/(MPa s) for the selected law (zero for e <= 0 under Holmes-Mow)."""
        e0 = self.e0
        if self.law == "exponential":
            return self.k0 * np.exp(self.M * (e - e0) / (1.0 + e0))
        r = (1.0 + e) / (1.0 + e0)
        k = self.k0 * (e / e0) ** 2 * np.exp(0.5 * self.M * (r * r - 1.0))
        return np.where(np.asarray(e) > 0.0, k, 0.0) if np.ndim(e) else (k if e > 0.0 else 0.0)

    def permeability(self, lam_z, phi_s_ref=None, lam_r=1.0):
        e = self.void_ratio(lam_z, phi_s_ref, lam_r)
        if np.ndim(e) == 0:
            e = float(e)
            e0 = self.e0
            if self.law == "exponential":
                return self.k0 * math.exp(self.M * (e - e0) / (1.0 + e0))
            if e <= 0.0:
                return 0.0
            r = (1.0 + e) / (1.0 + e0)
            return self.k0 * (e / e0) ** 2 * math.exp(0.5 * self.M * (r * r - 1.0))
        return self.permeability_from_e(e)

    # ------------------------------------------------------------------ confined compression
    def aggregate_modulus(self, strain, Hp_diag=(1.0, 1.0, 1.0), Hc_diag=None):
        """Secant aggregate modulus H_A(eps) = |T_zz(1 - eps)| / eps (drained, confined, lam_r = 1)."""
        return abs(self.stress_diag(1.0 - strain, Hp_diag, Hc_diag)[2]) / strain

    def with_law(self, law: str) -> "Material1D":
        from dataclasses import replace
        return replace(self, law=law, _cache={})
