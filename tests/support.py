"""Helpers shared by the tests (importable because pytest's pythonpath includes tests/)."""

from contextlib import contextmanager

from cgfem.config import load_config_dict


def small_config(overrides=None, **mesh):
    """Paper-default config on a small mesh; `overrides` is a nested dict merged on top."""
    d = {"name": "test", "mesh": {"n_thickness": 3, "n_radial": 3, **mesh}}
    for key, val in (overrides or {}).items():
        d[key] = {**d.get(key, {}), **val} if isinstance(val, dict) else val
    return load_config_dict(d)


@contextmanager
def limited_threads(n: int | None):
    """Run with n numba and BLAS/MKL (PARDISO) threads; None leaves the defaults. These meshes are
    tiny (18-96 elements): on a loaded 2-core machine the threaded kernels and PARDISO spend most
    of their time waiting for threads (measured per 3-day 6-layer run: 5.5 s with the defaults,
    0.8 s with one thread), so most runs here use one thread; the permeation runs keep the
    defaults so that the parallel code paths are exercised as well. Results do not depend on
    the thread count (per-element prange outputs; direct sparse solves)."""
    if n is None:
        yield
        return
    import numba
    from threadpoolctl import threadpool_limits

    old = numba.get_num_threads()
    numba.set_num_threads(min(n, old))
    try:
        with threadpool_limits(n):
            yield
    finally:
        numba.set_num_threads(old)
