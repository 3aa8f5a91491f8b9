# B-dot detumbling: damping time for a grid of cyclograms at 10, 40 and 90 deg/s, with the paper's five
# recommended cyclograms on it (docs/models.md#magnetic-control; the paper's Figs. 10, 12 and its table
# of recommended (dt_measure, dt_control) per rate).
#
# SamSat-QB50 (3U preset, J = 0.0033, 0.012, 0.012 kg m^2) tumbling about a random body axis at 10, 40
# and 90 deg/s, inertial, starting nose-first (alpha0 = 0). Circular orbit of 400 km at 51.6 deg (ISS
# deployment), node 0, epoch 2026-01-01 00:00 UTC, IGRF-14 to degree 13, GOST 4401-81 atmosphere
# co-rotating with the Earth, aerodynamic and gravity-gradient torques. Three orthogonal coils of
# effective area 0.5 m^2 (the paper's PCB coils), current limit 0.2 A per axis (0.1 A m^2: assumed,
# mid-range of CubeSat magnetorquers; bdot_calibration.yaml measures which limit matches the paper),
# gain k = 2e4 A m^2 s/T (assumed: the command saturates from about 10 deg/s), compute interval 0.1 s
# and delay 0.25 s (the paper's minimum; assumed). Magnetometer of the paper: +-4800 uT, 150 nT
# resolution, 1500 nT noise per axis, sampled at 20 Hz here (assumed; the default 100 Hz costs five
# times the run time).
# The grid: dt_measure in {0.5, 1, 3} s x dt_control in {0.5, 1, 2, 5} s, and the paper's (1.5, 1),
# (2, 1.5), (2, 2), (2, 3), (3, 4): 17 cyclograms x 3 rates, 30 realisations per cell (random tumble
# axes, sensor noise; median and 5-95 % in damping_table.md), 50000 s (longer than the paper's 47000 s).
# damping_time_s: |omega| below 2 deg/s to the end of the horizon (null if not within it); the
# recommended cyclogram per rate is the fastest cell that never spins up (damping_table.md,
# summary.json "recommended"), with the paper's beside it ("paper_comparison").
#
# Run:  aerostab run studies/bdot_damping_table.yaml        (about 10 min on a 2-core CPU: 17 compilations)
# A quick look:  aerostab run studies/bdot_damping_table.yaml --set montecarlo.realisations=4
name: bdot-damping-table
kind: bdot
description: >
  Damping time of B-dot detumbling, SamSat-QB50 at 400 km, IGRF, 10, 40 and 90 deg/s about random axes,
  17 cyclograms (a dt_measure x dt_control grid and the paper's five), 30 realisations per cell, 50000 s.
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
    dt_measure_s: 1.0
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
  output_step_s: 1000            # 51 time series: keeps detumbling.csv small
montecarlo:
  realisations: 30
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
cases:
  - {label: "(0.5 s, 0.5 s)", control.bdot: {dt_measure_s: 0.5, dt_control_s: 0.5}}
  - {label: "(0.5 s, 1 s)", control.bdot: {dt_measure_s: 0.5, dt_control_s: 1.0}}
  - {label: "(0.5 s, 2 s)", control.bdot: {dt_measure_s: 0.5, dt_control_s: 2.0}}
  - {label: "(0.5 s, 5 s)", control.bdot: {dt_measure_s: 0.5, dt_control_s: 5.0}}
  - {label: "(1 s, 0.5 s)", control.bdot: {dt_measure_s: 1.0, dt_control_s: 0.5}}
  - {label: "(1 s, 1 s)", control.bdot: {dt_measure_s: 1.0, dt_control_s: 1.0}}
  - {label: "(1 s, 2 s)", control.bdot: {dt_measure_s: 1.0, dt_control_s: 2.0}}
  - {label: "(1 s, 5 s)", control.bdot: {dt_measure_s: 1.0, dt_control_s: 5.0}}
  - {label: "(3 s, 0.5 s)", control.bdot: {dt_measure_s: 3.0, dt_control_s: 0.5}}
  - {label: "(3 s, 1 s)", control.bdot: {dt_measure_s: 3.0, dt_control_s: 1.0}}
  - {label: "(3 s, 2 s)", control.bdot: {dt_measure_s: 3.0, dt_control_s: 2.0}}
  - {label: "(3 s, 5 s)", control.bdot: {dt_measure_s: 3.0, dt_control_s: 5.0}}
  - {label: "(1.5 s, 1 s)", control.bdot: {dt_measure_s: 1.5, dt_control_s: 1.0}}   # the paper's
  - {label: "(2 s, 1.5 s)", control.bdot: {dt_measure_s: 2.0, dt_control_s: 1.5}}   # the paper's
  - {label: "(2 s, 2 s)", control.bdot: {dt_measure_s: 2.0, dt_control_s: 2.0}}   # the paper's
  - {label: "(2 s, 3 s)", control.bdot: {dt_measure_s: 2.0, dt_control_s: 3.0}}   # the paper's
  - {label: "(3 s, 4 s)", control.bdot: {dt_measure_s: 3.0, dt_control_s: 4.0}}   # the paper's
sweep:
  initial.rates.magnitude_deg_s: [10, 40, 90]
