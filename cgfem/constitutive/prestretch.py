"""Stress-free stretches: the day-0 COL prestretch F0c and the symmetric-U solve of the growth routine.

Two usages of one symmetric-U Newton (the njit code lives in kernels.py, next to the point
functions it calls, so that numba's cache is invalidated together with them):

* `collagen_prestretch(params, Hp)`: PG elastic tensor fixed, solve T^p(Hp) + T^c(F0c) = 0 for a
  symmetric F0c (Sec. 2.4: "a coupled set of nonlinear algebraic equations is solved to determine
  the initial COL swelling strains"). Day 0: Hp = I. This is `collagen_balance_stretch(Hp, I, ...)`.
* `stress_free_stretch(Gp, Gc, ...)` (njit, callable per element inside prange): the unknown
  multiplies both constituents, T^p(U Gp) + T^c(U Gc) = 0 (Eqs. 13-14 with U = delta F,
  Gx = dFg^x^-1 F0^x). `stress_free_newton(U0, Gp, Gc, pg_follows, ...)` is the general form
  with an initial guess.
"""

import numpy as np

from ..errors import NumericalError
from .kernels import collagen_balance_stretch, stress_free_newton, stress_free_stretch
from .params import MaterialParams

__all__ = ["collagen_prestretch", "stress_free_stretch", "collagen_balance_stretch", "stress_free_newton"]


def collagen_prestretch(params: MaterialParams, Hp=np.eye(3), tol=1e-13, max_iter=50):
    """Symmetric F0c (3, 3) with T^p(Hp) + T^c(F0c) = 0, Newton from I with the exact tangent.

    tol is on max |T^s| [MPa]. Raises NumericalError if Newton does not converge.
    """
    Hp = np.ascontiguousarray(Hp, dtype=np.float64)
    U, iterations, converged = collagen_balance_stretch(
        Hp, np.eye(3), *params.solid_args, float(tol), int(max_iter)
    )
    if not converged:
        raise NumericalError(f"collagen prestretch did not converge in {iterations} Newton iterations")
    return U
