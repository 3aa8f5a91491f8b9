# Avoiding the Fig. 4 resonance (the paper's recommendation; docs/models.md#resonances).
#
# The Fig. 4 descent (SamSat-218D from 270 km, GOST 4401-81 at rest, alpha0 = 30 deg, roll 0.4 deg/s
# about body x relative to the orbital frame, RK4 steps of 2 s, 200000 s), once as in
# studies/fig4_resonance.yaml and once with stabilisation switched on from separation: two thin
# HyMu-80 hysteresis rods along body y and z (1 mm x 1 mm x 95 mm each, the apparent loop of
# aerostab.torques.hysteresis.ROD_LOOPS["hymu80_apparent"], as in studies/hysteresis_rods.yaml) in the
# IGRF-14 field (epoch 2026-01-01, node 0). The rods damp the transverse swing and the roll, which
# moves omega and lambda off the resonance 3 omega = 4 lambda of (19). The other avoidance, a smaller
# separation roll rate, is measured over a grid of roll rates in studies/resonance_map.yaml.
#
# Run:  aerostab run studies/fig4_resonance_avoidance.yaml        (about 1 min on a 2-core CPU)
name: fig4-resonance-avoidance
kind: resonance
description: >
  The Fig. 4 descent at 0.4 deg/s without and with hysteresis rods switched on from separation: the jump of
  the alpha envelope, and whether the rods suppress it.
spacecraft:
  preset: samsat-218d
orbit:
  altitude_km: 270
  inclination_deg: 51.6
  raan_deg: 0
  epoch: 2026-01-01
  decay: true
environment:
  atmosphere: gost4401-81
  corotation: false
  magnetic_field: igrf
  torques: [aerodynamic, gravity_gradient]
initial:
  alpha0_deg: 30
  rates: {law: fixed, frame: orbital, deg_s: {x: 0.4, y: 0, z: 0}}
simulation:
  horizon_s: 200000
  step_s: 2.0
  output_step_s: 1.0
resonance:
  threshold_deg: 20
  window_orbits: 3
rods:
  loop_model: parallelogram
  material: hymu80_apparent
  axes: [y, z]
  per_axis: 1
  volume_m3: 9.5e-8
  relative_permeability: 1.0
  saturate: true
cases:
  - label: "no rods, roll 0.4 °/s"
  - label: "rods from separation, roll 0.4 °/s"
    environment.torques: [aerodynamic, gravity_gradient, hysteresis_rods]
