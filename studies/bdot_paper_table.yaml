# The paper's B-dot table, re-run: its five recommended cyclograms at 10 ... 90 deg/s, 30 realisations
# per cell (random tumble axes, sensor noise), 50000 s (docs/models.md#magnetic-control; the paper's
# table of recommended (dt_measure, dt_control) per rate and their damping-time ranges).
#
# SamSat-QB50 at 400 km as in bdot_damping_table.yaml (IGRF-14, GOST 4401-81 co-rotating, aerodynamic
# and gravity-gradient torques, coils of 0.5 m^2 effective area), tumbling at |omega0| about a random
# body axis (inertial), nose-first. Assumed, as the paper does not state them: dipole limit 0.1 A m^2
# per axis (0.2 A), gain 2e4 A m^2 s/T, compute interval 0.1 s, delay 0.25 s (the paper's minimum),
# magnetometer sampled at 20 Hz, damping threshold 2 deg/s. The horizon, 50000 s, is longer than the
# paper's longest time (47000 s at 90 deg/s). damping_table.md puts the paper's range beside our median
# and 5-95 % range, row by row.
#
# Run:  aerostab run studies/bdot_paper_table.yaml        (about 7 min on a 2-core CPU: 5 compilations)
name: bdot-paper-table
kind: bdot
description: >
  The paper's recommended B-dot cyclograms at 10 ... 90 deg/s, SamSat-QB50 at 400 km, IGRF, 30 random
  tumble axes with sensor noise per cell, 50000 s: damping-time medians and 5-95 % ranges beside the paper's.
spacecraft:
  preset: samsat-qb50
orbit:
  altitude_km: 400
  inclination_deg: 51.6
  raan_deg: 0
  epoch: 2026-01-01
environment:
  atmosphere: gost4401-81
  magnetic_field: igrf
  torques: [aerodynamic, gravity_gradient]
initial:
  alpha0_deg: 0
  rates:
    law: tumbling
    frame: inertial
    magnitude_deg_s: 10
    direction: random
control:
  mode: bdot
  bdot:
    gain: 2.0e4
    dt_measure_s: 1.5
    dt_compute_s: 0.1
    dt_control_s: 1.0
    dt_delay_s: 0.25
    max_current_A: 0.2
    coil_area_m2: 0.5
magnetometer:
  noise_std_nT: 1500
  resolution_nT: 150
  range_uT: 4800
  sample_interval_s: 0.05
simulation:
  horizon_s: 50000
  output_step_s: 1000            # 45 time series: keeps detumbling.csv small
montecarlo:
  realisations: 30
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
cases:
  - label: "(1.5 s, 1 s)"
    control.bdot: {dt_measure_s: 1.5, dt_control_s: 1.0}
  - label: "(2 s, 1.5 s)"
    control.bdot: {dt_measure_s: 2.0, dt_control_s: 1.5}
  - label: "(2 s, 2 s)"
    control.bdot: {dt_measure_s: 2.0, dt_control_s: 2.0}
  - label: "(2 s, 3 s)"
    control.bdot: {dt_measure_s: 2.0, dt_control_s: 3.0}
  - label: "(3 s, 4 s)"
    control.bdot: {dt_measure_s: 3.0, dt_control_s: 4.0}
sweep:
  initial.rates.magnitude_deg_s: [10, 20, 30, 40, 50, 60, 70, 80, 90]
