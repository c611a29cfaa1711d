"""Convergence of the flux capacity with the layers through the thickness (the table in docs/theory.md).

    .venv/bin/python benchmarks/capacity_convergence.py [--hostile-case 23] [--markdown]

For each disk, on day 0 in the bioreactor (precompressed to 0.25 mm): the largest steady inflow
(um/s) of the confined column of the 12-layer mesh cut into m = 1, 2, 4, 8 sublayers per layer (12,
24, 48, 96 layers: on day 0 the exact column of a 12 m-layer mesh) and the mesh-converged value
(`cgfem.protocol.capacity.capacity_convergence`: refined until two successive refinements agree to
0.5 %), against two independent references of tests/reference (nothing from cgfem): the discrete
1D model of the same cells (tests/reference/dayloop.discrete_capacity: the equations the linear
elements reduce to in 1D, marched element by element from the drain, its capacity the largest flux
for which the marched column fits the platen height) at 12 and 48 layers, and the exact continuum
capacity (tests/reference/oned.max_steady_velocity).

Disks: the paper's day-0 disk with the exponential law and with the printed Eq. (6) (holmes_mow),
a soft/impermeable draw of configs/study_stress_shear.yaml (the shipped shear tissue with every
spread doubled; `--hostile-case`), and the paper's disk with k0 = 1e-15 m^2/(Pa s) (the disk of
the mesh-verdict test, tests/test_confined.py).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

H_PLATEN, H0 = 0.25, 0.29


# ------------------------------------------------------------------ cgfem
def cgfem_levels(cfg):
    from cgfem.protocol import confined
    from cgfem.protocol.capacity import capacity_convergence
    from cgfem.protocol.predictor import column_for
    from cgfem.protocol.specimen import build_specimen, day0_growth_state

    sp = build_specimen(cfg)
    gs = day0_growth_state(sp)
    x, _ = confined.drained_equilibrium(sp, np.zeros(sp.model.ndof), gs, platen_from=H0,
                                        platen_to=H_PLATEN, name="precompression")
    col = column_for(sp, gs)
    return capacity_convergence(col, col.restrict(x)[0], 5e-4)


def disks(hostile_case: int):
    from support import small_config

    from cgfem.config import load_config_dict
    from cgfem.study.spec import load_study

    base = {"kind": "axisymmetric", "n_thickness": 12, "n_radial": 2}
    out = [("paper day 0, exponential law", small_config({}, **base)),
           ("paper day 0, Eq. (6) (holmes_mow)",
            small_config({"material": {"permeability": {"law": "holmes_mow"}}}, **base))]
    study = load_study(ROOT / "configs" / "study_stress_shear.yaml")
    case = study.cases[hostile_case]
    data = case.cfg.model_dump(mode="json")
    data["mesh"].update(n_thickness=12, n_radial=2)
    out.append((f"study_stress_shear {case.name} (k0 {case.values['material.permeability.k0_m2_per_Pa_s']:.3g}, "
                f"alpha1 {case.values['material.pg.alpha1_MPa']:.3g} MPa)", load_config_dict(data)))
    out.append(("paper day 0, k0 = 1e-15 m^2/(Pa s)",
                small_config({"material": {"permeability": {"k0_m2_per_Pa_s": 1e-15}}}, **base)))
    return out


def material_1d(cfg):
    from reference.material_1d import Material1D

    m, c = cfg.material, cfg.specimen.composition
    return Material1D(alpha1=m.pg.alpha1_MPa, alpha2=m.pg.alpha2, mu=m.col.mu_MPa,
                      gamma1=m.col.gamma1_MPa, gamma2=m.col.gamma2_MPa, gamma3=m.col.gamma3_MPa,
                      delta=m.col.delta_MPa, phi12_deg=m.col.phi12_deg, phi13_deg=m.col.phi13_deg,
                      phi23_deg=m.col.phi23_deg, k0=m.permeability.k0_m2_per_Pa_s * 1e12,
                      M=m.permeability.M, phi_s0=1.0 - c.water.volume_fraction,
                      law=m.permeability.law)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hostile-case", type=int, default=23)
    ap.add_argument("--markdown", action="store_true", help="print the docs/theory.md table")
    args = ap.parse_args()
    from reference import oned
    from reference.dayloop import discrete_capacity

    rows = []
    for name, cfg in disks(args.hostile_case):
        t0 = time.perf_counter()
        conv = cgfem_levels(cfg)
        t_cgfem = time.perf_counter() - t0
        mat = material_1d(cfg)
        d12, d48 = (discrete_capacity(oned.day0_rows(n, mat), H_PLATEN, H0, mat) for n in (12, 48))
        exact = oned.max_steady_velocity(material=mat, n_layers=12)
        lv = {layers: cap for _, layers, cap, _ in conv.levels}
        rows.append((name, [lv.get(n, math.nan) for n in (12, 24, 48, 96)], conv, d12, d48, exact,
                     t_cgfem))
        print(f"{name}: " + ", ".join(f"{n}: {lv.get(n, math.nan) * 1e3:.4f}" for n in (12, 24, 48, 96))
              + f" | converged {conv.converged * 1e3:.4f} um/s ({conv.describe()}) | discrete 1D "
              f"12: {d12 * 1e3:.4f}, 48: {d48 * 1e3:.4f} | exact 1D {exact * 1e3:.4f} um/s | "
              f"{t_cgfem:.1f} s", flush=True)
    if args.markdown:
        print()
        print("| disk (day 0) | 12 layers | 24 | 48 | 96 | converged (layers) | discrete 1D, 12 / 48 "
              "| exact 1D |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for name, caps, conv, d12, d48, exact, _ in rows:
            c = " | ".join(f"{v * 1e3:.4f}" for v in caps)
            print(f"| {name} | {c} | {conv.converged * 1e3:.4f} ({conv.layers}) | "
                  f"{d12 * 1e3:.4f} / {d48 * 1e3:.4f} | {exact * 1e3:.4f} |")


if __name__ == "__main__":
    main()
