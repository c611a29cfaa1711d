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


#: the radially confined steps of a laterally uniform specimen are solved on the column and the
#: column state is mapped onto the mesh (cgfem/protocol/confined.py); False: the reference path, the
#: model's Newton with the column as its predictor (equality tests, benchmarks)
ROUTE = True

#: in-plane isotropy of the layer stresses (relative to the largest stress component and alpha1)
#: below which the laterally uniform state solves the lateral equations to round-off
ISOTROPY_RTOL = 1e-12

# the unknowns of the column, interleaved (u_0, p_0, u_1, p_1, ...): an element couples four
# consecutive unknowns, so every system of free unknowns is banded with 3 sub- and superdiagonals
_BAND = 3
_MODES = {
    # fixed unknowns: (u_0, u_n, p_0, p_n, all p)
    "drained": (True, True, True, True, True),        # platen held, p = 0 (bioreactor_drained)
    "transfer": (True, False, True, True, True),      # supply face free axially, p = 0 (cc_transfer)
    "permeation": (True, True, True, False, False),   # inflow on the supply face, p = 0 at the drain
    "pressure": (True, True, True, True, False),      # prescribed supply pressure (pressure_control)
}


#: banded patterns of the free unknowns, by (layers, mode)
_PATTERNS: dict = {}


class _Geometry:
    """What the column takes from the model's node planes, computed once per specimen."""

    def __init__(self, layout, model=None):
        n = layout.n_thickness
        nl, lay = np.asarray(layout.node_layer), np.asarray(layout.layer)
        Zn = np.asarray(layout.Z, float)
        self.cnt_n = np.bincount(nl, minlength=n + 1)
        self.Z = np.bincount(nl, Zn, minlength=n + 1) / self.cnt_n
        self.flat = bool(np.abs(Zn - self.Z[nl]).max() <= 1e-12 * layout.height_mm)
        self.cnt = np.bincount(lay, minlength=n).astype(float)
        self.order = np.argsort(lay, kind="stable")
        self.starts = np.r_[0, np.cumsum(np.bincount(lay, minlength=n))[:-1]]
        self.layout, self.n = layout, n
        self.V0 = None if model is None else np.asarray(model.element_volumes(), float)
        self.centroids = (None if model is None
                          else np.asarray(model.centroid_positions(np.zeros(model.ndof)), float))

    def layer_mean(self, a):
        """(per-layer means, largest deviation of an element from its layer's mean)."""
        flat = np.asarray(a, float).reshape(a.shape[0], -1)
        out = np.add.reduceat(flat[self.order], self.starts, axis=0) / self.cnt[:, None]
        dev = float(np.abs(flat - out[self.layout.layer]).max()) if a.size else 0.0
        return np.ascontiguousarray(out.reshape((self.n,) + a.shape[1:])), dev


def _geometry(sp, layout=None):
    if layout is not None:
        return _Geometry(layout, sp.model)
    geo = sp.__dict__.get("_column_geometry")
    if geo is None:
        layout = sp.model.column_layout()
        if layout is None:
            raise ValueError("the model has no node planes for the confined-column reduction")
        geo = sp.__dict__["_column_geometry"] = _Geometry(layout, sp.model)
    return geo


class Column:
    """The confined column of a specimen (its model's node planes, `DiscreteModel.column_layout`,
    and the per-layer growth state). `layout`: the model's, when None.

    States are pairs of plane vectors (u_z (n + 1,), p (n + 1,)), plane 0 at the drain. The solves
    (`drained`, `steady_state`, `step_state`, `pressure_state`) return the solved pair or None;
    `steady`, `step` and `prolong` work on the model's state vectors."""

    def __init__(self, sp, gs, layout=None):
        geo = _geometry(sp, layout)
        self.Hp, d1 = geo.layer_mean(gs.Hp)
        self.Hc, d2 = geo.layer_mean(gs.Hc)
        phi, d3 = geo.layer_mean(np.asarray(gs.phi_s_ref)[:, None])
        self.phi = np.ascontiguousarray(phi[:, 0])
        #: True when the column is the exact reduction of the discrete problem of the model (flat
        #: node planes, every layer laterally uniform); the layer stresses must also be isotropic
        #: in the plane (`isotropic`, checked on every solved state by cgfem/protocol/confined.py)
        self.exact = bool(geo.flat and max(d1, d2) <= 1e-13 and d3 <= 1e-13 * self.phi.max())
        self._setup(geo.Z)
        self.sp, self.geo, self.layout = sp, geo, geo.layout
        self._params = None

    def _setup(self, Z):
        self.Z = np.asarray(Z, float)
        self.h = np.diff(self.Z)
        self.n = self.h.size
        self.H0 = float(self.Z[-1] - self.Z[0])

    @classmethod
    def cells(cls, params, Z, Hp, Hc, phi):
        """A column of given cells (node planes Z (n + 1,), layer states Hp, Hc (n, 3, 3), phi (n,))
        and material `params`, with no mesh behind it (no restrict / prolong)."""
        c = cls.__new__(cls)
        c.Hp = np.ascontiguousarray(Hp, float)
        c.Hc = np.ascontiguousarray(Hc, float)
        c.phi = np.ascontiguousarray(phi, float)
        c.exact = True
        c._setup(Z)
        c.sp = c.geo = c.layout = None
        c._params = params
        return c

    def refined(self, m: int) -> "Column":
        """The column with every layer cut into m equal sublayers of the layer's growth state."""
        m = int(m)
        frac = np.arange(m) / m
        Z = np.r_[(self.Z[:-1, None] + self.h[:, None] * frac[None, :]).ravel(), self.Z[-1]]
        return Column.cells(self.params, Z, np.repeat(self.Hp, m, axis=0),
                            np.repeat(self.Hc, m, axis=0), np.repeat(self.phi, m))

    def on_planes(self, col: "Column", *planes):
        """Plane vectors of this column interpolated (linearly in Z) onto the planes of `col`."""
        return tuple(np.interp(col.Z, self.Z, a) for a in planes)

    @property
    def params(self):
        return self._params if self._params is not None else self.sp.params

    # ------------------------------------------------------------------ state <-> mesh
    def restrict(self, x):
        """Plane means (u_z, p) of a full dof vector."""
        u, p = self.sp.model.split(x)
        nl, cnt = self.layout.node_layer, self.geo.cnt_n
        return (np.bincount(nl, u[:, 2], minlength=self.n + 1) / cnt,
                np.bincount(nl, p, minlength=self.n + 1) / cnt)

    def prolong(self, x, uz, p, lateral=None):
        """Copy of x with u_z and p of every node set from its node plane; the other displacement
        components kept, or set to `lateral` (e.g. 0.0: the laterally uniform state)."""
        x = x.copy()
        u, pp = self.sp.model.split(x)
        nl = self.layout.node_layer
        u[:, 2] = uz[nl]
        pp[:] = p[nl]
        if lateral is not None:
            u[:, :2] = lateral
        return x

    def uniform(self, x, tol=1e-13):
        """(u_z, p) of x if x is a laterally uniform state (no lateral displacement, u_z and p the
        same on every node of a plane, to `tol` of the height and of the largest pressure), else None."""
        u, p = self.sp.model.split(x)
        uz, pz = self.restrict(x)
        nl = self.layout.node_layer
        scale = self.H0
        if (np.abs(u[:, :2]).max() > tol * scale or np.abs(u[:, 2] - uz[nl]).max() > tol * scale):
            return None
        pmax = np.abs(pz).max()
        if (np.abs(p - pz[nl]).max() if pmax > 0.0 else np.abs(p).max()) > tol * pmax:
            return None
        return uz, pz

    def stretch(self, uz):
        return 1.0 + np.diff(uz) / self.h

    def layer_means(self, Jq):
        """Per-layer means of an (nel, nqp) array (e.g. J of the previous step)."""
        lay = self.layout.layer
        return np.bincount(lay, Jq.mean(axis=1), minlength=self.n) / self.geo.cnt

    # ------------------------------------------------------------------ residual
    def _material(self, lam):
        prm = self.params
        n = self.n
        Pzz, dP, k, dk = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        ok = _column_material(np.ascontiguousarray(lam), self.Hp, self.Hc, self.phi, prm.alpha1,
                              prm.alpha2, prm.mu, prm.fib_dir, prm.fib_mod, prm.law,
                              prm.k0_mm2_per_MPa_s, prm.M, prm.e0, Pzz, dP, k, dk)
        return Pzz, dP, k, dk, ok

    def _evaluate(self, y, v, c_m, s, lam_n, jacobian):
        """Residual (2 (n + 1),) of the interleaved state y and the element blocks (n, 4, 4) over
        (u_e, p_e, u_e+1, p_e+1); (None, None, reason) on pore collapse or inversion."""
        h = self.h
        u, p = y[0::2], y[1::2]
        lam = 1.0 + np.diff(u) / h
        if not (lam > self.phi).all():
            return None, None, ("pore_collapse" if (lam > 0).all() else "inverted")
        Pzz, dP, k, dk, ok = self._material(lam)
        if not ok:
            return None, None, "inverted"
        S = Pzz - 0.5 * (p[:-1] + p[1:])
        dp = np.diff(p)
        q = k * dp / (lam * h)
        self._term_force = float(np.abs(S).max())
        self._term_flow = float(np.abs(q).max())
        R = np.zeros(y.size)
        Ru, Rp = R[0::2], R[1::2]
        Ru[:-1] -= S
        Ru[1:] += S
        mass = (-c_m * h * 0.5) * (lam - lam_n) if c_m else 0.0
        Rp[:-1] += mass + s * q
        Rp[1:] += mass - s * q
        Rp[-1] += s * v
        if not jacobian:
            return R, None, ""
        ih = 1.0 / h
        dq_dlam = (dk * lam - k) / (lam * lam) * dp * ih
        dq_ddp = k * ih / lam
        Ke = np.zeros((self.n, 4, 4))
        dS = Ke[:, 2]
        dS[:, 0], dS[:, 1], dS[:, 2], dS[:, 3] = -dP * ih, -0.5, dP * ih, -0.5
        Ke[:, 0] = -dS
        dq = np.empty((self.n, 4))
        dq[:, 0], dq[:, 1], dq[:, 2], dq[:, 3] = -dq_dlam * ih, -dq_ddp, dq_dlam * ih, dq_ddp
        Ke[:, 1] = s * dq
        Ke[:, 3] = -s * dq
        if c_m:
            dm = c_m * 0.5                    # d(mass)/du_a = c_m/2, d(mass)/du_b = -c_m/2
            Ke[:, 1, 0] += dm
            Ke[:, 1, 2] -= dm
            Ke[:, 3, 0] += dm
            Ke[:, 3, 2] -= dm
        return R, Ke, ""

    def _pattern(self, mode):
        pat = _PATTERNS.get((self.n, mode))
        if pat is None:
            fu0, fun, fp0, fpn, fp = _MODES[mode]
            N = self.n + 1
            fixed = np.zeros(2 * N, dtype=bool)
            fixed[0], fixed[2 * self.n] = fu0, fun
            fixed[1], fixed[2 * self.n + 1] = fp0, fpn
            if fp:
                fixed[1::2] = True
            free = np.flatnonzero(~fixed)
            pos = np.full(2 * N, -1, dtype=np.int64)
            pos[free] = np.arange(free.size)
            g = 2 * np.arange(self.n)[:, None] + np.arange(4)[None, :]          # (n, 4)
            ri = np.broadcast_to(pos[g][:, :, None], (self.n, 4, 4))
            rj = np.broadcast_to(pos[g][:, None, :], (self.n, 4, 4))
            valid = ((ri >= 0) & (rj >= 0)).ravel()
            flat = ((_BAND + ri - rj) * free.size + rj).ravel()[valid]
            pat = _PATTERNS[(self.n, mode)] = (free, valid, flat, free % 2 == 1)
        return pat

    def _solve(self, y, mode, v, c_m, s, lam_n, force, flow, max_iter=None):
        """Newton with a backtracking line search on the free unknowns of `mode` from the
        interleaved state y (its fixed entries are the prescribed values). Converged: the largest
        free residual of each field below 1e-13 of its scale (the given one or the largest term,
        axial stress or Darcy flux, if larger; times n / 12 on fine columns, where the pressure
        differences of thin layers lose digits), or below 1e-10 when no step reduces it further
        (round-off). `max_iter`: the specimen's `solver.newton.max_iter` (30 without a
        specimen). Returns (y, iterations, "") or (None, iterations, reason)."""
        from scipy.linalg import solve_banded

        if max_iter is None:
            max_iter = self.sp.newton_opts.max_iter if self.sp is not None else 30

        free, valid, flat, is_p = self._pattern(mode)
        nf = free.size
        R, Ke, why = self._evaluate(y, v, c_m, s, lam_n, True)
        if R is None:
            return None, 0, why
        if nf == 0:
            return y, 0, ""
        has_u, has_p = (~is_p).any(), is_p.any()
        tol = 1e-13 * max(1.0, self.n / 12.0)
        floor = 1e-10

        def merit(R):
            Rf = R[free]
            return ((np.abs(Rf[~is_p]).max() / force if has_u else 0.0)
                    + (np.abs(Rf[is_p]).max() / flow if has_p else 0.0))

        scale_y = max(self.H0, np.abs(y[1::2]).max())
        # the term scales: the largest axial stress and Darcy flux of the start
        force = max(force, self._term_force)
        flow = max(flow, self._term_flow * abs(s))
        m0 = merit(R)
        hist = [m0]
        for it in range(max_iter):
            if m0 <= tol:
                return y, it, ""
            if it >= 8 and m0 > 1e-3 * hist[-6]:
                # not converging (e.g. beyond a fold in the flux), or at the round-off floor
                return (y, it, "") if m0 <= floor else (None, it, "stagnation")
            ab = np.bincount(flat, weights=Ke.reshape(-1)[valid],
                             minlength=(2 * _BAND + 1) * nf).reshape(2 * _BAND + 1, nf)
            try:
                d = solve_banded((_BAND, _BAND), ab, -R[free], check_finite=False)
            except (np.linalg.LinAlgError, ValueError):
                return None, it, "singular"
            if not np.isfinite(d).all():
                return None, it, "singular"
            alpha, why = 1.0, "line_search"
            for _ls in range(12):
                yt = y.copy()
                yt[free] += alpha * d
                Rt, Kt, wt = self._evaluate(yt, v, c_m, s, lam_n, True)
                if Rt is not None and merit(Rt) < m0:
                    break
                if Rt is None:
                    why = wt
                alpha *= 0.5
            else:
                return (y, it, "") if m0 <= floor else (None, it + 1, why)
            y, R, Ke, m0 = yt, Rt, Kt, merit(Rt)
            hist.append(m0)
            if alpha == 1.0 and np.abs(d).max() <= 1e-15 * scale_y:
                return (y, it + 1, "") if m0 <= floor else (None, it + 1, "stagnation")
        return (y, max_iter, "") if m0 <= floor else (None, max_iter, "max_iterations")

    def _scales(self, v, s):
        prm = self.params
        vr = v if v > 0 else prm.k0_mm2_per_MPa_s * prm.alpha1 / self.H0
        return prm.alpha1, vr * s

    @staticmethod
    def _y(uz, p):
        y = np.empty(2 * uz.size)
        y[0::2], y[1::2] = uz, p
        return y

    # ------------------------------------------------------------------ solves on plane vectors
    def drained(self, uz, top=None):
        """Drained equilibrium (p = 0, drain u = 0) with the supply plane at u_z = `top` (mm), or
        free of axial load (top None: the transfer to the CC chamber). Returns (u_z, iterations)
        or None."""
        uz = np.array(uz, float)
        uz[0] = 0.0
        if top is not None:
            # uniform strain between the drain and the new platen position as the start
            uz = uz + (top - uz[-1]) * (self.Z - self.Z[0]) / self.H0
            uz[-1] = top
        y, its, _ = self._solve(self._y(uz, np.zeros_like(uz)), "drained" if top is not None
                                else "transfer", 0.0, 0.0, 1.0, None, *self._scales(0.0, 1.0))
        return None if y is None else (y[0::2].copy(), its)

    def steady_state(self, uz, p, v):
        """Steady permeation at inflow v (mm/s) from the state (u_z, p) (drain at u = p = 0, the
        platen where u_z has it): (u_z, p, iterations) or None. Newton at the full inflow first,
        continuation in the inflow (halving the increment) if that fails; `reached`: the fraction
        of v it reached."""
        uz, p = np.array(uz, float), np.array(p, float)
        uz[0], p[0] = 0.0, 0.0
        force, flow = self._scales(v, 1.0)
        lam0 = self.stretch(uz)
        lo, y = 0.0, self._y(uz, p)
        step, its = 1.0, 0
        self.reached = 0.0
        while lo < 1.0:
            hi = min(1.0, lo + step)
            yn, k, _ = self._solve(y, "permeation", hi * v, 0.0, 1.0, lam0, force, flow)
            its += k
            if yn is not None:
                lo, y = hi, yn
                self.reached = lo
                step *= 2.0
            else:
                step *= 0.5
                if step < 1.0 / 16:
                    return None
        return y[0::2].copy(), y[1::2].copy(), its

    def step_state(self, uz, p, v, dt, lam_n):
        """Backward-Euler step (inflow v, step dt, previous stretches lam_n (n,)) from (u_z, p):
        (u_z, p, iterations) or None."""
        force, flow = self._scales(v, dt)
        y, its, _ = self._solve(self._y(uz, p), "permeation", v, 1.0, float(dt),
                                np.asarray(lam_n, float), force, flow)
        return None if y is None else (y[0::2].copy(), y[1::2].copy(), its)

    def pressure_state(self, uz, p, P, flow):
        """Steady state with the supply pressure P (MPa, drain p = 0) from (u_z, p): (u_z, p,
        iterations) or (None, reason)."""
        y = self._y(uz, p)
        y[1], y[-1] = 0.0, P
        yn, its, why = self._solve(y, "pressure", 0.0, 0.0, 1.0, None, self.params.alpha1, flow)
        return (None, why) if yn is None else (yn[0::2].copy(), yn[1::2].copy(), its)

    def inflow(self, uz, p):
        """Darcy flux through the supply-side element of a steady state (mm/s): the inflow per
        supply-face area (the face area does not change under radial confinement)."""
        lam = self.stretch(uz)
        _, _, k, _, ok = self._material(lam)
        return float(k[-1] * (p[-1] - p[-2]) / (lam[-1] * self.h[-1]))

    def pressure_trace(self, uz, v_target, dp0=0.05, dp_max=20.0, v_scale=None, p_rtol=1e-5):
        """The pressure-controlled continuation of `cgfem.protocol.permeation.flux_capacity` on
        the column, from the drained state u_z (p = 0): the supply pressure rises from 0 (steps
        grown 1.5x after a success, halved after a failure, each solve started from the secant
        extrapolation of the last two states) until the target inflow `v_target` (mm/s; math.inf:
        none) is reached, the drain-side pores close or Newton fails (the pressure resolved to
        `p_rtol`), or dp_max. The flux need not rise monotonically with the pressure (a discrete
        column may have a local peak and rise again), so the trace goes on past a fall of the flux;
        the largest flux, where it is a peak, is then located by golden-section search between
        its neighbours (to `p_rtol` of its pressure). `v_scale`: the flow scale of the convergence
        test (default v_target). Returns (max_flux, pressure_at_max, reason, curve, (u_z, p) at
        the maximum)."""
        state = (np.array(uz, float), np.zeros(self.n + 1))
        flow = self._scales(v_target if v_scale is None else v_scale, 1.0)[1]
        P, dP = 0.0, dp0
        curve = [(0.0, 0.0)]
        best, s_best = (0.0, 0.0), state
        before_best, after_best = 0.0, None        # the pressures beside the best point
        prev = None                                # (P, state) before the current one on the path
        reason = "pressure limit reached"
        while P < dp_max:
            P1 = min(P + dP, dp_max)
            start = state
            if prev is not None and P > prev[0]:
                w = (P1 - P) / (P - prev[0])
                start = tuple(a + w * (a - b) for a, b in zip(state, prev[1]))
                if not (self.stretch(start[0]) > self.phi).all():
                    start = state
            out = self.pressure_state(*start, P1, flow)
            if out[0] is None and start is not state:
                out = self.pressure_state(*state, P1, flow)
            if out[0] is None:
                if dP < max(1e-4 * dp0, p_rtol * P):
                    # the last state's tightest pores within 0.1 % of closing: the pore limit
                    closing = (self.stretch(state[0]) / self.phi).min() < 1.001
                    reason = ("the drain-side pores close" if out[1] == "pore_collapse" or closing
                              else f"pressure continuation stopped ({out[1]})")
                    break
                dP *= 0.5
                continue
            prev = (P, state)
            state, P = out[:2], P1
            q = self.inflow(*state)
            curve.append((P, q))
            if q > best[0]:
                before_best, after_best = best[1] if after_best is None else prev[0], None
                best, s_best = (q, P), state
            elif after_best is None:
                after_best = P
            if q >= v_target:
                reason = "target flux reached"
                break
            dP *= 1.5
        if after_best is not None and best[0] > 0.0 and reason != "target flux reached":
            best, s_best = self._peak(before_best, best, s_best, after_best, flow, p_rtol, curve)
            reason = "the flux decreases with pressure beyond this point"
        return best[0], best[1], reason, curve, s_best

    def _peak(self, left, best, s_best, right, flow, p_rtol, curve):
        """Golden-section search of the flux peak bracketed by the pressures left < best[1] < right
        (flux best[0] above both ends); each solve starts from the best state so far."""
        g = 0.5 * (np.sqrt(5.0) - 1.0)
        a, b = left, right
        pts = {best[1]: (best[0], s_best)}

        def at(P):
            P = float(P)
            if P not in pts:
                out = self.pressure_state(*s_best, P, flow)
                if out[0] is None:
                    pts[P] = (-np.inf, None)
                else:
                    pts[P] = (self.inflow(*out[:2]), out[:2])
                    curve.append((P, pts[P][0]))
            return pts[P][0]

        c, d = float(b - g * (b - a)), float(a + g * (b - a))
        while b - a > p_rtol * max(best[1], 1e-12):
            if at(c) >= at(d):
                b, d = d, c
                c = float(b - g * (b - a))
            else:
                a, c = c, d
                d = float(a + g * (b - a))
            for P, (q, st) in pts.items():
                if st is not None and q > best[0]:
                    best, s_best = (q, P), st
        curve.sort()
        return best, s_best

    # ------------------------------------------------------------------ the model's state vectors
    def steady(self, x, v):
        """Column steady state at inflow v (mm/s) from the plane means of x (drain at u = p = 0,
        platen where x has it), mapped onto the mesh; None if not found."""
        out = self.steady_state(*self.restrict(x), v)
        return None if out is None else self.prolong(x, out[0], out[1])

    def step(self, x, v, dt, Jn_column):
        """Backward-Euler step of the column (inflow v, step dt) from the plane means of x,
        previous stretches Jn_column (n,), mapped onto the mesh; None if Newton fails."""
        out = self.step_state(*self.restrict(x), v, dt, Jn_column)
        return None if out is None else self.prolong(x, out[0], out[1])

    # ------------------------------------------------------------------ fields of a column state
    def layer_stress(self, uz):
        """(F, P, T) (n, 3, 3) of the layers: F = diag(1, 1, lam), the solid PK1 and Cauchy stresses."""
        from cgfem.constitutive.kernels import solid_cauchy, solid_pk1

        prm = self.params
        n = self.n
        F = np.zeros((n, 1, 3, 3))
        F[:, 0, 0, 0] = F[:, 0, 1, 1] = 1.0
        F[:, 0, 2, 2] = self.stretch(uz)
        P, T = np.empty_like(F), np.empty_like(F)
        st = np.zeros((n, 1), dtype=np.int8)
        args = (self.Hp, self.Hc, prm.alpha1, prm.alpha2, prm.mu, prm.fib_dir, prm.fib_mod)
        solid_pk1(F, *args, P, st)
        solid_cauchy(F, *args, T, st)
        return F[:, 0], P[:, 0], T[:, 0]

    def isotropic(self, P) -> bool:
        """True when every layer's stress is transversely isotropic about the axis (P_11 = P_22,
        no shear): then the laterally uniform state also solves the lateral equations of the model
        (frictionless chamber wall, symmetry planes, the hoop term of the axisymmetric model)."""
        tol = ISOTROPY_RTOL * (np.abs(P).max() + self.params.alpha1)
        off = P.copy()
        off[:, [0, 1, 2], [0, 1, 2]] = 0.0
        return bool(np.abs(P[:, 0, 0] - P[:, 1, 1]).max() <= tol and np.abs(off).max() <= tol)

    def platen_stress(self, uz, p):
        """Total axial stress on the supply face (MPa): the platen reaction per face area."""
        Pzz = self._material(self.stretch(uz))[0]
        return float(Pzz[-1] - 0.5 * (p[-1] + p[-2]))

    def element_volumes(self, uz):
        """(nel,) current element volumes (mm^3): V0 lam of the element's layer."""
        return self.geo.V0 * self.stretch(uz)[self.layout.layer]

    def centroid_fields(self, x, uz, p, gs, stress=None):
        """The `CentroidFields` of the mapped state x = prolong(., u_z, p, 0) from the layers:
        F = diag(1, 1, lam), T, permeability, Darcy flux and pressure of each layer on its elements."""
        from cgfem.constitutive.permeability import permeability
        from cgfem.protocol.specimen import CentroidFields

        prm = self.params
        F, _, T = self.layer_stress(uz) if stress is None else stress
        lam = F[:, 2, 2]
        k = np.empty((self.n, 1))
        dk = np.empty((self.n, 1))
        st = np.zeros((self.n, 1), dtype=np.int8)
        permeability(np.ascontiguousarray(lam[:, None]), self.phi, prm.law, prm.k0_mm2_per_MPa_s,
                     prm.M, prm.e0, k, dk, st)
        w = np.zeros((self.n, 3))
        w[:, 2] = -k[:, 0] * np.diff(p) / (lam * self.h)
        L = self.layout.layer
        J = lam[L]
        centroid = self.geo.centroids.copy()          # the nodes of an element: half on each plane
        centroid[:, 2] += (0.5 * (uz[:-1] + uz[1:]))[L]
        return CentroidFields(F[L], J, T[L], np.linalg.eigvalsh(T)[L], (0.5 * (p[:-1] + p[1:]))[L],
                              w[L], k[L, 0], np.asarray(gs.phi_s_ref) / J, centroid)


def make_column(sp, gs):
    """The Column of the specimen when its model has node planes for the reduction
    (`DiscreteModel.column_layout`), else None (the predictor does not apply)."""
    layout = sp.model.column_layout()
    return None if layout is None else Column(sp, gs)


def _same_state(a, b) -> bool:
    return a is b or (np.array_equal(a.Hp, b.Hp) and np.array_equal(a.Hc, b.Hc)
                      and np.array_equal(a.phi_s_ref, b.phi_s_ref))


def column_for(sp, gs):
    """The exact confined column of the specimen in the growth state `gs` (`Column.exact`), or
    None: `ROUTE` off, a model without node planes, or layers that are not laterally uniform.
    Built once per growth state (the last one is kept on the specimen)."""
    if not ROUTE or sp.model.column_layout() is None:
        return None
    cache = sp.__dict__.get("_column_route")
    if cache is not None and _same_state(cache[0], gs):
        return cache[1]
    col = Column(sp, gs)
    col = col if col.exact else None
    sp.__dict__["_column_route"] = (gs, col)
    return col
