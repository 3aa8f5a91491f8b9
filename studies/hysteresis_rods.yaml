# Hysteresis rods (docs/models.md#magnetic-control; the paper's Figs. 13, 14).
#
# 1. rods alone (no coils) from 0.5 deg/s (Fig. 13): the angular rate and the angle of attack over 12
#    orbits; over the last orbit the trim angle (median alpha: the steady offset the paper reads as
#    "about 8 deg"), the settling angle (largest alpha) and the residual rate (mean |omega|);
# 2. B-dot from 30 deg/s with the rods and 3. without them (Fig. 14), over four orbits, with the
#    paper's cyclogram for 30 deg/s (dt_measure = 3 s, dt_control = 4 s), which damps within them.
# Rods: two thin HyMu-80 rods, one along body y and one along body z, 1 mm x 1 mm x 95 mm each, the
# paper's parallelogram loop with tanh saturation, apparent loop of such a rod (H_c = 12 A/m,
# B_r = 0.004 T, B_s = 0.025 T; aerostab.torques.hysteresis.ROD_LOOPS["hymu80_apparent"], sources
# there), mu = 1 (assumed: the consistent reading of the paper's formula).
# Spacecraft and environment as in bdot_damping_table.yaml: SamSat-QB50, 400 km, 51.6 deg, node 0,
# epoch 2026-01-01, IGRF-14, GOST 4401-81 co-rotating, aerodynamic and gravity-gradient torques; the
# rods-alone case starts at alpha0 = 30 deg with 0.5 deg/s about (0, 1, 1)/sqrt(2) relative to the
# orbital frame (assumed), the B-dot cases nose-first at 30 deg/s about body z (inertial), cyclogram
# (3 s, 0.1 s, 4 s, 0.25 s), gain 2e4 A m^2 s/T, 0.1 A m^2 per axis, magnetometer sampled at 20 Hz.
#
# Run:  aerostab run studies/hysteresis_rods.yaml        (about 1 min on a 2-core CPU)
name: hysteresis-rods
kind: hysteresis
description: >
  Hysteresis rods on SamSat-QB50 at 400 km: rods alone from 0.5 deg/s (12 orbits), B-dot from 30 deg/s
  with and without rods, cyclogram (3 s, 4 s) (four orbits).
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
  torques: [aerodynamic, gravity_gradient, hysteresis_rods]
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
    dt_measure_s: 3.0
    dt_compute_s: 0.1
    dt_control_s: 4.0
    dt_delay_s: 0.25
    max_current_A: 0.2
    coil_area_m2: 0.5
magnetometer:
  sample_interval_s: 0.05
rods:
  loop_model: parallelogram
  material: hymu80_apparent
  axes: [y, z]
  per_axis: 1
  volume_m3: 9.5e-8
  relative_permeability: 1.0
  saturate: true
simulation:
  horizon_s: 21600
  output_step_s: 30
montecarlo:
  realisations: 1
  seed: 1
detumbling:
  rate_threshold_deg_s: 2.0
  settling_window_s: 5400
  spin_up_margin_deg_s: 0.5        # the rods-alone case starts at 0.5 deg/s, where the aerodynamic swing alone changes it
cases:
  - label: rods alone from 0.5 °/s
    control.mode: none
    initial:
      alpha0_deg: 30
      rates: {law: tumbling, frame: orbital, magnitude_deg_s: 0.5, direction: fixed, axis: {x: 0, y: 1, z: 1}}
    simulation: {horizon_s: 64800, output_step_s: 30, max_step_s: 0.5}
  - label: B-dot with rods from 30 °/s
  - label: B-dot without rods from 30 °/s
    environment.torques: [aerodynamic, gravity_gradient]
