"""cgfem.solver.newton on small nonlinear systems: quadratic convergence, line search, reuse of the
factorization, failure as a value, and the cut-back/grow control of `continuation`."""

from dataclasses import dataclass, field

import numpy as np
import pytest
import scipy.sparse as sp

from cgfem.solver.newton import (NewtonOptions, NewtonResult, Scales, SteppingOptions, continuation,
                                 newton)


# --------------------------------------------------------------------------- a tiny "model"
@dataclass
class Evaluation:
    R: np.ndarray
    K: sp.csr_matrix
    ok: bool = True
    min_J: float = 1.0
    min_pore: float = 1.0
    worst_element: int = -1


@dataclass(eq=False)              # hashed by identity: the solver layer keys its solver by it
class DofMap:
    n: int
    n_pressure: int = 0
    stats: dict = field(default_factory=lambda: {"factorizations": 0, "solves": 0})

    @property
    def free(self):
        return np.arange(self.n)

    @property
    def is_pressure(self):
        mask = np.zeros(self.n, dtype=bool)
        mask[self.n - self.n_pressure:] = True
        return mask


@dataclass
class Model:
    ndof: int
    linear_solver: str = "superlu"

    def local_to_global(self, dx):
        return dx


class Problem:
    """R(x) = A x + c x^3 - b (cubic springs on a chain); records every residual evaluated."""

    def __init__(self, n=12, c=1.0, load=1.0):
        main = 2.0 * np.ones(n)
        off = -np.ones(n - 1)
        self.A = sp.diags([off, main, off], [-1, 0, 1], format="csr")
        self.c, self.b = c, load * np.linspace(0.5, 1.5, n)
        self.evaluated = []

    def __call__(self, x):
        R = self.A @ x + self.c * x ** 3 - self.b
        K = (self.A + sp.diags(3.0 * self.c * x ** 2)).tocsr()
        self.evaluated.append(float(np.abs(R).max()))
        return Evaluation(R, K)


def solve(problem, x0, n_pressure=0, **opts):
    n = x0.size
    dm = DofMap(n, n_pressure)
    options = NewtonOptions(**{"rtol": 1e-12, "atol": 1e-14, **opts})
    x, res = newton(problem, x0, dm, Model(n), Scales(1.0, 1.0), options)
    return x, res, dm


# --------------------------------------------------------------------------- Newton
def test_full_newton_converges_quadratically():
    p = Problem()
    x, res, dm = solve(p, np.zeros(12), reuse_factorization=False)
    assert res.converged and res.reason == ""
    assert np.abs(p(x).R).max() < 1e-11
    # the first steps from x = 0 overshoot (the cubic term) and are shortened by the line search;
    # the last accepted iterates show the asymptotic rate
    r = np.array(p.evaluated[:-1])
    tail = r[r > 1e-13][-4:]
    orders = np.log(tail[2:] / tail[1:-1]) / np.log(tail[1:-1] / tail[:-2])
    assert orders.min() > 1.8, (r, orders)
    assert dm.stats["factorizations"] == res.iterations   # one factorization per iteration


def test_modified_newton_reuses_the_factorization_and_still_converges():
    p = Problem()
    x_full, res_full, dm_full = solve(Problem(), np.zeros(12), reuse_factorization=False)
    x, res, dm = solve(p, np.zeros(12), reuse_factorization=True)
    assert res.converged
    np.testing.assert_allclose(x, x_full, rtol=1e-10)
    assert dm.stats["factorizations"] < dm_full.stats["factorizations"]
    assert dm.stats["solves"] >= res.iterations


class Arctan:
    """R(x) = arctan(x - 1): plain Newton diverges from |x0 - 1| > 1.39; the line search must save it."""

    def __init__(self):
        self.trials = []

    def __call__(self, x):
        self.trials.append(x.copy())
        d = x - 1.0
        return Evaluation(np.arctan(d), sp.diags(1.0 / (1.0 + d ** 2)).tocsr())


def test_line_search_rescues_a_diverging_newton_iteration():
    x0 = np.array([1.0 + 1.5, 1.0 - 2.0])
    # plain Newton diverges from these starts
    y = x0.copy()
    for _ in range(6):
        y = y - np.arctan(y - 1.0) * (1.0 + (y - 1.0) ** 2)
    assert np.abs(y - 1.0).max() > 1e3
    p = Arctan()
    x, res, _ = solve(p, x0, reuse_factorization=False, max_iter=40, stagnation_after=40,
                      max_line_search=30)
    assert res.converged, res
    np.testing.assert_allclose(x, 1.0, atol=1e-10)
    # at least one trial point was a shortened step (not x_k + dx_k): the line search acted
    assert len(p.trials) > res.iterations + 1


def test_failures_are_values_with_a_reason():
    # not finite / rejected evaluation at the start
    bad = lambda x: Evaluation(np.ones_like(x), sp.identity(x.size, format="csr"), ok=False, min_J=-1.0)
    x0 = np.zeros(3)
    x, res, _ = solve(bad, x0)
    assert (res.converged, res.reason) == (False, "inverted") and x is x0
    # too few iterations
    x, res, _ = solve(Problem(), np.zeros(12), max_iter=2, reuse_factorization=False)
    assert (res.converged, res.reason, res.iterations) == (False, "max_iterations", 2)
    np.testing.assert_array_equal(x, np.zeros(12))           # the input, unchanged
    # a singular tangent gives non-finite steps: reported, not raised
    sing = lambda x: Evaluation(x - 1.0, sp.csr_matrix((x.size, x.size)))
    x, res = newton(sing, x0, DofMap(3), Model(3), Scales(1.0, 1.0), NewtonOptions())
    assert (res.converged, res.reason) == (False, "singular") and x is x0


def test_residual_norms_are_split_by_field():
    p = Problem(n=6)
    _, res, _ = solve(p, np.zeros(6), n_pressure=2, reuse_factorization=False)
    assert res.converged
    assert res.residual_u <= 1e-10 and res.residual_p <= 1e-10


# --------------------------------------------------------------------------- continuation
def test_continuation_cuts_back_and_grows_the_step():
    """A solver that fails on steps larger than 0.05: the step is halved until it passes, grows by
    1.5 after each easy step, and the path reaches 1 exactly."""
    calls = []

    def solve_at(x, lo, hi):
        calls.append((lo, hi))
        ok = hi - lo <= 0.05 + 1e-12
        return (x + (hi - lo) if ok else x), NewtonResult(ok, 2 if ok else 5, "" if ok else "max_iterations")

    opts = SteppingOptions(initial_fraction=0.1, min_fraction=1e-4, cutback=0.5, grow=1.5, easy_iterations=5)
    x, res = continuation(np.zeros(1), solve_at, opts)
    assert res.converged and res.lam == pytest.approx(1.0)
    assert x[0] == pytest.approx(1.0)
    sizes = [hi - lo for lo, hi in calls]
    assert sizes[0] == pytest.approx(0.1) and sizes[1] == pytest.approx(0.05)   # first cut-back
    assert sizes[2] == pytest.approx(0.075)                                    # grown after an easy step
    accepted = np.diff([0.0] + [s.lam for s in res.steps])
    assert np.all(accepted <= 0.05 + 1e-12) and res.steps[-1].lam == pytest.approx(1.0)


def test_continuation_gives_up_below_the_smallest_step_and_keeps_the_last_state():
    def solve_at(x, lo, hi):
        ok = hi <= 0.3 + 1e-12          # nothing converges beyond lam = 0.3 (e.g. past a limit point)
        return (np.array([hi]) if ok else x), NewtonResult(ok, 3, "" if ok else "stagnation")

    opts = SteppingOptions(initial_fraction=0.1, min_fraction=1e-3, cutback=0.5, grow=1.5)
    x, res = continuation(np.zeros(1), solve_at, opts)
    assert not res.converged
    assert res.lam == pytest.approx(0.3, abs=2e-3) and x[0] == pytest.approx(res.lam)
    assert res.failure is not None and res.failure.reason == "stagnation"


def test_continuation_with_newton_on_a_stiffening_load():
    """The real pair: Newton with few iterations per step along an increasing load."""
    def solve_at(x, lo, hi):
        p = Problem(n=8, c=30.0, load=40.0 * hi)
        return newton(p, x, DofMap(8), Model(8), Scales(1.0, 1.0),
                      NewtonOptions(max_iter=6, rtol=1e-10, atol=1e-12, reuse_factorization=False))

    opts = SteppingOptions(initial_fraction=1.0, min_fraction=1e-4, cutback=0.5, grow=1.5, easy_iterations=3)
    x, res = continuation(np.zeros(8), solve_at, opts)
    assert res.converged and res.lam == pytest.approx(1.0)
    assert len(res.steps) > 1                           # the full load in one step failed: cut back
    final = Problem(n=8, c=30.0, load=40.0)(x)
    assert np.abs(final.R).max() < 1e-8 * 40.0
