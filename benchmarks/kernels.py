"""Constitutive-kernel benchmark: 7812 hexes x 8 Gauss points (the paper's mesh, Sec. 2.6).

Prints (1) the steady time per call (median of 10 after compilation) of each kernel and
(2) the first-call time in a fresh process, cold (empty numba cache: compilation) and warm (cache
load), measured with a private NUMBA_CACHE_DIR so the project's own cache is not touched.
Target: solid_pk1_tangent < 0.1 s per evaluation on 2 cores.

Usage: python benchmarks/kernels.py [--repeat 10] [--no-fresh]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

NEL, NQP = 7812, 8

_FRESH = r"""
import time, sys
t0 = time.perf_counter()
import numpy as np
from cgfem.constitutive import kernels
from cgfem.constitutive.params import fiber_table
t1 = time.perf_counter()
d, m = fiber_table(0.53, 0.53, 0.27, 0.53, 45.0, 35.0, 35.0)
F = np.tile(np.eye(3), (4, 2, 1, 1)); H = np.tile(np.eye(3), (4, 1, 1))
P = np.empty_like(F); A = np.empty(F.shape + (3, 3)); st = np.empty((4, 2), np.int8)
t2 = time.perf_counter()
kernels.solid_pk1_tangent(F, H, H, 0.046, 2.02, 0.11, d, m, P, A, st)
t3 = time.perf_counter()
print(f"{t1 - t0:.4f} {t3 - t2:.4f}")
"""


def fresh_process(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _FRESH], env=env, capture_output=True, text=True, check=True)
    imp, first = (float(x) for x in out.stdout.split())
    return imp, first


def states(rng):
    """Random F near a confined-compression state, per-element H near the day-0 values."""
    from cgfem.constitutive.params import fiber_table
    from cgfem.constitutive.prestretch import collagen_balance_stretch

    d, m = fiber_table(0.53, 0.53, 0.27, 0.53, 45.0, 35.0, 35.0)
    solid = (0.046, 2.02, 0.11, d, m)
    F0c, _, _ = collagen_balance_stretch(np.eye(3), np.eye(3), *solid, 1e-13, 50)
    F = np.diag([1.0, 1.0, 0.85]) + 0.03 * rng.standard_normal((NEL, NQP, 3, 3))
    Hp = np.ascontiguousarray(np.broadcast_to(np.eye(3), (NEL, 3, 3)))
    Hc = np.ascontiguousarray(F0c + 0.01 * rng.standard_normal((NEL, 3, 3)))
    return np.ascontiguousarray(F), Hp, Hc, solid


def timeit(fn, repeat):
    fn()  # compile / load from cache
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), min(ts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--no-fresh", action="store_true", help="skip the fresh-process compile/cache timings")
    args = ap.parse_args(argv)

    import numba

    from cgfem.constitutive import kernels
    from cgfem.constitutive.permeability import permeability

    rng = np.random.default_rng(0)
    F, Hp, Hc, solid = states(rng)
    P = np.empty_like(F)
    A = np.empty(F.shape + (3, 3))
    T = np.empty_like(F)
    st = np.empty((NEL, NQP), np.int8)
    J = np.linalg.det(F)
    phi = np.full(NEL, 0.114)
    k = np.empty_like(J)
    dk = np.empty_like(J)
    w = np.empty((NEL, NQP, 3))
    tr = np.empty((NEL, NQP))

    rows = [  # order matters: principal_stresses / tresca use the T written by solid_cauchy
        ("solid_pk1_tangent", lambda: kernels.solid_pk1_tangent(F, Hp, Hc, *solid, P, A, st)),
        ("solid_pk1", lambda: kernels.solid_pk1(F, Hp, Hc, *solid, P, st)),
        ("solid_cauchy", lambda: kernels.solid_cauchy(F, Hp, Hc, *solid, T, st)),
        ("principal_stresses", lambda: kernels.principal_stresses(T, w)),
        ("tresca", lambda: kernels.tresca(T, False, tr)),
        ("permeability", lambda: permeability(J, phi, 0, 2.46e-3, 8.88, 7.772, k, dk, st)),
    ]
    print(f"numba {numba.__version__}, threads {numba.get_num_threads()} "
          f"(layer {numba.threading_layer() if hasattr(numba, 'threading_layer') else '?'}), "
          f"{NEL} x {NQP} = {NEL * NQP} points, A = {A.nbytes / 1e6:.1f} MB")
    print(f"{'kernel':<20} {'median [ms]':>12} {'min [ms]':>10}")
    for name, fn in rows:
        med, mn = timeit(fn, args.repeat)
        print(f"{name:<20} {1e3 * med:12.1f} {1e3 * mn:10.1f}")
    assert not st.any()

    if not args.no_fresh:
        with tempfile.TemporaryDirectory() as cache:
            cold = fresh_process(cache)
            warm = [fresh_process(cache) for _ in range(3)]
        print("\nfresh process, solid_pk1_tangent first call (import of kernels module shown separately)")
        print(f"{'case':<28} {'import [s]':>10} {'first call [s]':>15}")
        print(f"{'cold (compile, empty cache)':<28} {cold[0]:10.2f} {cold[1]:15.2f}")
        wi = statistics.median(x[0] for x in warm)
        wf = statistics.median(x[1] for x in warm)
        print(f"{'warm (cache load), median 3':<28} {wi:10.2f} {wf:15.2f}")


if __name__ == "__main__":
    main()
