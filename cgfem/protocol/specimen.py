"""The specimen in the bioreactor: model + material + growth state, and its field evaluations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cgfem.constitutive import kernels as ck
from cgfem.constitutive.params import MaterialParams, material_params_from_config
from cgfem.constitutive.permeability import permeability
from cgfem.constitutive.prestretch import collagen_prestretch
from cgfem.fem import DiscreteModel
from cgfem.fem import build_model as build_fem_model
from cgfem.fem.assembly import Assembler, GrowthState
from cgfem.solver.newton import NewtonOptions, Scales, SteppingOptions


@dataclass
class Specimen:
    model: DiscreteModel
    params: MaterialParams
    assembler: Assembler
    F0c: np.ndarray
    height0_mm: float
    radius_mm: float
    newton_opts: NewtonOptions
    step_opts: SteppingOptions
    free_assembler: Assembler | None = None   # for states without radial confinement

    def __post_init__(self):
        if self.free_assembler is None:
            self.free_assembler = self.assembler

    @property
    def mesh(self):
        return self.model.mesh

    def scales(self, velocity_mm_per_s: float = 0.0, dt: float | None = None) -> Scales:
        """Nodal force and flow scales for the convergence test."""
        a_node = self.model.nodal_area()
        force = self.params.alpha1 * a_node
        v = velocity_mm_per_s if velocity_mm_per_s > 0 else (
            self.params.k0_mm2_per_MPa_s * self.params.alpha1 / self.height0_mm)
        flow = v * a_node * (dt if dt is not None else 1.0)
        return Scales(force, flow)


def build_model(cfg, mesh=None) -> DiscreteModel:
    """The discretised specimen of a config (`cgfem.fem.build_model` on its mesh, specimen and
    solver sections); `mesh`: a mesh built elsewhere."""
    return build_fem_model(cfg.mesh, radius_mm=cfg.specimen.diameter_mm / 2.0,
                           height_mm=cfg.specimen.height_mm, linear_solver=cfg.solver.linear,
                           mesh=mesh)


def build_specimen(cfg, mesh=None) -> Specimen:
    """Mesh, quadrature, dof tables and material from a validated config."""
    params = material_params_from_config(cfg)
    model = build_model(cfg, mesh)
    asm = Assembler(model, params)
    # the material of states without radial confinement (the free release) is the model's choice
    free_params = model.unconfined_params(params)
    free_asm = asm if free_params is params else Assembler(model, free_params)
    F0c = collagen_prestretch(params)
    s, n = cfg.solver.stepping, cfg.solver.newton
    return Specimen(model, params, asm, F0c, model.mesh.height_mm, model.mesh.radius_mm,
                    NewtonOptions(n.max_iter, n.rtol, n.atol),
                    SteppingOptions(s.initial_fraction, s.min_fraction, s.cutback, s.grow,
                                    s.easy_iterations), free_asm)


def day0_growth_state(sp: Specimen) -> GrowthState:
    return GrowthState.day0(sp.model.nel, sp.F0c, sp.params.phi_s0)


@dataclass
class CentroidFields:
    """Element-centroid values (the paper reads triggers and outputs at centroids)."""

    F: np.ndarray          # (nel,3,3)
    J: np.ndarray
    T: np.ndarray          # solid-matrix Cauchy stress (nel,3,3), MPa
    principal: np.ndarray  # (nel,3) ascending
    p: np.ndarray          # pore pressure, MPa
    w: np.ndarray          # Darcy flux (nel,3) in the current configuration, mm/s
    k: np.ndarray          # permeability mm^2/(MPa s)
    phi_s: np.ndarray      # current solid volume fraction
    centroid: np.ndarray   # (nel,3) current centroid position, mm

    def tresca(self, half: bool = False) -> np.ndarray:
        d = self.principal[:, 2] - self.principal[:, 0]
        return 0.5 * d if half else d

    def cylindrical_stress(self):
        """(T_rr, T_tt, T_zz) at the centroids, MPa."""
        c = self.centroid
        th = np.arctan2(c[:, 1], c[:, 0])
        er = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], 1)
        et = np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], 1)
        rr = np.einsum("ei,eij,ej->e", er, self.T, er)
        tt = np.einsum("ei,eij,ej->e", et, self.T, et)
        return rr, tt, self.T[:, 2, 2]


def centroid_fields(sp: Specimen, x: np.ndarray, gs: GrowthState) -> CentroidFields:
    m, prm = sp.model, sp.params
    _, p = m.split(x)
    Fq = m.deformation(x, centroid=True)           # (nel,1,3,3)
    J = np.linalg.det(Fq)
    T = np.empty_like(Fq)
    status = np.zeros(J.shape, dtype=np.int8)
    ck.solid_cauchy(Fq, gs.Hp, gs.Hc, prm.alpha1, prm.alpha2, prm.mu, prm.fib_dir, prm.fib_mod,
                    T, status)
    k = np.empty_like(J)
    dk = np.empty_like(J)
    pst = np.zeros(J.shape, dtype=np.int8)
    permeability(J, gs.phi_s_ref, prm.law, prm.k0_mm2_per_MPa_s, prm.M, prm.e0, k, dk, pst)
    Fc = Fq[:, 0]
    w = -k[:, 0, None] * m.centroid_gradient(p, Fc)           # Darcy: -k F^-T grad_X p
    principal = np.linalg.eigvalsh(T[:, 0])
    return CentroidFields(Fc, J[:, 0], T[:, 0], principal, m.centroid_values(p), w, k[:, 0],
                          gs.phi_s_ref / J[:, 0], m.centroid_positions(x))
