# Which growth durations should a shear-trigger experiment use, and how many disks at each, to
# estimate the growth functions (Ficklin, Davol & Klisch 2009, DOI 10.1115/1.3049856, Table 1)?
# The paper keeps them constant "while planning experiments of different growth durations to
# quantify the temporal change in the growth functions" (Discussion); this plan answers the first
# question of such an experiment: the harvest days. Method and the answer: docs/guide-plan.md.
#   cgfem plan configs/plan_shear_durations.yaml --workers 2
name: plan_shear_durations
description: shear trigger, 30 disks over harvest days 0-16, 4 day-0 controls, D-optimal for the four rates
  and the time constant of their decay
base: paper_shear.yaml

set:
  # the axisymmetric fast path at the paper's resolution (12 layers x 26 radial elements): exact for
  # the confined growth protocol and the slice composition (README, "Two discretisations")
  mesh.kind: axisymmetric
  protocol.growth.days: 16     # the paper's 12 days extended to the longest candidate duration
  # Rates that fall as the culture goes on (the Discussion's suggestion): increment t uses
  # c exp(-t / tau). The prior tau = 20 days (the rates fall to 1/e in 20 days, to 55 % by day 12)
  # is an ASSUMPTION: the paper gives no value. The design is locally optimal at this tau (and at
  # the Table 1 rates); rerun with other plausible values (e.g. 10 or 40 days) to see how robust it is.
  protocol.growth.rate_law: time_decay
  protocol.growth.decay_days: 20

# The Table 1 growth functions (%/day of current mass at the start of the culture) and the time
# constant of their decay (days), each estimated from the experiment.
estimate:
  - protocol.growth.rates_percent_per_day.unstimulated.pg
  - protocol.growth.rates_percent_per_day.unstimulated.col
  - protocol.growth.rates_percent_per_day.stimulated.pg
  - protocol.growth.rates_percent_per_day.stimulated.col
  - protocol.growth.decay_days

candidate_days: [0, 2, 4, 6, 8, 10, 12, 14, 16]   # harvest days to choose from; growth runs to day 16
specimens: 30                                     # disks in the whole experiment
fixed: {0: 4}                                     # at least 4 day-0 controls (harvested before growth)
criterion: D                                      # maximise det of the Fisher information

# Each harvested disk is assayed whole (total) and as supply (S) and drain (D) slices (Sec. 2.6,
# Figs. 8 and 10). The SD of one measurement on one disk combines the specimen-to-specimen spread
# of the contents and the assay repeatability, sqrt(cv_specimen^2 + cv_assay^2):
# * cv_specimen: 15 % (GAG) and 10 % (COL), the spreads chosen for calf PFG explants in
#   configs/study_power_shear.yaml (sources [37, 42, 48, 49] of the paper report GAG and COL per wet
#   weight as mean +- SD, but the paper does not restate the SDs: the values are assumed);
# * cv_assay: 5 % for the DMMB (GAG) and hydroxyproline (COL) assays, the repeatabilities used by
#   configs/study_power_shear.yaml (assumed);
# so GAG/WWI: sqrt(15^2 + 5^2) = 16 %, COL/WWI: sqrt(10^2 + 5^2) = 11 % of the model value.
measures:
  - {measure: gag_per_wwi, slice: total, sd: "16%"}
  - {measure: col_per_wwi, slice: total, sd: "11%"}
  - {measure: gag_per_wwi, slice: S, sd: "16%"}
  - {measure: col_per_wwi, slice: S, sd: "11%"}
  - {measure: gag_per_wwi, slice: D, sd: "16%"}
  - {measure: col_per_wwi, slice: D, sd: "11%"}
