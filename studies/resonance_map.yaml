# Resonance regions measured by Monte Carlo (paper (17), (19)-(21); docs/models.md#resonances).
#
# SamSat-218D on the Fig. 4 descent: a decaying orbit from 270 km (GOST 4401-81, atmosphere at rest,
# aerodynamic and gravity-gradient torques), alpha0 = 30 deg, two days (about 32 orbits, down to
# about 256 km). At each of 20 initial roll rates omega_x from 0.1 to 2 deg/s about body x
# (relative to the orbital frame), 200 tip-offs with a Rayleigh transverse rate of scale 0.05 deg/s
# in a random direction (the same 200 at every roll rate), RK4 steps of 2 s. A realisation jumps when
# its envelope (the largest alpha over 600 s windows) rises by more than 20 deg within three orbits;
# it is lost when the envelope exceeds 90 deg. A roll rate is clear when none of its tip-offs jumps
# above 262 km (the largest such rate, with all smaller ones clear too, is the avoidance bound).
#
# Run:  aerostab run studies/resonance_map.yaml        (about 2 min on a 2-core CPU)
name: resonance-map
kind: resonance_map
description: >
  SamSat-218D descending two days from 270 km: at 20 roll rates (0.1-2 deg/s), 200 random transverse
  tip-offs each; the fraction whose alpha envelope jumps by each altitude, over the critical curves (19)-(21).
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
  rates: {law: rayleigh, frame: orbital, sigma_deg_s: 0.05}
simulation:
  horizon_s: 172800
  step_s: 2.0
montecarlo:
  realisations: 200
  seed: 1
resonance_map:
  # finer where the roll rate meets a critical curve in this descent: (19) from 0.39 to 0.44 deg/s,
  # (21) from 1.17 to 1.33, (20) from 1.58 to 1.79 (results/fig5-critical-rates/)
  roll_rates_deg_s: [0.1, 0.2, 0.3, 0.36, 0.38, 0.4, 0.42, 0.44, 0.46, 0.5, 0.7, 1.0, 1.2, 1.25, 1.3, 1.4, 1.6, 1.7, 1.8, 2.0]
  alpha_star_deg: 90
  window_s: 600
  threshold_deg: 20
  window_orbits: 3
  clear_down_to_km: 262      # the largest roll rate none of whose tip-offs jumps above 262 km
