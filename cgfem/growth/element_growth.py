"""The element growth routine (EGR), paper Sec. 2.4-2.5, Eqs. (13)-(18), in numba over elements.

Per element we store the map U from the FE reference (day-0 mesh) to the element's stress-free
configuration kappa_r and the constituent elastic tensors F0^alpha at kappa_r (day 0: U = I,
F0^p = I, F0^c = the collagen prestretch). One increment with growth tensors dFg^alpha = g_alpha I:

    solve  T^p(dF dFg^p^-1 F0^p) + T^c(dF dFg^c^-1 F0^c) = 0  for symmetric dF       (Eqs. 13, 14)
    F0^alpha <- dF dFg^alpha^-1 F0^alpha                                              (Eq. 17)
    U <- dF U                                                    (stress-free map, cf. Eq. 15)

The FE solver needs only H^alpha = U^-1 F0^alpha (F_e^alpha = F H^alpha for any FE deformation F);
for isotropic growth H^alpha <- H^alpha / g_alpha, independent of dF (docs/theory.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from cgfem.constitutive.kernels import stress_free_stretch

STATUS_OK = 0
STATUS_NO_CONVERGENCE = 1


@njit(cache=True)
def _inv(A):
    return np.linalg.inv(A)


@njit(cache=True, parallel=True)
def grow_elements(U, F0p, F0c, gp, gc, alpha1, alpha2, mu, fib_dir, fib_mod, tol, max_iter,
                  dF, U_new, F0p_new, F0c_new, iterations, status):
    """One growth increment of every element (prange). gp, gc (nel,) linear growth stretches
    (dFg^alpha = g I, g = J_g^(1/3)). Outputs: dF, U_new, F0p_new, F0c_new (nel,3,3),
    iterations (nel,) int32, status (nel,) int8 (0 ok, 1 no local convergence)."""
    for e in prange(U.shape[0]):
        Gp = F0p[e] / gp[e]
        Gc = F0c[e] / gc[e]
        d, it, ok = stress_free_stretch(Gp, Gc, alpha1, alpha2, mu, fib_dir, fib_mod, tol, max_iter)
        iterations[e] = it
        status[e] = STATUS_OK if ok else STATUS_NO_CONVERGENCE
        dF[e] = d
        U_new[e] = d @ U[e]
        F0p_new[e] = d @ Gp
        F0c_new[e] = d @ Gc


def constituent_maps(U, F0p, F0c):
    """H^alpha = U^-1 F0^alpha (nel,3,3) each: F_e^alpha = F H^alpha."""
    Ui = np.linalg.inv(U)
    return np.ascontiguousarray(Ui @ F0p), np.ascontiguousarray(Ui @ F0c)
