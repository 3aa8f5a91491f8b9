# Monte Carlo of the B-dot damping time over random tip-off directions (docs/models.md#magnetic-control, docs/models.md#monte-carlo-conventions).
#
# |omega0| = 30 deg/s about a direction drawn uniformly on the unit sphere per realisation (stream
# tip_off), with the magnetometer noise drawn per realisation (stream sensor_noise): the damping time
# is a distribution (summary: quantiles, damped fraction; damping_time_distribution.png), not one
# number. 100 realisations, two orbits, the cyclogram that bdot_damping_table.yaml recommends at 30 deg/s
# (dt_measure = 1 s, dt_control = 2 s: 3906 s about body z there).
# Everything else as in bdot_damping_table.yaml (SamSat-QB50, 400 km, 51.6 deg, epoch 2026-01-01,
# IGRF-14, gain 2e4 A m^2 s/T, 0.1 A m^2 per axis, dt_compute = 0.1 s, dt_delay = 0.25 s, the
# paper's magnetometer sampled at 20 Hz, seed 1).
#
# Run:  aerostab run studies/bdot_monte_carlo.yaml        (about 30 s on a 2-core CPU)
# A quick look:  aerostab run studies/bdot_monte_carlo.yaml --set montecarlo.realisations=20
name: bdot-monte-carlo
kind: bdot
description: >
  Distribution of the B-dot damping time of SamSat-QB50 from 30 deg/s about a random axis, 100 realisations,
  two orbits.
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
    magnitude_deg_s: 30
    direction: random
control:
  mode: bdot
  bdot:
    gain: 2.0e4
    dt_measure_s: 1.0
    dt_compute_s: 0.1
    dt_control_s: 2.0
    dt_delay_s: 0.25
    max_current_A: 0.2
    coil_area_m2: 0.5
magnetometer:
  sample_interval_s: 0.05
simulation:
  horizon_s: 10800
  output_step_s: 60
montecarlo:
  realisations: 100
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
