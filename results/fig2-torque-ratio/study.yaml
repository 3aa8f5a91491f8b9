# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: fig2-torque-ratio
kind: torque_ratio
description: |
  Region of (H, relative margin) where the largest aerodynamic moment exceeds the largest gravity-gradient moment, 3U and 10x larger; ratio for SamSat-218D (486 km), SamSat-QB50 (405 km).
confirm_large_run: false
spacecraft:
  preset: samsat-218d
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.005, 0.025, 0.025]
  cp_offset_m: 0.05
  drag_coefficient: 2.2
orbit:
  altitude_km: 486.0
  inclination_deg: 51.6
  raan_deg: 0.0
  decay: false
  mu_m3_s2: 398600441800000.0
  earth_radius_km: 6371.0
  epoch: '2026-01-01'
environment:
  atmosphere: gost4401-81
  corotation: true
  torques: [aerodynamic, gravity_gradient]
  magnetic_field: none
  residual_dipole_A_m2:
    x: 0.0
    y: 0.0
    z: 0.0
map:
  spacecraft:
    preset: samsat-qb50
    size_m: null
    mass_kg: null
    inertia_kg_m2: null
    cp_offset_m: null
    drag_coefficient: null
  altitude_km: [200.0, 800.0, 10.0]
  relative_margin: [0.001, 0.499, 0.002]
  scale: [1.0, 10.0]
  density_ratio: 1.0
cases:
- label: SamSat-218D
- label: SamSat-QB50
  spacecraft:
    preset: samsat-qb50
    inertia_kg_m2: [0.0033, 0.012, 0.012]
    cp_offset_m: 0.055
  orbit:
    altitude_km: 405.0
