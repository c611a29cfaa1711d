# A hostile study: the shipped shear tissue (configs/study_power_shear.yaml) with every spread doubled,
# 1000 specimens. It tests that every draw of a much more variable tissue gets a physical verdict:
# `done`, `no_steady_state` (the mesh-converged flux capacity of the disk is below 0.5 um/s) or
# `contact_lost` (the platen stress turns tensile), and never `failed`.
#   cgfem study configs/study_stress_shear.yaml --out results/study_stress_shear
#
# The means are those of the shipped study (the paper's Tables 1-3 and Sec. 2.6); every cv is twice the
# shipped one. Truncation: where the shipped study truncates, the interval is widened to the same number
# of standard deviations of the doubled spread (the same quantiles in log space for the lognormal k0),
# clipped to the key's allowed range (volume fractions >= 0, rates: no net loss); the lognormal
# constants without truncation stay untruncated (always > 0).
name: study_stress_shear
description: shear trigger, every specimen spread of study_power_shear doubled, 1000 specimens
base: paper_shear.yaml

set:
  mesh.kind: axisymmetric              # the paper's resolution (12 x 26) on the axisymmetric fast path
  postgrowth.days: [0, 6, 12]
  output.vtu: false
  output.figures: false

design: monte_carlo
samples: 1000
seed: 1
# soft or impermeable draws need more layers to represent their steady state: such a case runs again at
# the mesh.n_thickness the mesh verdict names (docs/guide-study.md, "Mesh verdicts")
refine_on_capacity: true

vary:
  # shipped: cv 0.15 truncated at +-3.33 sd (0.007, 0.021); doubled: 0.028 above, the fraction's bound 0 below
  - {key: specimen.composition.gag.volume_fraction, distribution: normal, mean: 0.014, cv: 0.30,
     low: 0.0, high: 0.028, balance: water}
  # shipped: cv 0.10 truncated at +-1.875 sd (0.040, 0.088)
  - {key: specimen.composition.col.volume_fraction, distribution: normal, mean: 0.064, cv: 0.20,
     low: 0.016, high: 0.112, balance: water}
  - {key: material.pg.alpha1_MPa, distribution: lognormal, mean: 0.046, cv: 0.40}
  - {key: material.col.mu_MPa, distribution: lognormal, mean: 0.11, cv: 0.70}
  - {key: material.col.gamma3_MPa, distribution: lognormal, mean: 0.27, cv: 0.60}
  - {key: material.col.delta_MPa, distribution: lognormal, mean: 0.53, cv: 0.60}
  # shipped: cv 0.30 truncated at the log-space quantiles z = -2.92 and +1.80 (1e-15, 4e-15)
  - {key: material.permeability.k0_m2_per_Pa_s, distribution: lognormal, mean: 2.46e-15, cv: 0.60,
     low: 4.2e-16, high: 5.7e-15}
  # shipped: cv 0.10 truncated at -4.37 and +4.64 sd (5, 13)
  - {key: material.permeability.M, distribution: normal, mean: 8.88, cv: 0.20, low: 1.12, high: 17.1}
  - {key: protocol.growth.rates_percent_per_day.unstimulated.pg, distribution: normal, mean: 2.68, cv: 0.50, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.stimulated.pg, distribution: normal, mean: 3.35, cv: 0.50, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.unstimulated.col, distribution: normal, mean: 0.43, cv: 0.60, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.stimulated.col, distribution: normal, mean: 0.59, cv: 0.60, low: 0.0}

power:
  alpha: 0.05
  power: 0.8
  n_max: 30
  measurement_sd:
    release.edge_lift_um: 10
    release.height_mm: 0.01
    release.diameter_mm: 0.02
    "slices.*.gag_*": "5%"
    "slices.*.col_*": "5%"
    "slices.*.H_A_*": "10%"
