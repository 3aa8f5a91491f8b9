# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: design-worked-example
kind: design_optimisation
description: |
  The smallest static margin of SamSat-QB50 at 380 km for P(alpha_max < alpha*) >= 0.95, alpha* = 20 and 30 deg, Rayleigh tip-off sigma = 0.05 deg/s, by gradients through the spatial Monte Carlo; against bound (22).
confirm_large_run: false
spacecraft:
  preset: samsat-qb50
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.0033, 0.012, 0.012]
  cp_offset_m: 0.055
  drag_coefficient: 2.2
orbit:
  altitude_km: 380.0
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
  alpha0_deg: 0.0
  plane_angle_deg: 0.0
  rates:
    law: rayleigh
    frame: orbital
    sigma_deg_s: 0.05
    roll_deg_s: 0.0
simulation:
  horizon_s: 5400.0
  method: rk4
  step_s: 10.0
  output_step_s: 1.0
  locate_face_crossings: true
design:
  mode: optimise
  variables:
    spacecraft.cp_offset_m:
      min: 0.005
      max: 0.14
      start: null
  requirement:
    alpha_star_deg: 20.0
    p_star: 0.95
    horizon_s: 5400.0
  objective:
    minimise: spacecraft.cp_offset_m
    maximise: null
  optimiser:
    method: adam
    learning_rate: 0.05
    iterations: 40
    realisations: 10000
    seed: 1
    chunk_size: null
    temperature_start_deg: 2.0
    temperature_final_deg: 0.5
    temperature_decay: 0.7
    tolerance_probability: 0.0005
    tolerance_stationarity: 0.05
    trust_radius: 0.2
    safety_sigmas: 2.0
  verification:
    realisations: 20000
    seed: 2
    tightness_fraction: 0.05
  boundary_map:
    points: 0
    realisations: 2000
    seed: 3
cases:
- label: α* = 20°
- label: α* = 30°
  design:
    requirement:
      alpha_star_deg: 30.0
