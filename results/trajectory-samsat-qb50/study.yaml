# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: trajectory-samsat-qb50
kind: trajectory
description: |
  SamSat-QB50, 330 km, alpha0 = 15 deg, 1-sigma deployer tip-off, two orbits (10800 s).
confirm_large_run: false
spacecraft:
  preset: samsat-qb50
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.0033, 0.012, 0.012]
  cp_offset_m: 0.055
  drag_coefficient: 2.2
orbit:
  altitude_km: 330.0
  inclination_deg: 51.6
  raan_deg: 0.0
  decay: false
  mu_m3_s2: 398600441800000.0
  earth_radius_km: 6371.0
  epoch: '2026-01-01'
environment:
  atmosphere: gost4401-81
  corotation: false
  torques: [aerodynamic, gravity_gradient]
  magnetic_field: none
  residual_dipole_A_m2:
    x: 0.0
    y: 0.0
    z: 0.0
initial:
  alpha0_deg: 15.0
  plane_angle_deg: 0.0
  rates:
    law: fixed
    frame: orbital
    deg_s:
      x: 0.1667
      y: 0.8333
      z: 0.8333
simulation:
  horizon_s: 10800.0
  method: rk4
  step_s: 0.5
  output_step_s: 10.0
  locate_face_crossings: true
montecarlo:
  realisations: 1000
  seed: 1
  chunk_size: null
