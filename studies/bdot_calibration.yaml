# Calibration of the B-dot time scale against the paper's table (docs/models.md#magnetic-control):
# which coil dipole limit brings our damping times onto the paper's ranges at 10, 40 and 90 deg/s.
#
# As bdot_paper_table.yaml (SamSat-QB50 at 400 km, IGRF-14, random tumble axes, sensor noise, 30
# realisations per case, 50000 s), at the paper's recommended cyclogram of each rate -- (3 s, 4 s) at
# 10 deg/s, (2 s, 3 s) at 40, (1.5 s, 1 s) at 90 -- with the current limit per axis swept over
# 0.08 ... 0.2 A, i.e. dipole limits of 0.04 ... 0.1 A m^2 with the 0.5 m^2 coils (0.1 A m^2 is
# what the other studies assume). The gain stays 2e4 A m^2 s/T: from 10 deg/s up the command
# saturates, so the limit, not the gain, sets the time scale (the gain is not swept).
#
# Run:  aerostab run studies/bdot_calibration.yaml        (about 5 min on a 2-core CPU: 15 compilations)
name: bdot-calibration
kind: bdot
description: >
  B-dot damping time at 10, 40 and 90 deg/s with the paper's cyclograms for dipole limits of 0.04 ... 0.1
  A m^2 (30 random tumble axes with noise each, 50000 s): which limit puts our times in the paper's ranges.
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
  - label: "10 °/s, (3 s, 4 s)"
    initial.rates.magnitude_deg_s: 10
    control.bdot: {dt_measure_s: 3.0, dt_control_s: 4.0}
  - label: "40 °/s, (2 s, 3 s)"
    initial.rates.magnitude_deg_s: 40
    control.bdot: {dt_measure_s: 2.0, dt_control_s: 3.0}
  - label: "90 °/s, (1.5 s, 1 s)"
    initial.rates.magnitude_deg_s: 90
    control.bdot: {dt_measure_s: 1.5, dt_control_s: 1.0}
sweep:
  control.bdot.max_current_A: [0.08, 0.1, 0.12, 0.14, 0.2]
