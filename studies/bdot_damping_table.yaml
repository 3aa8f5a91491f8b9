# B-dot detumbling: damping time against the initial rate for a grid of cyclograms (docs/models.md#magnetic-control;
# the paper's Figs. 10, 12 and its table of recommended (dt_measure, dt_control) per rate).
#
# SamSat-QB50 (3U preset, J = 0.0033, 0.012, 0.012 kg m^2) tumbling about body z (a transverse axis,
# the flat spin of a long body) at 10 ... 90 deg/s, inertial, starting nose-first (alpha0 = 0). Circular
# orbit of 400 km at 51.6 deg (ISS deployment), node 0, epoch 2026-01-01 00:00 UTC, IGRF-14 to degree
# 13, GOST 4401-81 atmosphere co-rotating with the Earth, aerodynamic and gravity-gradient torques.
# Three orthogonal coils of effective area 0.5 m^2 (the paper's PCB coils), current limit 0.2 A per
# axis (0.1 A m^2: assumed, mid-range of CubeSat magnetorquers), gain k = 2e4 A m^2 s/T (assumed: the
# command saturates from about 10 deg/s), compute interval 0.1 s and delay 0.25 s (the paper's
# minimum; assumed). Magnetometer of the paper: +-4800 uT, 150 nT resolution, 1500 nT noise per axis,
# sampled at 20 Hz here (assumed; the default 100 Hz costs five times the run time) -- one noise draw
# per case (seed 1).
# The grid: dt_measure in {0.5, 1, 3} s x dt_control in {0.5, 1, 2, 5} s, at 10, 20, ..., 90 deg/s
# (108 cases, four orbits each: from 90 deg/s damping takes about 3.8 orbits). damping_time_s: |omega|
# below 2 deg/s to the end of the horizon (null if not within it); the recommended cyclogram per rate is the fastest case that never spins up
# (damping_table.md, summary.json "recommended").
#
# Run:  aerostab run studies/bdot_damping_table.yaml        (about 4 min on a 2-core CPU: 12 compilations)
# A quick look:  aerostab run studies/bdot_damping_table.yaml --set sweep.initial.rates.magnitude_deg_s=[10,90]
name: bdot-damping-table
kind: bdot
description: >
  Damping time of B-dot detumbling, SamSat-QB50 at 400 km, IGRF, 10 ... 90 deg/s about body z,
  dt_measure x dt_control grid, four orbits per case.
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
    direction: fixed
    axis: {x: 0, y: 0, z: 1}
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
  horizon_s: 21600
  output_step_s: 300             # 108 time series: keeps detumbling.csv about 1 MB
montecarlo:
  realisations: 1
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
sweep:
  initial.rates.magnitude_deg_s: [10, 20, 30, 40, 50, 60, 70, 80, 90]
  control.bdot.dt_measure_s: [0.5, 1.0, 3.0]
  control.bdot.dt_control_s: [0.5, 1.0, 2.0, 5.0]
