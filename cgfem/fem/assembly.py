"""Residual and tangent of the specimen for one constraint set (u-p mixture or drained solid).

`assemble` evaluates, once per call and in this order: F at the quadrature points, the solid-matrix
stress and tangent (constitutive kernels), the permeability, the element kernels, the supply-face
flux, then scatters into the fixed CSR pattern of the DofMap. No Python loop over elements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cgfem.constitutive import kernels as ck
from cgfem.constitutive.permeability import permeability
from cgfem.fem.sparsity import scatter, scatter_vector
from cgfem.state import GrowthState

__all__ = ["Assembler", "Evaluation", "GrowthState"]


@dataclass
class Evaluation:
    """What one assembly produced (free-dof residual, CSR tangent, kinematic diagnostics)."""

    R: np.ndarray
    K: sp.csr_matrix | None
    R_full: np.ndarray | None   # residual on every dof (node-local components): reactions
    J: np.ndarray           # (nel, nqp)
    min_J: float
    min_pore: float         # min over qps of J / phi_s_ref (pore collapse at <= 1)
    worst_element: int
    ok: bool


class _LazyEvaluation(Evaluation):
    """An Evaluation whose tangent K is assembled on first access (a Newton iteration that keeps
    its factorization, or a line-search trial, never needs it)."""

    def __init__(self, tangent, *args):
        self._tangent = tangent
        self._K = None
        super().__init__(*args)

    @property
    def K(self):
        if self._K is None and self._tangent is not None:
            self._K = self._tangent()
            self._tangent = None
        return self._K

    @K.setter
    def K(self, value):
        self._K = value


class Assembler:
    #: element kernel with the solid tangent evaluated per point (fem.kernels.biphasic_fused) where
    #: the model has one (`model.fused_kernel`); False: constitutive.solid_pk1_tangent for all
    #: points, then the model's element kernel
    fused = True
    #: assemble(with_tangent=True) returns the residual at once and the tangent on first use
    lazy_tangent = True

    def __init__(self, model, params):
        self.model = model
        self.params = params
        nel, nqp = model.bases.dV.shape
        self._status = np.zeros((nel, nqp), dtype=np.int8)
        self._pstatus = np.zeros((nel, nqp), dtype=np.int8)
        self._k = np.empty((nel, nqp))
        self._dk = np.empty((nel, nqp))

    def assemble(self, x, dm, gs: GrowthState, *, steady: bool, velocity: float = 0.0,
                 Jn=None, dt: float = 1.0, current_area: bool = True, with_tangent: bool = True,
                 f_ext=None) -> Evaluation:
        """x: full dof vector (global displacement components). velocity: inflow, mm/s.
        f_ext: optional external nodal forces (full dof vector, node-local components)."""
        if with_tangent and self.lazy_tangent:
            ev = self.assemble(x, dm, gs, steady=steady, velocity=velocity, Jn=Jn, dt=dt,
                               current_area=current_area, with_tangent=False, f_ext=f_ext)
            if not ev.ok:
                return ev
            xc = np.array(x, copy=True)
            Jc = None if Jn is None else np.array(Jn, copy=True)
            tangent = lambda: self._assemble(xc, dm, gs, steady, velocity, Jc, dt, current_area,
                                             True, None).K
            return _LazyEvaluation(tangent, ev.R, None, ev.R_full, ev.J, ev.min_J, ev.min_pore,
                                   ev.worst_element, True)
        return self._assemble(x, dm, gs, steady, velocity, Jn, dt, current_area, with_tangent,
                              f_ext)

    def _assemble(self, x, dm, gs, steady, velocity, Jn, dt, current_area, with_tangent, f_ext):
        m, prm = self.model, self.params
        u, p = m.split(x)
        F, P, A = m._F, m._P, m._A
        J = m.compute_F(u, F)
        fused = self.fused and m.fused_kernel
        if fused:
            pass                         # stress and tangent inside the element kernel
        elif with_tangent:
            ck.solid_pk1_tangent(F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu, prm.fib_dir,
                                 prm.fib_mod, P, A, self._status)
        else:
            ck.solid_pk1(F, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu, prm.fib_dir,
                         prm.fib_mod, P, self._status)
        permeability(J, gs.phi_s_ref, prm.law, prm.k0_mm2_per_MPa_s, prm.M, prm.e0,
                     self._k, self._dk, self._pstatus)
        pore = J / gs.phi_s_ref[:, None]
        worst = int(np.argmin(pore.min(axis=1)))
        ok = bool(J.min() > 0.0 and pore.min() > 1.0)
        if not ok:
            return Evaluation(None, None, None, J, float(J.min()), float(pore.min()), worst, False)
        c_mass, s = (0.0, 1.0) if steady else (1.0, float(dt))
        if Jn is None:
            Jn = J
        m.element_matrices(F, P, A, p, self._k, self._dk, Jn, c_mass, s, with_tangent,
                           fused=fused, gs=gs, params=prm, status=self._status)
        Rg = np.zeros(m.ndof)
        scatter_vector(m._Re, m.edofs, Rg)
        use_faces = velocity != 0.0
        if use_faces:
            m.face_matrices(u, s * velocity, current_area)
            scatter_vector(m._Rf, m.fdofs, Rg)
        if f_ext is not None:
            Rg -= f_ext
        K = None
        if with_tangent:
            data = np.zeros(dm.nnz)
            scatter(m._Ke, dm.pos_e, data)
            if use_faces:
                scatter(m._Kf, dm.pos_f, data)
            K = sp.csr_matrix((data, dm.indices, dm.indptr), shape=(dm.nfree, dm.nfree))
        return Evaluation(Rg[dm.free], K, Rg, J, float(J.min()), float(pore.min()), worst, True)
