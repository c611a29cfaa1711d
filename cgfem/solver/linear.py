"""Sparse direct solvers with the pattern analysed once.

`make_linear_solver(kind)` returns an object with `factorize(A)` (CSR, fixed pattern: the first call
analyses the pattern, later calls only refactor numerically) and `solve(b)`. `solver_for(dm, kind)`
is the one solver of a constraint set (a `cgfem.fem.model.DofMap`), made on first use and kept as
long as the DofMap lives: the pattern is analysed once per constraint set, and a factorization
left by one solve is there for the next (`newton(..., allow_stale_start=True)`).

* ``pardiso``: MKL PARDISO through pypardiso (real nonsymmetric, mtype 11): phase 11 once per pattern,
  phase 22 per factorization, phase 33 per solve. x86-64 only.
* ``superlu``: SciPy SuperLU with a symmetric-mode minimum-degree ordering on A^T + A, the pure-pip
  fallback (about 3-5x slower per factorization on the paper mesh).
"""

from __future__ import annotations

import weakref

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl


def pardiso_available() -> bool:
    try:
        import pypardiso  # noqa: F401
    except Exception:  # MKL missing or not loadable on this platform
        return False
    return True


class PardisoSolver:
    """PARDISO with analysis reuse: `factorize` re-analyses only when the pattern changes.

    Settings (iparm, 1-based as in the MKL manual): iparm(1) = 0, MKL's defaults for mtype 11
    (METIS ordering, pivot perturbation 1e-13, scaling and weighted matching, two refinement steps
    in every solve). `explicit_iparm = True` sets those defaults explicitly except iparm(8) = 0
    (refinement only after perturbed pivots): faster solves at the same residual in
    `benchmarks/newton.py`, but its refactorization comparison was not conclusive on a loaded
    machine, so it is not the default."""

    name = "pardiso"
    explicit_iparm = False
    IPARM = {1: 1, 2: 2, 8: 0, 10: 13, 11: 1, 13: 1}

    def __init__(self):
        self._ps_obj = None          # created on the first factorization (a pattern never factorised
        self._pattern = None         # costs nothing)
        self._A = None
        self.n_factorizations = 0
        self.n_solves = 0

    @property
    def _ps(self):
        if self._ps_obj is None:
            self._ps_obj = _new_pardiso(mtype=11)
        return self._ps_obj

    def factorize(self, A: sp.csr_matrix) -> None:
        A = _checked_csr(A)
        key = (A.shape[0], A.nnz, id(A.indptr), id(A.indices))
        if self._pattern is None or self._pattern[:2] != key[:2] or not (
            np.array_equal(self._pattern[2], A.indptr) and np.array_equal(self._pattern[3], A.indices)
        ):
            self._ps.free_memory(everything=True)
            self._ps.iparm[:] = 0
            if self.explicit_iparm:
                for i, val in self.IPARM.items():
                    self._ps.iparm[i - 1] = val
            self._pattern = (A.shape[0], A.nnz, A.indptr.copy(), A.indices.copy())
            # one-based index arrays of the pattern, made once (pypardiso converts on every call)
            self._ia = np.ascontiguousarray(A.indptr, dtype=np.int32) + 1
            self._ja = np.ascontiguousarray(A.indices, dtype=np.int32) + 1
            self._call(11, A, np.zeros((A.shape[0], 1)))
        self._call(22, A, np.zeros((A.shape[0], 1)))
        self._A = A
        self.n_factorizations += 1

    def _call(self, phase, A, b):
        """pypardiso's `_call_pardiso` with the cached one-based pattern (same arguments)."""
        import ctypes

        ps = self._ps
        b = np.asfortranarray(b, dtype=np.float64)
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32p, f64p = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_double)
        data = np.ascontiguousarray(A.data, dtype=np.float64)
        ps._mkl_pardiso(ps.pt.ctypes.data_as(ctypes.POINTER(ps._pt_type[0])),
                        ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
                        ctypes.byref(ctypes.c_int32(ps.mtype)), ctypes.byref(ctypes.c_int32(phase)),
                        ctypes.byref(ctypes.c_int32(A.shape[0])), data.ctypes.data_as(f64p),
                        self._ia.ctypes.data_as(i32p), self._ja.ctypes.data_as(i32p),
                        ps.perm.ctypes.data_as(i32p), ctypes.byref(ctypes.c_int32(b.shape[1])),
                        ps.iparm.ctypes.data_as(i32p), ctypes.byref(ctypes.c_int32(ps.msglvl)),
                        b.ctypes.data_as(f64p), x.ctypes.data_as(f64p), ctypes.byref(err))
        if err.value != 0:
            from pypardiso.pardiso_wrapper import PyPardisoError

            raise PyPardisoError(err.value)
        return np.ascontiguousarray(x)

    @property
    def has_factorization(self) -> bool:
        return self._A is not None

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = self._call(33, self._A, b.reshape(-1, 1))
        self.n_solves += 1
        return x.ravel()

    def __del__(self):
        try:
            if self._ps_obj is not None:
                self._ps_obj.free_memory(everything=True)
        except Exception:
            pass


_MKL_RT: list = []


def _new_pardiso(mtype: int):
    """A pypardiso solver; the MKL runtime it located first is handed to the later ones (pypardiso
    otherwise searches the installation tree for libmkl_rt on every construction, ~1 s)."""
    import os

    import pypardiso

    if not _MKL_RT:
        ps = pypardiso.PyPardisoSolver(mtype=mtype)
        _MKL_RT.append(ps.libmkl._name)
        return ps
    old = os.environ.get("PYPARDISO_MKL_RT")
    os.environ["PYPARDISO_MKL_RT"] = _MKL_RT[0]
    try:
        return pypardiso.PyPardisoSolver(mtype=mtype)
    finally:
        if old is None:
            del os.environ["PYPARDISO_MKL_RT"]
        else:
            os.environ["PYPARDISO_MKL_RT"] = old


class SuperLUSolver:
    """SciPy SuperLU, MMD on A^T + A in symmetric mode (good for the u-p saddle structure)."""

    name = "superlu"

    def __init__(self):
        self._lu = None
        self.n_factorizations = 0
        self.n_solves = 0

    def factorize(self, A: sp.csr_matrix) -> None:
        A = _checked_csr(A)
        self._lu = spl.splu(
            A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.01,
            options=dict(SymmetricMode=True),
        )
        self.n_factorizations += 1

    @property
    def has_factorization(self) -> bool:
        return self._lu is not None

    def solve(self, b: np.ndarray) -> np.ndarray:
        self.n_solves += 1
        return self._lu.solve(b)


def _checked_csr(A) -> sp.csr_matrix:
    if not sp.isspmatrix_csr(A) and not isinstance(A, sp.csr_array):
        A = sp.csr_matrix(A)
    if not A.has_sorted_indices:
        A.sort_indices()
    if A.dtype != np.float64:
        A = A.astype(np.float64)
    return A


def make_linear_solver(kind: str = "auto"):
    """`auto` picks PARDISO where it loads, SuperLU otherwise."""
    if kind == "auto":
        kind = "pardiso" if pardiso_available() else "superlu"
    if kind == "pardiso":
        return PardisoSolver()
    if kind == "superlu":
        return SuperLUSolver()
    raise ValueError(f"unknown linear solver {kind!r}")


#: the linear solver of each constraint set, keyed by the DofMap (identity; dropped with it)
_SOLVERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def solver_for(dm, kind: str = "auto"):
    """The linear solver attached to the constraint set `dm`: `make_linear_solver(kind)` on the
    first call for that DofMap, the same object afterwards (whatever `kind` then says)."""
    solver = _SOLVERS.get(dm)
    if solver is None:
        solver = _SOLVERS[dm] = make_linear_solver(kind)
    return solver
