# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: fig3-horizon-growth
kind: alpha_max_cdf
description: |
  Growth of alpha_max with the horizon: the Fig. 3 case (3 sigma_x = 0.5 deg/s) over 0.25 to 3 orbits.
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
    law: normal
    frame: orbital
    three_sigma_deg_s:
      x: 0.5
      y: 2.5
      z: 2.5
simulation:
  horizon_s: 1350.0
  method: rk4
  step_s: 2.0
  output_step_s: 1.0
  locate_face_crossings: true
montecarlo:
  realisations: 2000
  seed: 1
  chunk_size: null
analytic:
  law: rayleigh
  alpha_star_deg: 30.0
  tumbling_threshold_deg: 175.0
cases:
- label: horizon = 1350 s
- label: horizon = 2700 s
  simulation:
    horizon_s: 2700.0
- label: horizon = 5400 s
  simulation:
    horizon_s: 5400.0
- label: horizon = 10800 s
  simulation:
    horizon_s: 10800.0
- label: horizon = 16200 s
  simulation:
    horizon_s: 16200.0
