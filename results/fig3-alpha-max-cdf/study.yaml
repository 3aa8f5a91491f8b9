# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: fig3-alpha-max-cdf
kind: alpha_max_cdf
description: |
  alpha_max CDF of SamSat-QB50 at 330 km, alpha0 = 15 deg, normal tip-off 3 sigma_y = 3 sigma_z = 2.5 deg/s, 3 sigma_x = 0.5, 1.5, 2.5 deg/s, against law (11).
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
  horizon_s: 5400.0
  method: rk4
  step_s: 2.0
  output_step_s: 1.0
  locate_face_crossings: true
montecarlo:
  realisations: 10000
  seed: 1
  chunk_size: null
analytic:
  law: rayleigh
  alpha_star_deg: 30.0
  tumbling_threshold_deg: 175.0
cases:
- label: 3σ_ωx = 0.5 °/s
- label: 3σ_ωx = 1.5 °/s
  initial:
    rates:
      three_sigma_deg_s:
        x: 1.5
- label: 3σ_ωx = 2.5 °/s
  initial:
    rates:
      three_sigma_deg_s:
        x: 2.5
