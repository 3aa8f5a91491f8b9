# Controls of the resonance in the simulated descent (paper Figs. 4, 5; docs/models.md#resonances).
#
# The setup of studies/fig4_resonance.yaml at the paper's Fig. 4 roll rate: SamSat-218D on a decaying
# orbit from 270 km (GOST 4401-81, atmosphere at rest), alpha0 = 30 deg, roll 0.4 deg/s about body x
# relative to the orbital frame and no transverse rate, 200000 s (about 37 orbits); a jump is a change
# of the alpha envelope by more than 20 deg within three orbits. Cases:
# - the box torque (1) with gravity gradient at RK4 steps of 2, 1 and 0.5 s (output at the step or
#   finer): the jump altitude must converge as h -> h/4, i.e. the jump is the motion's, not the step's;
# - the moment (2), the box's averaged over the spin angle phi (torque aerodynamic_averaged), with
#   gravity gradient, at 2 s: the spin-angle-dependent part that excites (17) removed, no jump may show.
# Measured: the jump at 264.918 km for all three steps (they differ by 5e-8 km; the envelope is sampled
# once per alpha period, 0.016 km of descent there), the tumbling after it differs; with (2) none, the
# envelope stays at 30 deg although its 3 omega = 4 lambda detuning crosses zero near 264.9 km as well.
#
# Run:  aerostab run studies/fig4_resonance_controls.yaml        (about 45 s on a 2-core CPU, 25 s with
#       JAX's compilation cache warm)
name: fig4-resonance-controls
kind: resonance
description: >
  Controls of the Fig. 4 resonance (SamSat-218D from 270 km, alpha0 = 30 deg, roll 0.4 deg/s): the jump
  altitude at RK4 steps of 2, 1 and 0.5 s, and no jump with the moment averaged over the spin angle (2).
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
  - label: "box (1), h = 2 s"
  - label: "box (1), h = 1 s"
    simulation: {step_s: 1.0, output_step_s: 1.0}
  - label: "box (1), h = 0.5 s"
    simulation: {step_s: 0.5, output_step_s: 0.5}
  - label: "averaged (2), h = 2 s"
    environment: {torques: [aerodynamic_averaged, gravity_gradient]}
