# The paper's day-0 "verification specimen" (DOI 10.1115/1.3049856, Sec. 2.6): precompression and the
# day-0 permeation steady state, no growth, then the postgrowth tests. Regression targets of this
# reproduction (the paper plots but does not print them): H_A = 0.506 / 0.487 / 0.569 MPa at 15 / 30 / 45%,
# refitted M = 8.88 (the day-0 constant), zero edge lift, unchanged composition.
# `cgfem validate configs/paper_day0.yaml` prints every key with its default filled in.
name: paper_day0
description: day-0 verification specimen, no growth, postgrowth on day 0

specimen:
  diameter_mm: 3.2          # Sec. 2.6: disk 3.2 mm diameter ...
  height_mm: 0.29           # ... and 0.29 mm thick
  composition:              # Table 2: day-0 volume fractions phi^alpha (sum 1) and true densities rho^alphaT
    water: {volume_fraction: 0.886, true_density_mg_per_mm3: 1.000}
    col:   {volume_fraction: 0.064, true_density_mg_per_mm3: 1.439}
    gag:   {volume_fraction: 0.014, true_density_mg_per_mm3: 1.852}   # PG mass counted as GAG mass
    other: {volume_fraction: 0.036, true_density_mg_per_mm3: 1.351}   # inert, constant mass

mesh:
  kind: quarter_disk        # Sec. 2.6 / Fig. 4: one quarter of the disk, symmetry planes
  n_thickness: 12           # Sec. 2.6: "12 elements thick" (4 per S/M/D slice)
  n_radial: 26              # 7812 bricks = 12 x 651; 1.6 mm / 26 = 61.5 um radial size (inferred layout)

material:
  pg:                       # Eq. (A2): T^p = -alpha1 (J_e^p)^(-alpha2) I; Table 3
    alpha1_MPa: 0.046
    alpha2: 2.02
  col:                      # Eqs. (A4)-(A6): neo-Hookean + 3 primary + 6 secondary tension-only families; Table 3
    mu_MPa: 0.11
    gamma1_MPa: 0.53
    gamma2_MPa: 0.53
    gamma3_MPa: 0.27        # E3 = normal to the articular surface = test axis z
    delta_MPa: 0.53         # each of the six secondary families has its own delta (gives the paper's 37%)
    phi12_deg: 45
    phi13_deg: 35
    phi23_deg: 35
  permeability:
    # Interpretation choice: the exponential (Lai-Mow) law k = k0 exp(M (e - e0)/(1 + e0)), not the printed
    # Eq. (6) (holmes_mow). Eq. (6) gives a ~1.3 MPa day-0 pressure drop and diverges; the exponential law
    # gives the paper's 0.29 MPa (Sec. 3). e includes deposited solid; k0, e0, M are day-0 constants.
    law: exponential
    k0_m2_per_Pa_s: 2.46e-15  # Sec. 2.6
    M: 8.88                   # Sec. 2.6

protocol:
  precompression:
    height_mm: 0.25         # Sec. 2.6: supply platen 0.29 -> 0.25 mm (14%), held during growth
  permeation:
    velocity_um_per_s: 0.5  # Sec. 2.6: 0.50 um/s, prescribed as Darcy flux on the supply face, p = 0 at the drain
    ramp_s: 500             # Sec. 2.6: ramp 0 -> 0.50 um/s over 500 s (used by mode: transient)
    # steady: solve the steady Darcy + equilibrium problem directly; it is the same daily steady state the
    # paper's ABAQUS ramp + hold (mode: transient) converges to, and the growth sees only that state.
    mode: steady
    flux_area: current      # flux per current supply-face area (the platen is rigid and fixed at 0.25 mm)
  growth:
    days: 0                 # Sec. 2.6: "the first specimen immediately undergoes the postgrowth measurement"
    dt_days: 1              # Sec. 2.6 (unused without growth days)
    increment: taylor       # Eq. (18) (unused without growth days)
    trigger:
      kind: none            # no growth, so no trigger
    rates_percent_per_day:  # Table 1 (unused without growth days)
      unstimulated: {pg: 2.68, col: 0.43}
      stimulated:   {pg: 4.02, col: 0.53}

postgrowth:                 # Sec. 2.6: transfer to CC chamber, confined compression, release, slicing
  days: [0]                 # Sec. 2.6: postgrowth tests on the day-0 specimen
  cc_strains: [0.15, 0.30, 0.45]  # Sec. 2.6: CC ramps to 15%, 30%, 45% strain
  n_slices: 3               # Figs. 8, 10: supply (S), middle (M), drain (D) slices

output:
  vtu: true
  figures: true
