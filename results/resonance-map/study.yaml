# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: resonance-map
kind: resonance_map
description: |
  SamSat-218D descending two days from 270 km: at 20 roll rates (0.1-2 deg/s), 200 random transverse tip-offs each; the fraction whose alpha envelope jumps by each altitude, over the critical curves (19)-(21).
confirm_large_run: false
spacecraft:
  preset: samsat-218d
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.005, 0.025, 0.025]
  cp_offset_m: 0.05
  drag_coefficient: 2.2
orbit:
  altitude_km: 270.0
  inclination_deg: 51.6
  raan_deg: 0.0
  decay: true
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
  alpha0_deg: 30.0
  plane_angle_deg: 0.0
  rates:
    law: rayleigh
    frame: orbital
    sigma_deg_s: 0.05
    roll_deg_s: 0.0
simulation:
  horizon_s: 172800.0
  method: rk4
  step_s: 2.0
  output_step_s: 1.0
  locate_face_crossings: true
montecarlo:
  realisations: 200
  seed: 1
  chunk_size: null
resonance_map:
  roll_rates_deg_s: [0.1, 0.2, 0.3, 0.36, 0.38, 0.4, 0.42, 0.44, 0.46, 0.5, 0.7, 1.0, 1.2, 1.25, 1.3,
    1.4, 1.6, 1.7, 1.8, 2.0]
  alpha_star_deg: 90.0
  window_s: 600.0
  threshold_deg: 20.0
  window_orbits: 3.0
  clear_fraction: 0.0
  clear_down_to_km: 262.0
  altitude_step_km: 0.1
