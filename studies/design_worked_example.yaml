# Design through the simulator (a): the paper's worked example (eq. (22), Figs. 6, 7), by spatial Monte Carlo.
#
# SamSat-QB50 (l = 0.3 m, b = 0.1 m, J_n = 0.012 kg m^2) at 380 km (GOST 4401-81, circular orbit,
# atmosphere at rest as in the paper's analysis), aerodynamic + gravity-gradient torques,
# alpha0 = 0, tip-off rates relative to the orbital frame with a Rayleigh magnitude (sigma =
# 0.05 deg/s) in a uniformly random transverse direction. Requirement: alpha_max < alpha* over
# 5400 s (about one orbit) with p* = 0.95, for alpha* = 20 and 30 deg. The variable is the static
# margin dx, so the design parameter is d = dx l b / J_n (J_n fixed). Bound (22) gives
# d = 0.114 m/kg at alpha* = 20 deg and 0.051 m/kg at 30 deg (results/fig6-7-design-nomograms/).
#
# The optimiser works on 10000 realisations (seed 1) with gradients; each optimum is verified by
# plain Monte Carlo on 20000 other realisations (seed 2), beside the design moved 5 % toward less
# margin and the design of (22), both verified the same way (summary.json, design_verification.csv).
#
# Run:  aerostab run studies/design_worked_example.yaml        (about 1 min on a 2-core CPU)
name: design-worked-example
kind: design_optimisation
description: >
  The smallest static margin of SamSat-QB50 at 380 km for P(alpha_max < alpha*) >= 0.95, alpha* = 20 and
  30 deg, Rayleigh tip-off sigma = 0.05 deg/s, by gradients through the spatial Monte Carlo; against bound (22).
spacecraft:
  preset: samsat-qb50
orbit:
  altitude_km: 380
  inclination_deg: 51.6
environment:
  atmosphere: gost4401-81
  corotation: false
  torques: [aerodynamic, gravity_gradient]
initial:
  alpha0_deg: 0
  rates: {law: rayleigh, frame: orbital, sigma_deg_s: 0.05}
simulation:
  method: rk4
  step_s: 10
design:
  variables:
    spacecraft.cp_offset_m: {min: 0.005, max: 0.14}
  requirement: {alpha_star_deg: 20, p_star: 0.95, horizon_s: 5400}
  objective: {minimise: spacecraft.cp_offset_m}
  optimiser: {method: adam, realisations: 10000, seed: 1}
  verification: {realisations: 20000, seed: 2}
cases:
  - label: "α* = 20°"
    design: {requirement: {alpha_star_deg: 20}}
  - label: "α* = 30°"
    design: {requirement: {alpha_star_deg: 30}}
