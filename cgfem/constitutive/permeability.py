"""Strain-dependent permeability k(J) in mm^2/(MPa s) and dk/dJ, per quadrature point.

Void ratio (Eq. 5) from the FE-reference Jacobian: e = J/phi_s_ref - 1, where phi_s_ref is the
solid volume per FE-reference volume of the element (day 0: phi_s0 = 1 - water fraction), so
de/dJ = 1/phi_s_ref. k0, M, e0 = (1 - phi_s0)/phi_s0 are the day-0 constants (docs/guide-run.md, "Outputs").

law 0 "exponential" (Lai-Mow type; paper default, docs/theory.md §1):
    k = k0 exp(M (e - e0)/(1 + e0)),         d ln k/dJ = M / (phi_s_ref (1 + e0))
law 1 "holmes_mow" (Eq. 6 as printed):
    k = k0 (e/e0)^2 exp(M/2 [((1 + e)/(1 + e0))^2 - 1]),
    d ln k/dJ = [2/e + M (1 + e)/(1 + e0)^2] / phi_s_ref
Pore collapse J <= phi_s_ref (e <= 0): k = dk/dJ = 0 and status 1.
"""

import numpy as np
from numba import njit, prange

LAW_EXPONENTIAL = 0
LAW_HOLMES_MOW = 1
#: config name -> integer code passed to the kernels
LAW_CODES = {"exponential": LAW_EXPONENTIAL, "holmes_mow": LAW_HOLMES_MOW}


@njit(cache=True)
def permeability_scalar(J, phi_s_ref, law, k0, M, e0):
    """(k, dk/dJ) at one point; (0, 0) on pore collapse (J <= phi_s_ref) or an unknown law."""
    if not J > phi_s_ref:
        return 0.0, 0.0
    e = J / phi_s_ref - 1.0
    if law == LAW_EXPONENTIAL:
        k = k0 * np.exp(M * (e - e0) / (1.0 + e0))
        return k, k * M / ((1.0 + e0) * phi_s_ref)
    if law == LAW_HOLMES_MOW:
        r = (1.0 + e) / (1.0 + e0)
        k = k0 * (e / e0) ** 2 * np.exp(0.5 * M * (r * r - 1.0))
        return k, k * (2.0 / e + M * (1.0 + e) / ((1.0 + e0) * (1.0 + e0))) / phi_s_ref
    return 0.0, 0.0


@njit(cache=True, parallel=True)
def permeability(J, phi_s_ref, law, k0, M, e0, k, dkdJ, status):
    """k, dk/dJ (nel, nqp) [mm^2/(MPa s)] from J (nel, nqp) and phi_s_ref (nel,); status int8
    (0 ok, 1 pore collapse J <= phi_s_ref, where k = dk/dJ = 0)."""
    nel, nqp = J.shape[0], J.shape[1]
    for e in prange(nel):
        ps = phi_s_ref[e]
        for q in range(nqp):
            kk, dk = permeability_scalar(J[e, q], ps, law, k0, M, e0)
            k[e, q] = kk
            dkdJ[e, q] = dk
            status[e, q] = 0 if J[e, q] > ps else 1
