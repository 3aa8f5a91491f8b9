# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: bdot-synthesis
kind: bdot_synthesis
description: |
  The B-dot cyclogram (dt_measure, dt_control) found by optimisation with forward-mode gradients through the closed loop at 10, 40 and 90 deg/s, verified by 30-realisation Monte Carlo beside the paper's and the grid's best.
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
    gain: 20000.0
    dt_measure_s: 1.75
    dt_compute_s: 0.1
    dt_control_s: 2.75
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
  volume_m3: 9.499999999999999e-08
  relative_permeability: 1.0
  saturate: true
  demagnetising_factor: null
  coercive_force_A_m: null
  remanence_T: null
  saturation_T: null
simulation:
  horizon_s: 50000.0
  max_step_s: 0.05
  output_step_s: 1000.0
montecarlo:
  realisations: 30
  seed: 2
  chunk_size: null
detumbling:
  rate_threshold_deg_s: 2.0
  spin_up_margin_deg_s: 0.0
bdot_synthesis:
  variables: [dt_measure_s, dt_control_s]
  bounds:
    dt_measure_s: [0.5, 3.0]
    dt_control_s: [0.5, 5.0]
    gain: [2000.0, 200000.0]
  bands: 6
  realisations: 32
  window_s: 300.0
  seed: 0
  noise: true
  control_step_s: 0.25
  screening: 3
  optimiser:
    method: adam
    learning_rate: 0.1
    learning_rate_decay: 0.9
    iterations: 15
    tolerance_gradient: 0.001
  grid_best:
    dt_measure_s: 2.0
    dt_control_s: 3.0
    damping_time_s: 1782.0
    damping_q05_s: 797.0
    damping_q95_s: 2573.0
    cells: 17
    realisations: 30
    horizon_s: 50000.0
    source: results/bdot-damping-table
cases:
- label: 10 deg/s
- label: 40 deg/s
  initial:
    rates:
      magnitude_deg_s: 40.0
  bdot_synthesis:
    grid_best:
      dt_control_s: 2.0
      damping_time_s: 5598.0
      damping_q05_s: 3193.0
      damping_q95_s: 7391.0
- label: 90 deg/s
  initial:
    rates:
      magnitude_deg_s: 90.0
  bdot_synthesis:
    grid_best:
      dt_measure_s: 1.0
      dt_control_s: 1.0
      damping_time_s: 15266.0
      damping_q05_s: 7487.0
      damping_q95_s: 18074.0
