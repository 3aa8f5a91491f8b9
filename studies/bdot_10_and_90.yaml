# B-dot damping from 10 and from 90 deg/s (docs/models.md#magnetic-control; the paper's Figs. 10 and 12).
#
# SamSat-QB50 tumbling about body z at 10 deg/s and at 90 deg/s (inertial), a short cyclogram that
# works at both rates (dt_measure = 0.5 s, dt_compute = 0.1 s, dt_control = 0.5 s, dt_delay = 0.25 s),
# four orbits (90 deg/s takes several: the 0.1 A m^2 dipole limit bounds the torque to ~3e-6 N m).
# Everything else as in bdot_damping_table.yaml (400 km, 51.6 deg, epoch 2026-01-01, IGRF-14, gain
# 2e4 A m^2 s/T, 0.2 A per axis on 0.5 m^2 coils, the paper's magnetometer sampled at 20 Hz, seed 1).
#
# Run:  aerostab run studies/bdot_10_and_90.yaml        (about 30 s on a 2-core CPU)
name: bdot-10-and-90
kind: bdot
description: >
  B-dot detumbling of SamSat-QB50 from 10 and from 90 deg/s, short cyclogram (0.5 s, 0.5 s), four orbits.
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
    dt_measure_s: 0.5
    dt_compute_s: 0.1
    dt_control_s: 0.5
    dt_delay_s: 0.25
    max_current_A: 0.2
    coil_area_m2: 0.5
magnetometer:
  sample_interval_s: 0.05
simulation:
  horizon_s: 21600
  output_step_s: 30
montecarlo:
  realisations: 1
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
sweep:
  initial.rates.magnitude_deg_s: [10, 90]
