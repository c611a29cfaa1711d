# Smoke test: the paper's shear-trigger protocol (DOI 10.1115/1.3049856) on a coarse mesh for 2 days.
# For CI and `make smoke` (seconds, not a reproduction). Only the keys that differ from the defaults are
# given; the defaults are the paper's values (Tables 1-3), see `cgfem validate configs/smoke.yaml`.
name: smoke
description: coarse 6 x 6 mesh, 2 growth days, Tresca trigger, postgrowth on day 2

mesh:
  n_thickness: 6            # coarse (paper: 12, Sec. 2.6); a multiple of postgrowth.n_slices = 3
  n_radial: 6               # coarse (paper: 26)

protocol:
  permeation:
    velocity_um_per_s: 0.5  # Sec. 2.6
    mode: steady            # direct steady state (no transient ramp + hold): same daily state, fastest
  growth:
    days: 2                 # short run (paper: 12)
    increment: taylor       # Eq. (18), (1 + c dt)^(1/3) I
    trigger:
      kind: tresca          # Sec. 2.5: shear trigger, the nonhomogeneous case
      threshold_MPa: 0.07   # Sec. 2.5
      tresca: difference    # sigma_max - sigma_min (ABAQUS TRESC convention)
    rates_percent_per_day:  # Table 1, shear trigger
      unstimulated: {pg: 2.68, col: 0.43}
      stimulated:   {pg: 3.35, col: 0.59}

postgrowth:
  days: [2]                 # postgrowth tests on the last day
  cc_strains: [0.15, 0.30, 0.45]  # Sec. 2.6
  n_slices: 3               # S, M, D

output:
  vtu: true                 # exercise the VTU writer
  figures: false            # keep CI free of matplotlib rendering
