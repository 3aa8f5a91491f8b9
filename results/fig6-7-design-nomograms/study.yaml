# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: fig6-7-design-nomograms
kind: design_bound
description: |
  Required d = dx l b / Jn for alpha_max < alpha* (20, 30 deg) with p* = 0.95, Rayleigh tip-off, H = 250-500 km; tolerated sigma of SamSat-QB50, at 380 km in particular.
confirm_large_run: false
spacecraft:
  preset: samsat-qb50
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.0033, 0.012, 0.012]
  cp_offset_m: 0.055
  drag_coefficient: 2.2
environment:
  atmosphere: gost4401-81
  corotation: true
  torques: [aerodynamic, gravity_gradient]
  magnetic_field: none
  residual_dipole_A_m2:
    x: 0.0
    y: 0.0
    z: 0.0
design:
  altitude_km:
    min: 250.0
    max: 500.0
    step: 10.0
  alpha_star_deg: [20.0, 30.0]
  p_star: 0.95
  alpha0_deg: 0.0
  rates:
    law: rayleigh
    sigma_deg_s: [0.02, 0.05, 0.1, 0.2, 0.5]
  report_altitude_km: 380.0
  nomogram:
    cp_offset_m:
      min: 0.0
      max: 0.1
      step: 0.001
    transverse_inertia_kg_m2: [0.008, 0.012, 0.016, 0.02, 0.025]
