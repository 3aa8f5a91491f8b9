# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: fig5-critical-rates
kind: critical_rates
description: |
  Critical roll rates (19)-(21) of SamSat-218D versus altitude, 200-300 km, GOST 4401-81.
confirm_large_run: false
spacecraft:
  preset: samsat-218d
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.005, 0.025, 0.025]
  cp_offset_m: 0.05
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
critical:
  altitudes_km:
    min: 200.0
    max: 300.0
    step: 1.0
  reference_roll_rate_deg_s: 0.4
