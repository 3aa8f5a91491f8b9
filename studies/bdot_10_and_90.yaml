# B-dot damping from 10 and from 90 deg/s with the flight cyclogram (docs/models.md#magnetic-control;
# the paper's Fig. 12).
#
# SamSat-QB50 tumbling at 10 deg/s and at 90 deg/s (inertial) about a random body axis, 30 realisations
# each with sensor noise, nose-first, with the cyclogram the satellite flew: dt_measure = 1.5 s,
# dt_control = 1 s (dt_compute = 0.1 s, dt_delay = 0.25 s), the paper's choice for 70-90 deg/s and
# the worst case of its table at 90 deg/s (23000-47000 s). 50000 s: longer than that range, so both
# rates damp within the horizon. Everything else as in bdot_paper_table.yaml (400 km, 51.6 deg, epoch
# 2026-01-01, IGRF-14, gain 2e4 A m^2 s/T, 0.2 A per axis on 0.5 m^2 coils, i.e. 0.1 A m^2, the
# paper's magnetometer sampled at 20 Hz, seed 1). detumbling_rate.png: |omega|(t), median and 5-95 %.
#
# Run:  aerostab run studies/bdot_10_and_90.yaml        (about 1 min on a 2-core CPU)
name: bdot-10-and-90
kind: bdot
description: >
  B-dot detumbling of SamSat-QB50 from 10 and from 90 deg/s with the flight cyclogram (1.5 s, 1 s), 30 random
  tumble axes with sensor noise each, 50000 s.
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
  output_step_s: 50
montecarlo:
  realisations: 30
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
sweep:
  initial.rates.magnitude_deg_s: [10, 90]
