# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: hysteresis-rods
kind: hysteresis
description: |
  Hysteresis rods on SamSat-QB50 at 400 km: rods alone from 0.5 deg/s (12 orbits), B-dot from 30 deg/s with and without rods, cyclogram (3 s, 4 s) (four orbits).
confirm_large_run: false
spacecraft:
  preset: samsat-qb50
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.0033, 0.012, 0.012]
  cp_offset_m: 0.055
  drag_coefficient: 2.2
orbit:
  altitude_km: 400.0
  inclination_deg: 51.6
  raan_deg: 0.0
  decay: false
  mu_m3_s2: 398600441800000.0
  earth_radius_km: 6371.0
  epoch: '2026-01-01'
environment:
  atmosphere: gost4401-81
  corotation: true
  torques: [aerodynamic, gravity_gradient, hysteresis_rods]
  magnetic_field: igrf
  residual_dipole_A_m2:
    x: 0.0
    y: 0.0
    z: 0.0
initial:
  alpha0_deg: 30.0
  plane_angle_deg: 0.0
  rates:
    law: tumbling
    frame: orbital
    magnitude_deg_s: 0.5
    direction: fixed
    axis:
      x: 0.0
      y: 1.0
      z: 1.0
control:
  mode: none
  bdot:
    gain: 20000.0
    dt_measure_s: 3.0
    dt_compute_s: 0.1
    dt_control_s: 4.0
    dt_delay_s: 0.25
    max_current_A: 0.2
    coil_area_m2: 0.5
    saturation: clip
magnetometer:
  noise_std_nT: 1500.0
  resolution_nT: 150.0
  range_uT: 4800.0
  sample_interval_s: 0.05
  bias_nT:
    x: 0.0
    y: 0.0
    z: 0.0
  coil_coupling_T_per_A_m2: 0.0016
  coil_decay_time_s: 0.035
rods:
  loop_model: parallelogram
  material: hymu80_apparent
  axes: [y, z]
  per_axis: 1
  volume_m3: 9.5e-08
  relative_permeability: 1.0
  saturate: true
  demagnetising_factor: null
  coercive_force_A_m: null
  remanence_T: null
  saturation_T: null
simulation:
  horizon_s: 64800.0
  max_step_s: 0.5
  output_step_s: 30.0
montecarlo:
  realisations: 1
  seed: 1
  chunk_size: null
detumbling:
  rate_threshold_deg_s: 2.0
  spin_up_margin_deg_s: 0.5
  settling_window_s: 5400.0
cases:
- label: rods alone from 0.5 °/s
- label: B-dot with rods from 30 °/s
  initial:
    alpha0_deg: 0.0
    rates:
      frame: inertial
      magnitude_deg_s: 30.0
      axis:
        y: 0.0
  control:
    mode: bdot
  simulation:
    horizon_s: 21600.0
    max_step_s: 0.05
- label: B-dot without rods from 30 °/s
  environment:
    torques: [aerodynamic, gravity_gradient]
  initial:
    alpha0_deg: 0.0
    rates:
      frame: inertial
      magnitude_deg_s: 30.0
      axis:
        y: 0.0
  control:
    mode: bdot
  simulation:
    horizon_s: 21600.0
    max_step_s: 0.05
