"""cgfem.solver.steps: the one step runner on small nonlinear systems (load path, predictors, the
retry after a bad prediction, exact starts, the secant history)."""

from dataclasses import replace

import numpy as np
from test_newton import DofMap, Model, Problem

from cgfem.solver.newton import NewtonOptions, Scales, SteppingOptions, newton
from cgfem.solver.steps import History, Start, Step, run_step, solve_increment

N = 12
OPTS = NewtonOptions(rtol=1e-12, atol=1e-14)


def loaded(problem):
    """The load path lam -> R(x) = A x + c x^3 - lam b of the cubic chain."""
    def residual(lam):
        def evaluate(x):
            ev = problem(x)
            ev.R = ev.R + (1.0 - lam) * problem.b
            return ev
        return evaluate
    return residual


def step(problem, **kw):
    return Step("test", DofMap(N), Model(N), loaded(problem), Scales(1.0, 1.0), OPTS, **kw)


def test_run_step_follows_the_load_path_to_the_solution():
    """A load that one Newton solve from x = 0 cannot take (its line search fails) is reached
    along the path in increments."""
    p = Problem(load=20.0)
    _, direct = newton(p, np.zeros(N), DofMap(N), Model(N), Scales(1.0, 1.0), OPTS)
    assert not direct.converged and direct.reason == "line_search"
    x, res = run_step(step(p, stepping=SteppingOptions(0.25, 1e-3, 0.5, 1.5, 5)), np.zeros(N))
    assert res.converged and res.lam == 1.0
    lams = [r.lam for r in res.steps]
    assert lams[0] <= 0.25 and lams[-1] == 1.0 and len(lams) >= 3 and np.all(np.diff(lams) > 0)
    assert np.abs(p(x).R).max() < 1e-10 * np.abs(p.b).max()
    # the first increment was cut back: its failed attempt counts in the iterations
    if lams[0] < 0.25:
        assert res.failure is not None
        assert res.newton_iterations > sum(r.iterations for r in res.steps)


def test_without_stepping_one_solve_at_the_end_of_the_path():
    p = Problem(load=2.0)
    x, res = run_step(step(p), np.zeros(N))
    assert res.converged and len(res.steps) == 1 and res.steps[0].lam == 1.0
    assert np.abs(p(x).R).max() < 1e-11
    # a failed single solve returns the start and the Newton record as the failure
    x0 = np.full(N, np.nan)
    xf, bad = run_step(step(p), x0)
    assert not bad.converged and xf is x0 and bad.failure is not None and bad.lam == 0.0


def test_a_failed_prediction_is_retried_from_the_converged_state():
    p = Problem(load=2.0)
    calls = []

    def start(x, lo, hi, history):
        calls.append((lo, hi))
        return Start(np.full(N, np.nan), predicted=True)        # a prediction Newton cannot use

    stepping = SteppingOptions(0.5, 0.1, 0.5, 1.5, 100)     # always grow: the same increments
    x, res = run_step(step(p, stepping=stepping, start=start, retry_within=2), np.zeros(N))
    assert res.converged and len(res.steps) == 2 and calls == [(0.0, 0.5), (0.5, 1.0)]
    # the failed first attempts count: one iteration each
    x_plain, plain = run_step(step(p, stepping=stepping), np.zeros(N))
    assert res.newton_iterations == plain.newton_iterations + 2
    np.testing.assert_array_equal(x, x_plain)
    # no retry: every increment fails from the prediction, the step stops at its smallest size
    x_no, no = run_step(step(p, stepping=stepping, start=start), np.zeros(N))
    assert not no.converged and no.lam == 0.0 and no.failure.reason == "singular"


def test_an_exact_start_is_accepted_with_the_exact_options():
    p = Problem(load=2.0)
    x_ref, _ = newton(p, np.zeros(N), DofMap(N), Model(N), Scales(1.0, 1.0), OPTS)
    exact = lambda x, lo, hi, h: Start(x_ref.copy(), exact=True)
    s = step(p, stepping=SteppingOptions(1.0, 0.1, 0.5, 1.5, 5), start=exact,
             exact_opts=NewtonOptions(rtol=1e-8, atol=1e-14, accept_converged_start=True))
    _, res = run_step(s, np.zeros(N))
    assert res.converged and res.newton_iterations == 0
    _, res_plain = run_step(replace(s, exact_opts=None), np.zeros(N))
    assert res_plain.converged and res_plain.newton_iterations >= 1


def test_secant_history_and_solve_increment():
    x0, x1 = np.zeros(3), np.ones(3)
    h = History(0.0, x0)
    assert h.secant(0.0, 0.5) is None                         # one state: nothing to extrapolate
    h.add(0.5, x1)
    np.testing.assert_array_equal(h.secant(0.5, 0.75), 1.5 * x1)
    assert h.secant(0.25, 0.75) is None                       # the last state is not at lo
    h.add(0.75, 2 * x1)
    assert h.count == 3
    np.testing.assert_array_equal(h.secant(0.75, 1.0), 3 * x1)
    p = Problem(load=2.0)
    hist = History(0.0, np.zeros(N))
    xn, res = solve_increment(step(p), np.zeros(N), 0.0, 0.5, hist)
    assert res.converged and hist.count == 2
    assert np.abs(loaded(p)(0.5)(xn).R).max() < 1e-11
