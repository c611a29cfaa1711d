"""Confined-column predictor: the exact 1D reduction of the discretised bioreactor problem.

In the bioreactor the specimen is held radially by the chamber wall and by the symmetry planes. If
every element layer is laterally uniform (day 0, or growth that is uniform per layer) and the layers
are flat, the solution of the 3D discrete equations is laterally uniform: u_x = u_y = 0, u_z and p
depend on the node plane only, and the deformation of element layer e is F = diag(1, 1, lam_e)
(trilinear u, extruded hexahedra). The 3D residual then reduces exactly to that of a column of
two-node elements in the reference thickness Z (per unit reference area, node planes i, i + 1,
layer thickness h_e, lam_e = 1 + (u_{i+1} - u_i)/h_e, J = lam_e, K = k/lam_e, p linear):

    R_u[i]   += -S_e,  R_u[i+1] += S_e,   S_e = P_zz(lam_e) - (p_i + p_{i+1})/2
    R_p[i]   += -c_m (lam_e - lam_e^n) h_e/2 + s q_e
    R_p[i+1] += -c_m (lam_e - lam_e^n) h_e/2 - s q_e,   q_e = k(lam_e) (p_{i+1} - p_i)/(lam_e h_e)
    R_p[top] += s v                                        (inflow per current area, area ratio 1)

(the weak form of docs/theory.md section 3 with c_m = 0, s = 1 steady, c_m = 1, s = dt backward
Euler; 2x2x2 Gauss integrates these terms exactly). Drain: u = p = 0; supply: u = h_platen - H0.
`Column` solves these 2 n - 1 equations by Newton with the constitutive kernels of the FE model
(P_zz and dP_zz/dF_zz from `solid_pk1_tangent`, k and dk/dJ from `permeability`) and maps the
column state onto the mesh. The 3D Newton then starts there: on a laterally uniform specimen the
3D residual of the mapped state is round-off and the 3D solve ends after the residual check; on any
other specimen (per-layer means of the growth state are used) it is a good start, nothing more.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cgfem.constitutive.kernels import element_setup, pk1_point, pk1_workspace
from cgfem.constitutive.permeability import permeability_scalar


@njit(cache=True)
def _column_material(lam, Hp, Hc, phi, alpha1, alpha2, mu, fib_dir, fib_mod, law, k0, M, e0,
                     Pzz, dP, k, dk):
    """P_zz, dP_zz/dF_zz, k, dk/dJ of F = diag(1, 1, lam_e) per layer (the FE point functions,
    serial: a column has a few dozen layers). Returns False on inversion or pore collapse."""
    G, b, kb, Fi, S, P, A = pk1_workspace(fib_dir.shape[0])
    F = np.zeros((3, 3))
    F[0, 0] = 1.0
    F[1, 1] = 1.0
    for e in range(lam.shape[0]):
        pgc, mu_c = element_setup(Hp[e], Hc[e], alpha1, alpha2, mu, fib_dir, fib_mod, G, b, kb)
        F[2, 2] = lam[e]
        if pk1_point(F, pgc, alpha2, mu_c, G, b, kb, P, A, True, Fi, S) != 0:
            return False
        if not lam[e] > phi[e]:
            return False
        Pzz[e] = P[2, 2]
        dP[e] = A[2, 2, 2, 2]
        k[e], dk[e] = permeability_scalar(lam[e], phi[e], law, k0, M, e0)
    return True


class Column:
    """The confined column of a specimen (its model's node planes, `DiscreteModel.column_layout`,
    and the per-layer growth state). `layout`: the model's, when None."""

    def __init__(self, sp, gs, layout=None):
        if layout is None:
            layout = sp.model.column_layout()
            if layout is None:
                raise ValueError("the model has no node planes for the confined-column reduction")
        n = layout.n_thickness
        nl, lay = layout.node_layer, layout.layer
        Zn = layout.Z
        cnt_n = np.bincount(nl, minlength=n + 1)
        self.Z = np.bincount(nl, Zn, minlength=n + 1) / cnt_n
        flat = np.abs(Zn - self.Z[nl]).max() <= 1e-12 * layout.height_mm
        cnt = np.bincount(lay, minlength=n).astype(float)

        def layer_mean(a):
            flatv = a.reshape(a.shape[0], -1)
            out = np.stack([np.bincount(lay, flatv[:, c], minlength=n) for c in range(flatv.shape[1])], 1)
            out /= cnt[:, None]
            dev = np.abs(flatv - out[lay]).max() if a.size else 0.0
            return np.ascontiguousarray(out.reshape((n,) + a.shape[1:])), dev

        self.Hp, d1 = layer_mean(gs.Hp)
        self.Hc, d2 = layer_mean(gs.Hc)
        phi, d3 = layer_mean(gs.phi_s_ref[:, None])
        self.phi = np.ascontiguousarray(phi[:, 0])
        #: True when the column is the exact reduction of the 3D discrete problem
        self.exact = bool(flat and max(d1, d2) <= 1e-13 and d3 <= 1e-13 * self.phi.max())
        self.h = np.diff(self.Z)
        self.n = n
        self.H0 = float(self.Z[-1] - self.Z[0])
        self.sp = sp
        self.layout = layout

    # ------------------------------------------------------------------ state <-> mesh
    def restrict(self, x):
        """Plane means (u_z, p) of a full dof vector."""
        u, p = self.sp.model.split(x)
        nl = self.layout.node_layer
        cnt = np.bincount(nl, minlength=self.n + 1)
        return (np.bincount(nl, u[:, 2], minlength=self.n + 1) / cnt,
                np.bincount(nl, p, minlength=self.n + 1) / cnt)

    def prolong(self, x, uz, p):
        """Copy of x with u_z and p of every node set from its node plane (u_x, u_y kept)."""
        x = x.copy()
        u, pp = self.sp.model.split(x)
        nl = self.layout.node_layer
        u[:, 2] = uz[nl]
        pp[:] = p[nl]
        return x

    def stretch(self, uz):
        return 1.0 + np.diff(uz) / self.h

    # ------------------------------------------------------------------ residual
    def _material(self, lam):
        prm = self.sp.params
        n = self.n
        Pzz, dP, k, dk = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        ok = _column_material(np.ascontiguousarray(lam), self.Hp, self.Hc, self.phi, prm.alpha1,
                              prm.alpha2, prm.mu, prm.fib_dir, prm.fib_mod, prm.law,
                              prm.k0_mm2_per_MPa_s, prm.M, prm.e0, Pzz, dP, k, dk)
        return Pzz, dP, k, dk, ok

    def residual(self, uz, p, v, c_m, s, lam_n, jacobian=True):
        """(R, Jac, ok) over the full plane vectors y = (u_0..u_n, p_0..p_n)."""
        n, h = self.n, self.h
        lam = self.stretch(uz)
        if not (lam > self.phi).all():
            return None, None, False
        Pzz, dP, k, dk, ok = self._material(lam)
        if not ok:
            return None, None, False
        N = n + 1
        i0, i1 = np.arange(n), np.arange(1, n + 1)
        S = Pzz - 0.5 * (p[:-1] + p[1:])
        dp = p[1:] - p[:-1]
        q = k * dp / (lam * h)
        mass = -c_m * (lam - lam_n) * h * 0.5
        R = np.zeros(2 * N)
        np.add.at(R, i0, -S)
        np.add.at(R, i1, S)
        np.add.at(R, N + i0, mass + s * q)
        np.add.at(R, N + i1, mass - s * q)
        R[N + n] += s * v
        if not jacobian:
            return R, None, True
        Jm = np.zeros((2 * N, 2 * N))
        dS_dlam = dP
        dq_dlam = (dk * lam - k) / (lam * lam) * dp / h
        dq_ddp = k / (lam * h)
        dm_dlam = -c_m * h * 0.5
        for e in range(n):
            a, b = e, e + 1
            # derivatives of the element terms by (u_a, u_b, p_a, p_b)
            dl = np.array([-1.0 / h[e], 1.0 / h[e]])
            dS = np.array([dS_dlam[e] * dl[0], dS_dlam[e] * dl[1], -0.5, -0.5])
            dqv = np.array([dq_dlam[e] * dl[0], dq_dlam[e] * dl[1], -dq_ddp[e], dq_ddp[e]])
            dmv = np.array([dm_dlam[e] * dl[0], dm_dlam[e] * dl[1], 0.0, 0.0])
            cols = [a, b, N + a, N + b]
            Jm[a, cols] -= dS
            Jm[b, cols] += dS
            Jm[N + a, cols] += dmv + s * dqv
            Jm[N + b, cols] += dmv - s * dqv
        return R, Jm, True

    # ------------------------------------------------------------------ solves
    def _free(self):
        N = self.n + 1
        return np.r_[np.arange(1, self.n), N + np.arange(1, N)]

    def _newton(self, uz, p, v, c_m, s, lam_n, force, flow, max_iter=30):
        free = self._free()
        N = self.n + 1
        y = np.r_[uz, p]
        R, Jm, ok = self.residual(y[:N], y[N:], v, c_m, s, lam_n)
        if not ok:
            return None, False
        is_p = free >= N

        def merit(R):
            return np.abs(R[free[~is_p]]).max() / force + np.abs(R[free[is_p]]).max() / flow

        m0 = merit(R)
        hist = [m0]
        for it in range(max_iter):
            if m0 <= 1e-14:
                return y, True
            if it >= 8 and m0 > 1e-3 * hist[-6]:
                return None, False           # not converging (e.g. beyond a fold in the flux)
            try:
                d = np.linalg.solve(Jm[np.ix_(free, free)], -R[free])
            except np.linalg.LinAlgError:
                return None, False
            alpha = 1.0
            for _ls in range(12):
                yt = y.copy()
                yt[free] += alpha * d
                Rt, Jt, okt = self.residual(yt[:N], yt[N:], v, c_m, s, lam_n)
                if okt and merit(Rt) < m0:
                    break
                alpha *= 0.5
            else:
                return (y, True) if m0 <= 1e-12 else (None, False)
            y, R, Jm, m0 = yt, Rt, Jt, merit(Rt)
            hist.append(m0)
            if alpha == 1.0 and np.abs(d).max() <= 1e-15 * max(self.H0, np.abs(y[N:]).max()):
                return (y, True) if m0 <= 1e-12 else (None, False)
        return (y, True) if m0 <= 1e-12 else (None, False)

    def _scales(self, v, s):
        prm = self.sp.params
        vr = v if v > 0 else prm.k0_mm2_per_MPa_s * prm.alpha1 / self.H0
        return prm.alpha1, vr * s

    def steady(self, x, v):
        """Column steady state at inflow v (mm/s) from the plane means of x (drain at u = p = 0,
        platen where x has it); None if not found. Newton at the full inflow first, continuation
        in the inflow (halving the increment) if that fails."""
        uz, p = self.restrict(x)
        uz[0], p[0] = 0.0, 0.0
        force, flow = self._scales(v, 1.0)
        lam0 = self.stretch(uz)
        N = self.n + 1
        lo, y = 0.0, np.r_[uz, p]
        step = 1.0
        while lo < 1.0:
            hi = min(1.0, lo + step)
            yn, ok = self._newton(y[:N], y[N:], hi * v, 0.0, 1.0, lam0, force, flow)
            if ok:
                lo, y = hi, yn
                step *= 2.0
            else:
                step *= 0.5
                if step < 1.0 / 16:
                    return None
        return self.prolong(x, y[:N], y[N:])

    def step(self, x, v, dt, Jn_column):
        """Backward-Euler step of the column (inflow v, step dt) from the plane means of x,
        previous stretches Jn_column (n,); None if Newton fails."""
        uz, p = self.restrict(x)
        force, flow = self._scales(v, dt)
        N = self.n + 1
        y, ok = self._newton(uz, p, v, 1.0, float(dt), Jn_column, force, flow)
        if not ok:
            return None
        return self.prolong(x, y[:N], y[N:])

    def layer_means(self, Jq):
        """Per-layer means of an (nel, nqp) array (e.g. J of the previous step)."""
        lay = self.layout.layer
        return np.bincount(lay, Jq.mean(axis=1), minlength=self.n) / np.bincount(lay, minlength=self.n)


def make_column(sp, gs):
    """The Column of the specimen when its model has node planes for the reduction
    (`DiscreteModel.column_layout`), else None (the predictor does not apply)."""
    layout = sp.model.column_layout()
    return None if layout is None else Column(sp, gs, layout)
