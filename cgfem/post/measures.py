"""Measures of the postgrowth experiments (paper Sec. 2.6, Figs. 8-12): pure functions of arrays.

Conventions (docs/theory.md §5):
* node planes: node_layer 0 = drain face ... n_thickness = supply face; node columns: the nodes
  of one in-plane position, one per plane, given as the node of each column on a plane
  (`DiscreteModel.plane_nodes`);
* slices: `n_slices` groups of equal numbers of element layers, index 0 = S (supply side);
* stresses in MPa, compression negative; strains are engineering, compression positive;
* void ratio e = V / V_s - 1 (V current volume, V_s solid volume), averaged over a group as
  sum(V) / sum(V_s) - 1 (volume weighted);
* permeability in mm^2/(MPa s) (code units; = m^2/(Pa s) * 1e12).
"""

from __future__ import annotations

import numpy as np

LAW_NAMES = {0: "exponential", 1: "holmes_mow"}


# ------------------------------------------------------------------------------------ slices
def slice_names(n_slices: int) -> list[str]:
    """Names of the slices from the supply side: S, M, D for three (the paper); S, D for two;
    S for one; L1 .. Ln (L1 = supply side) otherwise."""
    if n_slices == 3:
        return ["S", "M", "D"]
    if n_slices == 2:
        return ["S", "D"]
    if n_slices == 1:
        return ["S"]
    return [f"L{i + 1}" for i in range(n_slices)]


def slice_planes(n_thickness: int, n_slices: int) -> list[tuple[int, int]]:
    """(bottom, top) node planes of each slice, slice 0 = S (top plane = the supply face)."""
    if n_slices < 1 or n_thickness % n_slices:
        raise ValueError(f"n_thickness = {n_thickness} is not a multiple of n_slices = {n_slices}")
    per = n_thickness // n_slices
    return [(n_thickness - (s + 1) * per, n_thickness - s * per) for s in range(n_slices)]


def group_sum(values: np.ndarray, groups: np.ndarray, n: int) -> np.ndarray:
    """Sums of `values` (nel,) over each group 0..n-1 (bincount)."""
    return np.bincount(groups, weights=np.asarray(values, float), minlength=n)[:n]


def with_total(per_group: np.ndarray) -> np.ndarray:
    """Append the sum over groups (the whole specimen) to per-group sums."""
    per_group = np.asarray(per_group, float)
    return np.append(per_group, per_group.sum())


# ------------------------------------------------------------------------------------ volumes
def element_volumes(F: np.ndarray, dV: np.ndarray) -> np.ndarray:
    """Current element volumes sum_q det F_q dV_q (nel,): exact for trilinear hexahedra with the
    2x2x2 Gauss rule (det of the trilinear map is at most quadratic in each coordinate)."""
    return np.einsum("eq,eq->e", np.linalg.det(F), dV)


def void_ratio(V: np.ndarray, Vs: np.ndarray) -> np.ndarray:
    """Volume-weighted void ratio sum(V)/sum(V_s) - 1 (arrays of group sums, or element values)."""
    return np.asarray(V, float) / np.asarray(Vs, float) - 1.0


# ------------------------------------------------------------------------------------ permeability
def _law_code(law) -> int:
    if isinstance(law, str):
        inv = {v: k for k, v in LAW_NAMES.items()}
        if law not in inv:
            raise ValueError(f"unknown permeability law {law!r}")
        return inv[law]
    if int(law) not in LAW_NAMES:
        raise ValueError(f"unknown permeability law code {law!r}")
    return int(law)


def permeability_law(e, law, k0: float, M: float, e0: float) -> np.ndarray:
    """k(e) of the run's law with reference constants (k0, M, e0) (docs/guide-run.md, "Outputs"):
    exponential k0 exp(M (e - e0)/(1 + e0)); holmes_mow k0 (e/e0)^2 exp(M/2 [((1+e)/(1+e0))^2 - 1])."""
    e = np.asarray(e, float)
    code = _law_code(law)
    if code == 0:
        return k0 * np.exp(M * (e - e0) / (1.0 + e0))
    r = (1.0 + e) / (1.0 + e0)
    return k0 * (e / e0) ** 2 * np.exp(0.5 * M * (r * r - 1.0))


def refit_permeability(e, k, law, e_ref: float) -> tuple[float, float]:
    """(k0', M'): least squares of ln k over the points (e_i, k_i) in the law's form re-referenced at
    e_ref (the void ratio of the 0 % strain state):

    exponential  ln k = ln k0' + M' (e - e_ref)/(1 + e_ref)
    holmes_mow   ln k - 2 ln(e/e_ref) = ln k0' + M'/2 [((1 + e)/(1 + e_ref))^2 - 1]

    Both are linear in (ln k0', M'). For points from the same law with constants (k0, M, e0) the
    fit is exact: k0' = k(e_ref), M' = M (1+e_ref)/(1+e0) (exponential) or
    M ((1+e_ref)/(1+e0))^2 (holmes_mow), see `rereferenced_constants`.
    """
    e = np.asarray(e, float)
    y = np.log(np.asarray(k, float))
    code = _law_code(law)
    if code == 0:
        x = (e - e_ref) / (1.0 + e_ref)
    else:
        y = y - 2.0 * np.log(e / e_ref)
        x = 0.5 * (((1.0 + e) / (1.0 + e_ref)) ** 2 - 1.0)
    if e.size < 2 or np.ptp(x) == 0.0:
        raise ValueError("refit_permeability needs at least two distinct void ratios")
    A = np.stack([np.ones_like(x), x], axis=1)
    (lnk0, M), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(np.exp(lnk0)), float(M)


def rereferenced_constants(e_ref: float, law, k0: float, M: float, e0: float) -> tuple[float, float]:
    """Closed forms of the exact refit (docs/theory.md §1 and §5.2): (k(e_ref), M')."""
    code = _law_code(law)
    ratio = (1.0 + e_ref) / (1.0 + e0)
    k = float(permeability_law(e_ref, code, k0, M, e0))
    return k, float(M * ratio) if code == 0 else float(M * ratio ** 2)


# ------------------------------------------------------------------------------------ CC
def secant_modulus(stress_zz, strain) -> np.ndarray:
    """H_A = |stress_zz| / strain (NaN where the strain is 0)."""
    stress_zz = np.asarray(stress_zz, float)
    strain = np.asarray(strain, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(strain != 0.0, np.abs(stress_zz) / np.where(strain != 0.0, strain, 1.0),
                        np.nan)


def plane_mean_z(z: np.ndarray, node_layer: np.ndarray, n_planes: int) -> np.ndarray:
    """Mean current z of the nodes of each node plane 0..n_planes-1."""
    counts = np.bincount(node_layer, minlength=n_planes)
    return np.bincount(node_layer, weights=z, minlength=n_planes) / counts


def slice_heights(z, node_layer, planes: list[tuple[int, int]]) -> np.ndarray:
    """Height of each slice: mean z of its top node plane minus mean z of its bottom plane."""
    zp = plane_mean_z(np.asarray(z, float), node_layer, max(t for _, t in planes) + 1)
    return np.array([zp[t] - zp[b] for b, t in planes])


def slice_strains(z, z_ref, node_layer, planes) -> np.ndarray:
    """Engineering strain of each slice from its nodal heights (compression positive)."""
    return 1.0 - slice_heights(z, node_layer, planes) / slice_heights(z_ref, node_layer, planes)


def weighted_mean(values, weights, groups, n) -> np.ndarray:
    """Weighted means per group and, appended, over everything."""
    s = group_sum(np.asarray(values) * weights, groups, n)
    w = group_sum(weights, groups, n)
    return np.append(s / w, s.sum() / w.sum())


# ------------------------------------------------------------------------------------ geometry
def column_thickness(z: np.ndarray, bottom: np.ndarray, top: np.ndarray) -> np.ndarray:
    """Per node column: z of its supply-face node (`top`, one per column) minus z of its
    drain-face node (`bottom`, the same columns)."""
    return np.asarray(z)[top] - np.asarray(z)[bottom]


def mean_height(z, bottom, top, weights=None) -> float:
    """Free-swelling height: mean over node columns of the nodal thickness (supply z - drain z;
    `bottom`, `top`: the drain- and supply-face node of each column), weighted by the columns'
    face areas when `weights` (one per column) are given."""
    return float(np.average(column_thickness(z, bottom, top), weights=weights))


def rim_diameter(xy: np.ndarray, rim_nodes: np.ndarray) -> float:
    """2 x the mean distance of the rim nodes (all node planes) from the disk axis.
    xy: (nnodes, 2) or (nnodes, 3) current coordinates."""
    xy = np.asarray(xy)
    return float(2.0 * np.hypot(xy[rim_nodes, 0], xy[rim_nodes, 1]).mean())


def edge_lift(z: np.ndarray, drain_rim_nodes: np.ndarray, axis_node: int) -> float:
    """Drain-face z at the rim (mean over the rim nodes of the drain face) minus drain-face z on the
    axis, in the units of z. Positive when the edges curve toward the supply side (+z): the disk
    then rests on its drain face at the centre and this is the gap under the edge."""
    z = np.asarray(z)
    return float(z[drain_rim_nodes].mean() - z[axis_node])


# ------------------------------------------------------------------------------------ composition
def wet_weight(V, Vs, m_solid, rho_water: float) -> np.ndarray:
    """Wet weight = water filling the pore volume (V - V_s) rho_w + the solid masses (mg)."""
    return rho_water * (np.asarray(V, float) - np.asarray(Vs, float)) + np.asarray(m_solid, float)


def slice_composition(groups, n, *, V, Vs, m_gag, m_col, m_other, wwi, rho_water, rho_gag,
                      rho_col, scale=1.0) -> dict:
    """Per slice (0..n-1) and, last, for the total: masses, wet weights, content and
    concentration, and volume fractions of PG (GAG) and COL.

    V, Vs: current and solid element volumes; masses per element; wwi: each element's day-0 wet
    weight. `scale` multiplies masses and wet weights (4 for the full disk from a quarter model);
    ratios and volume fractions do not depend on it.
    """
    gag = with_total(group_sum(m_gag, groups, n))
    col = with_total(group_sum(m_col, groups, n))
    ww = with_total(group_sum(wet_weight(V, Vs, np.asarray(m_gag) + m_col + m_other, rho_water),
                              groups, n))
    wwi_s = with_total(group_sum(wwi, groups, n))
    vol = with_total(group_sum(V, groups, n))
    return {
        "gag_mg": scale * gag, "col_mg": scale * col, "ww_mg": scale * ww, "wwi_mg": scale * wwi_s,
        "gag_per_wwi": gag / wwi_s, "col_per_wwi": col / wwi_s,
        "gag_per_wwf": gag / ww, "col_per_wwf": col / ww,
        "phi_pg": gag / rho_gag / vol, "phi_col": col / rho_col / vol,
        "volume_mm3": scale * vol,
    }
