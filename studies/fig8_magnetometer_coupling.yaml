# The magnetometer's readings while the coils switch, and the error of the B-dot measurement against the
# delay dt_delay between switch-off and the next measurement: why the paper needs dt_delay >= 0.25 s
# (the paper's Fig. 8; docs/magnetometer-coupling.md, docs/models.md#magnetic-control).
#
# SamSat-QB50 at 400 km (51.6 deg, epoch 2026-01-01, IGRF-14, GOST 4401-81 co-rotating, aerodynamic and
# gravity-gradient torques) tumbling at 30 deg/s about body z (inertial), the flight cyclogram (1.5 s, 1 s)
# with dt_compute = 0.1 s and dt_delay = 0.25 s, gain 2e4 A m^2 s/T, 0.2 A per axis on 0.5 m^2 coils
# (saturated at 0.1 A m^2 per axis at this rate), the paper's magnetometer (noise 1500 nT, 150 nT LSB,
# +-4800 uT) read at 100 Hz through three control cycles.
# Assumed (the paper gives neither): the coils' field at the sensor is kappa*m with kappa = 1.6e-3 T/(A m^2)
# (a dipole 5 cm from the sensor) while on, and decays as exp(-t_off/tau_d), tau_d = 0.035 s, after
# switch-off. tau_d was chosen so that the saturated dipole's residual falls below one LSB at
# tau_d ln(kappa m/q) = 0.244 s: the LSB criterion reproduces the paper's 0.25 s by construction; what the
# study adds is the bias that shorter delays leave in B-dot, against the derivative's noise, and the
# angle error of the commanded dipole.
# The error against the delay repeats the last cycle's measurement with the previous dipole's residual
# dt_delay older (0 ... 0.5 s), over 4000 noise draws common to every delay.
#
# Run:  aerostab run studies/fig8_magnetometer_coupling.yaml        (20 s to 1 min on a 2-core CPU, with its load)
name: fig8-magnetometer-coupling
kind: magnetometer_coupling
description: >
  Magnetometer readings of SamSat-QB50 tumbling at 30 deg/s through three B-dot cycles (1.5 s, 1 s) with the
  coils' field while on and its decay after switch-off; the B-dot measurement error and the dipole angle
  error against the delay dt_delay = 0 ... 0.5 s.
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
    direction: fixed
    axis: {x: 0, y: 0, z: 1}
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
  sample_interval_s: 0.01
  coil_coupling_T_per_A_m2: 1.6e-3
  coil_decay_time_s: 0.035
coupling:
  cycles: 3
  delays_s: {min: 0.0, max: 0.5, step: 0.025}
montecarlo:
  realisations: 4000
  seed: 1
