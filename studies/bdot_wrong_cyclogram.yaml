# B-dot with a wrongly chosen cyclogram spins the satellite up (docs/models.md#magnetic-control).
#
# The paper's wrong cyclogram, dt_measure = 3 s and dt_control = 5 s, at 40 and 50 deg/s over three
# orbits, beside a short one (dt_measure = 0.5 s, dt_control = 0.5 s) from the same rates. At 40 deg/s
# the satellite turns through 200 deg while the dipole is held for 5 s, so the held dipole works
# against the rotation for much of the interval and pumps energy in; the short cyclogram holds it
# for 20 deg only. Everything else as in bdot_damping_table.yaml (SamSat-QB50, 400 km, 51.6 deg,
# epoch 2026-01-01, IGRF-14, tumble about body z, gain 2e4 A m^2 s/T, 0.1 A m^2 per axis,
# dt_compute = 0.1 s, dt_delay = 0.25 s, the paper's magnetometer sampled at 20 Hz, seed 1).
#
# Run:  aerostab run studies/bdot_wrong_cyclogram.yaml        (about 45 s on a 2-core CPU)
name: bdot-wrong-cyclogram
kind: bdot
description: >
  B-dot from 40 and 50 deg/s with the wrong cyclogram (dt_measure = 3 s, dt_control = 5 s) and a short one,
  three orbits.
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
    magnitude_deg_s: 40
    direction: fixed
    axis: {x: 0, y: 0, z: 1}
control:
  mode: bdot
  bdot:
    gain: 2.0e4
    dt_compute_s: 0.1
    dt_delay_s: 0.25
    max_current_A: 0.2
    coil_area_m2: 0.5
magnetometer:
  sample_interval_s: 0.05
simulation:
  horizon_s: 16200
  output_step_s: 30
montecarlo:
  realisations: 1
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
cases:
  - label: wrong (3 s, 5 s)
    control.bdot.dt_measure_s: 3.0
    control.bdot.dt_control_s: 5.0
  - label: short (0.5 s, 0.5 s)
    control.bdot.dt_measure_s: 0.5
    control.bdot.dt_control_s: 0.5
sweep:
  initial.rates.magnitude_deg_s: [40, 50]
