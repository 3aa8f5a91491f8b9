# Design through the simulator (c): the inverse problem, the largest tip-off a design tolerates.
#
# SamSat-QB50 as it is (dx = 0.055 m, J_n = 0.012 kg m^2, d = 0.1375 m/kg), GOST 4401-81, atmosphere
# at rest, aerodynamic + gravity-gradient torques, alpha0 = 0, Rayleigh tip-off relative to the
# orbital frame. For each altitude from 330 to 450 km: the largest Rayleigh scale sigma with
# P(alpha_max < 20 deg) >= 0.95 over 5400 s (about one orbit), by gradients through the spatial
# Monte Carlo (maximise sigma), verified by plain Monte Carlo; beside it (22) inverted for the
# same d (analytic_design in summary.json).
#
# Run:  aerostab run studies/design_tolerated_tip_off.yaml        (about 2 min on a 2-core CPU)
name: design-tolerated-tip-off
kind: design_optimisation
description: >
  The largest Rayleigh tip-off scale sigma that SamSat-QB50 tolerates (P(alpha_max < 20 deg) >= 0.95, one orbit)
  at 330-450 km, spatial Monte Carlo against (22).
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
    initial.rates.sigma_deg_s: {min: 0.002, max: 1.0}
  requirement: {alpha_star_deg: 20, p_star: 0.95, horizon_s: 5400}
  objective: {maximise: initial.rates.sigma_deg_s}
  optimiser: {method: adam, realisations: 10000, seed: 1}
  verification: {realisations: 20000, seed: 2}
cases:
  - {label: "330 km", orbit: {altitude_km: 330}}
  - {label: "360 km", orbit: {altitude_km: 360}}
  - {label: "390 km", orbit: {altitude_km: 390}}
  - {label: "420 km", orbit: {altitude_km: 420}}
  - {label: "450 km", orbit: {altitude_km: 450}}
