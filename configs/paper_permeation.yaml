# Paper protocol, permeation-velocity trigger (DOI 10.1115/1.3049856, Secs. 2.5-2.6, Tables 1-3).
# 12 days of growth in the steady-state permeation bioreactor; postgrowth tests on days 6 and 12.
# `cgfem validate configs/paper_permeation.yaml` prints every key with its default filled in.
name: paper_permeation
description: permeation-velocity trigger 0.25 um/s, 12 growth days, postgrowth on days 6 and 12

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
    days: 12                # Sec. 2.6: growth terminated on day 12 (increments on days 0..11)
    dt_days: 1              # Sec. 2.6: Delta t = 1 day
    # Interpretation choice: Eq. (18) first-order Taylor increment (1 + c dt)^(1/3) I with dt = 1 day; it
    # reproduces the paper's permeation-trigger +61% GAG content and +37% GAG concentration;
    # exp(c dt) (Eq. 9), like refining dt, gives 62% / 38%.
    increment: taylor
    trigger:
      kind: permeation_velocity   # Sec. 2.5: on-off trigger at the element centroid
      threshold_um_per_s: 0.25    # Sec. 2.5
      # Interpretation choice: the trigger magnitude is the Darcy (volumetric) flux |w| = |phi_f (v_f - v_s)|,
      # which is uniform (0.5 um/s) in steady permeation, so every element is stimulated, as the paper states.
      velocity: darcy
    rates_percent_per_day:        # Table 1, permeation trigger (%/day of current mass)
      unstimulated: {pg: 2.68, col: 0.43}
      stimulated:   {pg: 4.02, col: 0.53}

postgrowth:                 # Sec. 2.6: transfer to CC chamber, confined compression, release, slicing
  days: [6, 12]             # Sec. 2.6: growth terminated on day 6 or day 12 before postgrowth testing
  cc_strains: [0.15, 0.30, 0.45]  # Sec. 2.6: CC ramps to 15%, 30%, 45% strain
  n_slices: 3               # Figs. 8, 10: supply (S), middle (M), drain (D) slices

output:
  vtu: true
  figures: true
