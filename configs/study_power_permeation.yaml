# Monte Carlo of specimen variability for the permeation-velocity trigger protocol: how many calf
# patellofemoral-groove (PFG) explants per group, and how many days of growth, are needed to detect
# the predicted changes (Ficklin, Davol & Klisch 2009, DOI 10.1115/1.3049856, Discussion)?
#   cgfem study configs/study_power_permeation.yaml --out results/study_power_permeation
#   cgfem power results/study_power_shear results/study_power_permeation
#
# Every case is one simulated specimen: the paper's day-0 values (Tables 1-3, Sec. 2.6) are the means,
# and the spreads below are specimen-to-specimen variability. References in [brackets] are the paper's.
# Where no source gives a spread for this tissue, the comment says so and a conservative (large) CV is
# chosen: a larger CV gives a larger, safer n. The keys are sampled independently (the real GAG - alpha1
# and COL - fibre-constant correlations would narrow some outcome spreads: independence is conservative
# for day-vs-day comparisons).
name: study_power_permeation
description: 12-day permeation trigger, postgrowth on days 0, 6 and 12, calf PFG specimen variability
base: paper_permeation.yaml

set:
  # The axisymmetric fast path at the paper's resolution (12 layers x 26 radial elements, from the base):
  # exact for the confined steps, its free release averages the fibre families over the azimuth
  # (docs/guide-run.md, "Two discretisations"); about 0.3 s per 12-day case with three postgrowth days (one thread).
  mesh.kind: axisymmetric
  postgrowth.days: [0, 6, 12]          # day-0 controls, and the paper's two growth durations (Sec. 2.6)
  output.vtu: false                    # a study case keeps its tables (checkpoints only with --keep-cases)
  output.figures: false

design: monte_carlo
samples: 200
seed: 1
# a disk whose steady state this mesh cannot represent (the drain-side compacted layer of a soft or
# impermeable disk needs more layers: docs/guide-study.md, "Mesh verdicts") runs again at the
# mesh.n_thickness that represents it, instead of being a failed row
refine_on_capacity: true

vary:
  # --- composition (Table 2: volume fractions from the constituent contents of this tissue source [42]
  #     and true densities [41]). Water balances every varied fraction so the four sum to 1.
  # GAG: [42] (calf PFG compressive properties and composition) and [37, 48, 49] (calf PFG explants
  # before culture) report GAG per wet weight as mean +- SD over specimens; the paper's Discussion uses
  # that variability to judge PG and COL changes detectable. The SD is not restated in the paper; 15 %
  # is a conservative CV (no value quoted here from those tables).
  - {key: specimen.composition.gag.volume_fraction, distribution: normal, mean: 0.014, cv: 0.15,
     low: 0.007, high: 0.021, balance: water}
  # COL: same sources [37, 42, 48, 49]; the paper notes COL changes "will require many specimens" given
  # this variability. No SD restated in the paper: 10 % is chosen (conservative for a 6 % change).
  - {key: specimen.composition.col.volume_fraction, distribution: normal, mean: 0.064, cv: 0.10,
     low: 0.040, high: 0.088, balance: water}
  # --- PG constants (Table 3, from the compartment model [36] with the data of [42]): alpha1 scales the
  # PG swelling stress. No spread is given for the fitted constant; 20 % (lognormal) is chosen.
  - {key: material.pg.alpha1_MPa, distribution: lognormal, mean: 0.046, cv: 0.20}
  # --- COL constants (Table 3): mu was measured on deeper tissue [44]. Public torsional-shear data for
  # immature bovine cartilage (Soltz & Ateshian, J Biomech Eng 122, 2000: mu = 0.17 +- 0.06 MPa) give a
  # CV of 35 %, used here.
  - {key: material.col.mu_MPa, distribution: lognormal, mean: 0.11, cv: 0.35}
  # Fibre constants fitted in [43]: no spread is given; 30 % (lognormal) is chosen for gamma3 (axial) and
  # delta (secondary families), the constants that carry the CC and release responses.
  - {key: material.col.gamma3_MPa, distribution: lognormal, mean: 0.27, cv: 0.30}
  - {key: material.col.delta_MPa, distribution: lognormal, mean: 0.53, cv: 0.30}
  # --- permeability (Sec. 2.6, from the experimental measurements of [42]). Soltz & Ateshian (2000)
  # give k = 3.62 +- 0.97 e-16 m^4/(N s) for immature bovine cartilage in CC: CV 27 %; 30 % is used,
  # truncated at +-60 % (much lower k0 has no steady state at 0.5 um/s: such a case is a row with status
  # no_steady_state, not a crash).
  - {key: material.permeability.k0_m2_per_Pa_s, distribution: lognormal, mean: 2.46e-15, cv: 0.30,
     low: 1.0e-15, high: 4.0e-15}
  # M: no spread given in [42] as restated; 10 % is chosen.
  - {key: material.permeability.M, distribution: normal, mean: 8.88, cv: 0.10, low: 5.0, high: 13.0}
  # --- growth rates (Table 1): unstimulated rates from 13-day free-swelling culture of calf PFG explants
  # [6, 37] (mean mass changes); stimulated rates from [25, 27] (+50 % PG, +25 % COL). The paper gives
  # no spread of the rates; the between-specimen CV of 13-day GAG and COL gains in [37] is not restated,
  # so 25 % (PG) and 30 % (COL) are chosen, truncated at 0 (no net loss).
  - {key: protocol.growth.rates_percent_per_day.unstimulated.pg, distribution: normal, mean: 2.68, cv: 0.25, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.stimulated.pg, distribution: normal, mean: 4.02, cv: 0.25, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.unstimulated.col, distribution: normal, mean: 0.43, cv: 0.30, low: 0.0}
  - {key: protocol.growth.rates_percent_per_day.stimulated.col, distribution: normal, mean: 0.53, cv: 0.30, low: 0.0}

power:
  alpha: 0.05
  power: 0.8
  n_max: 30
  measurement_sd:
    release.edge_lift_um: 10           # optical edge lift (the paper proposes optical methods as in [44]); conservative
    release.height_mm: 0.01            # micrometer / optical height
    release.diameter_mm: 0.02          # optical diameter
    "slices.*.gag_*": "5%"             # DMMB assay repeatability
    "slices.*.col_*": "5%"             # hydroxyproline assay repeatability
    "slices.*.H_A_*": "10%"            # confined-compression modulus
