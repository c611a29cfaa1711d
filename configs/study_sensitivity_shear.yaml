# Which tissue properties drive the specimen-to-specimen spread of the shear (Tresca) trigger protocol's
# outcomes: Sobol' indices (docs/guide-sensitivity.md) of the 12 sampled keys of the shipped shear Monte
# Carlo, configs/study_power_shear.yaml, with the same base, fixed overrides and marginals (the sources and
# reasons of every spread are the comments there).
#   cgfem study configs/study_sensitivity_shear.yaml --out results/study_sensitivity_shear
#   cgfem sensitivity results/study_sensitivity_shear
#
# Saltelli's design: N = 256 base samples of a scrambled Sobol' sequence (seeded by seed) give
# N (2k + 2) = 256 x 26 = 6656 cases for the k = 12 keys. The keys are sampled independently, which the
# indices assume (a correlation between keys would be assigned to whichever key carries it).
#
# Two choices differ from the power study, both so that the estimator has complete base samples (a
# base sample with one case that did not finish is left out with all its 26 rows):
# * protocol.contact_check: false. At 14 % precompression about 40 % of this tissue's disks have a
#   tensile supply-platen stress on day 0 (the verdict contact_lost in configs/study_power_shear.yaml);
#   with the check on, almost every base sample would have such a case and no index could be
#   computed. The indices here are of the bonded model (the disk held at both platens, as the paper
#   models it), and the outcome day0.daily.supply_stress_zz_MPa (> 0: the disk would lift off) says
#   which properties make a disk lose contact.
# * postgrowth on day 12 only (the day the indices are read for; the day-0 tests' outcomes depend on
#   the composition keys alone): 6656 cases in about 15 min on 2 workers.
# refine_on_capacity reruns a disk whose mesh cannot carry the velocity at a finer mesh, as in the
# power studies, so only disks without a steady state (mesh-converged) are holes.
name: study_sensitivity_shear
description: 12-day shear trigger, postgrowth on day 12, Sobol' indices of calf PFG specimen variability (bonded model)
base: paper_shear.yaml
refine_on_capacity: true

set:                                   # as in configs/study_power_shear.yaml, but for the two choices above
  mesh.kind: axisymmetric
  postgrowth.days: [12]
  protocol.contact_check: false
  output.vtu: false
  output.figures: false

design: saltelli
samples: 256                           # N base samples (a power of 2)
seed: 1

vary:                                  # the marginals of configs/study_power_shear.yaml, key by key
  # composition (Table 2); water balances every varied fraction so the four sum to 1
  - {key: specimen.composition.gag.volume_fraction, distribution: normal, mean: 0.014, cv: 0.15,
     low: 0.007, high: 0.021, balance: water}
  - {key: specimen.composition.col.volume_fraction, distribution: normal, mean: 0.064, cv: 0.10,
     low: 0.040, high: 0.088, balance: water}
  # PG and COL constants (Table 3)
  - {key: material.pg.alpha1_MPa, distribution: lognormal, mean: 0.046, cv: 0.20}
  - {key: material.col.mu_MPa, distribution: lognormal, mean: 0.11, cv: 0.35}
  - {key: material.col.gamma3_MPa, distribution: lognormal, mean: 0.27, cv: 0.30}
  - {key: material.col.delta_MPa, distribution: lognormal, mean: 0.53, cv: 0.30}
  # permeability (Sec. 2.6); k0 truncated at +-60 % as there (low k0 has no steady state at 0.5 um/s:
  # such cases are holes, reported by cgfem sensitivity)
  - {key: material.permeability.k0_m2_per_Pa_s, distribution: lognormal, mean: 2.46e-15, cv: 0.30,
     low: 1.0e-15, high: 4.0e-15}
  - {key: material.permeability.M, distribution: normal, mean: 8.88, cv: 0.10, low: 5.0, high: 13.0}
  # growth rates (Table 1, shear trigger), truncated at 0 (no net loss)
  - {key: protocol.growth.rates_percent_per_day.unstimulated.pg, distribution: normal, mean: 2.68, cv: 0.25, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.stimulated.pg, distribution: normal, mean: 3.35, cv: 0.25, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.unstimulated.col, distribution: normal, mean: 0.43, cv: 0.30, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.stimulated.col, distribution: normal, mean: 0.59, cv: 0.30, low: 0.0}
