# Parameter uncertainty from a pilot experiment (docs/guide-pilot.md): each case is one plausible set of
# the four shear-trigger growth rates, drawn jointly from the fit of the pilot
# (cgfem fit configs/pilot_shear_example.csv ... --out results/pilot_shear_fit; the commands are in the
# guide). The example pilot is SYNTHETIC (configs/make_pilot_example.py), so are the answers.
#   cgfem study configs/study_pilot_shear.yaml --out results/study_pilot_shear --workers 2
#   cgfem power results/study_pilot_shear --pilot configs/pilot_shear_example.csv
# The specimens' spread does not enter the cases: `cgfem power --pilot` takes it from the pilot's
# pooled CVs; the cases carry what the pilot leaves uncertain about the mean response (the rates), which
# gives the assurance (the power averaged over that uncertainty).
name: study_pilot_shear
description: 12-day shear trigger, postgrowth on days 0, 6 and 12, growth rates drawn from the pilot's fit
base: paper_shear.yaml

set:
  # the axisymmetric path, 12 layers x 13 radial elements: the confined steps (composition, CC) do not depend
  # on the radial count, the released diameter and edge lift are within 0.01 % and 0.6 % of the paper's
  # 26 (measured on this base, days 6 and 12); about 2 s per case
  mesh.kind: axisymmetric
  mesh.n_radial: 13
  postgrowth.days: [0, 6, 12]          # the main experiment's candidate days
  output.vtu: false
  output.figures: false

design: monte_carlo
samples: 100
seed: 1

vary:
  - {from_fit: ../results/pilot_shear_fit}   # the fit's folder, relative to this file

power:
  alpha: 0.05
  power: 0.8
  n_max: 30
  measurement_sd:                      # for the outcomes the pilot did not measure (as the shipped shear study)
    release.edge_lift_um: 10
    release.height_mm: 0.01
    release.diameter_mm: 0.02
    "slices.*.gag_*": "5%"
    "slices.*.col_*": "5%"
    "slices.*.H_A_*": "10%"
