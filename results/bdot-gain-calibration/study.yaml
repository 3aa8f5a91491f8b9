# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: bdot-gain-calibration
kind: bdot
description: |
  B-dot damping time at 10 and 40 deg/s with the paper's cyclograms and a 0.05 A m^2 dipole limit for gains of 5e3 ... 8e4 A m^2 s/T (30 random tumble axes with noise each, 25000 s): how much the gain moves the times.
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
  torques: [aerodynamic, gravity_gradient]
  magnetic_field: igrf
  residual_dipole_A_m2:
    x: 0.0
    y: 0.0
    z: 0.0
initial:
  alpha0_deg: 0.0
  plane_angle_deg: 0.0
  rates:
    law: tumbling
    frame: inertial
    magnitude_deg_s: 10.0
    direction: random
    axis:
      x: 0.0
      y: 0.0
      z: 1.0
control:
  mode: bdot
  bdot:
    gain: 5000.0
    dt_measure_s: 3.0
    dt_compute_s: 0.1
    dt_control_s: 4.0
    dt_delay_s: 0.25
    max_current_A: 0.1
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
  volume_m3: 9.499999999999999e-08
  relative_permeability: 1.0
  saturate: true
  demagnetising_factor: null
  coercive_force_A_m: null
  remanence_T: null
  saturation_T: null
simulation:
  horizon_s: 25000.0
  max_step_s: 0.05
  output_step_s: 500.0
montecarlo:
  realisations: 30
  seed: 1
  chunk_size: null
detumbling:
  rate_threshold_deg_s: 2.0
  spin_up_margin_deg_s: 0.0
cases:
- label: 10 °/s, (3 s, 4 s), B-dot gain = 5000
- label: 10 °/s, (3 s, 4 s), B-dot gain = 10000
  control:
    bdot:
      gain: 10000.0
- label: 10 °/s, (3 s, 4 s), B-dot gain = 20000
  control:
    bdot:
      gain: 20000.0
- label: 10 °/s, (3 s, 4 s), B-dot gain = 40000
  control:
    bdot:
      gain: 40000.0
- label: 10 °/s, (3 s, 4 s), B-dot gain = 80000
  control:
    bdot:
      gain: 80000.0
- label: 40 °/s, (2 s, 3 s), B-dot gain = 5000
  initial:
    rates:
      magnitude_deg_s: 40.0
  control:
    bdot:
      dt_measure_s: 2.0
      dt_control_s: 3.0
- label: 40 °/s, (2 s, 3 s), B-dot gain = 10000
  initial:
    rates:
      magnitude_deg_s: 40.0
  control:
    bdot:
      gain: 10000.0
      dt_measure_s: 2.0
      dt_control_s: 3.0
- label: 40 °/s, (2 s, 3 s), B-dot gain = 20000
  initial:
    rates:
      magnitude_deg_s: 40.0
  control:
    bdot:
      gain: 20000.0
      dt_measure_s: 2.0
      dt_control_s: 3.0
- label: 40 °/s, (2 s, 3 s), B-dot gain = 40000
  initial:
    rates:
      magnitude_deg_s: 40.0
  control:
    bdot:
      gain: 40000.0
      dt_measure_s: 2.0
      dt_control_s: 3.0
- label: 40 °/s, (2 s, 3 s), B-dot gain = 80000
  initial:
    rates:
      magnitude_deg_s: 40.0
  control:
    bdot:
      gain: 80000.0
      dt_measure_s: 2.0
      dt_control_s: 3.0
