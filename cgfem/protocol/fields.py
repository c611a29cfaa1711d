"""Derived quantities of a solved state: the daily summary row and through-thickness profiles.

All values are read at element centroids (the paper's convention) and averaged over the elements of
each layer for the profiles (layer 1 = drain side ... n = supply side).
"""

from __future__ import annotations

import numpy as np

from cgfem.protocol.specimen import CentroidFields

K_CODE_TO_SI = 1e-12      # mm^2/(MPa s) -> m^2/(Pa s)
MM_S_TO_UM_S = 1e3


def platen_stress(sp, x, gs, dm_name="permeation") -> float:
    """Mean total axial stress on the supply face from the platen reaction force, MPa."""
    dm = sp.model.bc(dm_name)
    ev = sp.assembler.assemble(x, dm, gs, steady=True, with_tangent=False)
    return sp.model.axial_force(ev.R_full, "supply") / sp.model.face_area("supply")


def principal_stretch_min(F: np.ndarray) -> np.ndarray:
    """Smallest principal stretch of F (nel,3,3)."""
    C = np.einsum("eki,ekj->eij", F, F)
    return np.sqrt(np.linalg.eigvalsh(C)[:, 0])


def daily_row(day, sp, cf: CentroidFields, p_supply, total_szz, stimulated, newton_its, wall_s,
              tresca_half=False) -> dict:
    return {
        "day": day,
        "pressure_drop_MPa": p_supply,
        "supply_stress_zz_MPa": total_szz + p_supply,
        "max_tresca_MPa": float(cf.tresca(tresca_half).max()),
        "stimulated_fraction": float(np.mean(stimulated)),
        "max_compressive_strain": float((1.0 - principal_stretch_min(cf.F)).max()),
        "newton_iterations": int(newton_its),
        "wall_s": float(wall_s),
    }


def layer_profiles(day, sp, cf: CentroidFields, stimulated, tresca_half=False) -> list[dict]:
    layer = sp.mesh.layer
    n = sp.mesh.n_thickness
    rr, tt, zz = cf.cylindrical_stress()
    flux = np.linalg.norm(cf.w, axis=1) * MM_S_TO_UM_S
    tres = cf.tresca(tresca_half)
    cols = {
        "z_mm": cf.centroid[:, 2], "pressure_MPa": cf.p, "tresca_MPa": tres, "stress_rr_MPa": rr,
        "stress_tt_MPa": tt, "stress_zz_MPa": zz, "stretch_zz": cf.F[:, 2, 2],
        "flux_um_per_s": flux, "permeability_m2_per_Pa_s": cf.k * K_CODE_TO_SI,
        "stimulated_fraction": np.asarray(stimulated, float), "phi_s": cf.phi_s,
    }
    counts = np.bincount(layer, minlength=n)
    means = {name: (np.bincount(layer, weights=v, minlength=n) / counts).tolist()
             for name, v in cols.items()}
    return [{"day": day, "layer": L + 1, **{name: m[L] for name, m in means.items()}}
            for L in range(n)]
