# Calibration of the B-dot gain against the paper's table (docs/models.md#magnetic-control): does the
# gain move our damping times at 10 and 40 deg/s, once the dipole limit is on the paper's scale?
#
# As bdot_calibration.yaml (SamSat-QB50 at 400 km, IGRF-14, random tumble axes, sensor noise, 30
# realisations per case), at the paper's recommended cyclogram of each rate -- (3 s, 4 s) at 10 deg/s,
# (2 s, 3 s) at 40 -- with the dipole limit that bdot_calibration.yaml finds on the paper's ranges,
# 0.05 A m^2 (0.1 A per axis on the 0.5 m^2 coils), and the gain k swept over 5e3 ... 8e4 A m^2 s/T
# (2e4 is what the other studies assume). The command -k dB/dt saturates while |dB/dt| > m_max/k, i.e.
# above a few deg/s at k = 2e4: the gain sets the unsaturated tail down to the 2 deg/s threshold, whose
# time constant is about J/(k B^2) (670 s at k = 2e4, J = 0.012 kg m^2, B = 30 uT). 90 deg/s is left out:
# there the saturated phase is all but the whole damping time. 25000 s: twice the paper's longest
# time at 40 deg/s (13500 s).
#
# Run:  aerostab run studies/bdot_gain_calibration.yaml        (about 4 min on a 2-core CPU: 10 compilations)
name: bdot-gain-calibration
kind: bdot
description: >
  B-dot damping time at 10 and 40 deg/s with the paper's cyclograms and a 0.05 A m^2 dipole limit for gains of
  5e3 ... 8e4 A m^2 s/T (30 random tumble axes with noise each, 25000 s): how much the gain moves the times.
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
    max_current_A: 0.1
    coil_area_m2: 0.5
magnetometer:
  noise_std_nT: 1500
  resolution_nT: 150
  range_uT: 4800
  sample_interval_s: 0.05
simulation:
  horizon_s: 25000
  output_step_s: 500             # 10 time series: keeps detumbling.csv small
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
sweep:
  control.bdot.gain: [5.0e3, 1.0e4, 2.0e4, 4.0e4, 8.0e4]
