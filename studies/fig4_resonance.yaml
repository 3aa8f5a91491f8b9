# Resonance in the simulated descent (paper Figs. 4, 5; docs/models.md#resonances).
#
# SamSat-218D on a decaying orbit from 270 km (GOST 4401-81, atmosphere at rest, aerodynamic and
# gravity-gradient torques), alpha0 = 30 deg, a roll rate about body x relative to the orbital frame
# and no transverse rate, 200000 s (about 37 orbits), RK4 steps of 2 s, output every 1 s.
# Per alpha period the motion gives omega, lambda and the detunings of (17); a jump is a change of
# the alpha envelope by more than 20 deg within three orbits. Cases: 0.4 deg/s (the paper's Fig. 4),
# which meets the critical curve (19) at 266.9 km (results/fig5-critical-rates/), and 0.2 deg/s,
# below every critical curve in this band.
#
# Run:  aerostab run studies/fig4_resonance.yaml        (about 20 s on a 2-core CPU)
name: fig4-resonance
kind: resonance
description: >
  SamSat-218D descending from 270 km, alpha0 = 30 deg, roll 0.4 and 0.2 deg/s: the alpha envelope, the
  jumps, and the detunings of (17) measured in the motion beside the critical altitudes of (19)-(21).
spacecraft:
  preset: samsat-218d
orbit:
  altitude_km: 270
  inclination_deg: 51.6
  decay: true
environment:
  atmosphere: gost4401-81
  corotation: false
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
cases:
  - label: "roll 0.4 °/s"
    initial: {rates: {law: fixed, frame: orbital, deg_s: {x: 0.4, y: 0, z: 0}}}
  - label: "roll 0.2 °/s"
    initial: {rates: {law: fixed, frame: orbital, deg_s: {x: 0.2, y: 0, z: 0}}}
