# Design through the simulator (d): sensitivities of the requirement at the SamSat-QB50 design.
#
# SamSat-QB50 as it is (dx = 0.055 m, J_n = 0.012 kg m^2) at 380.5 km (between two nodes of the
# 1 km GOST 4401-81 table, where the density's slope is defined), atmosphere at rest, aerodynamic +
# gravity-gradient torques, alpha0 = 0, Rayleigh tip-off sigma = 0.05 deg/s. Requirement
# P(alpha_max < 20 deg) over 5400 s. dP/d(dx, J_n, H, sigma) from the forward-mode gradients of the
# smoothed indicator (tau = 0.5 deg) on 20000 realisations, each checked by a central difference of
# the same smoothed P on the same realisations; the elasticity theta dP/dtheta says which parameter
# buys the most margin per relative change. The design itself is verified by plain Monte Carlo.
#
# Run:  aerostab run studies/design_sensitivities.yaml        (under 1 min on a 2-core CPU)
name: design-sensitivities
kind: design_optimisation
description: >
  dP/d(dx, J_n, H, sigma) of P(alpha_max < 20 deg) at the SamSat-QB50 design, 380 km, sigma = 0.05 deg/s,
  with central-difference checks.
spacecraft:
  preset: samsat-qb50
orbit:
  altitude_km: 380.5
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
  mode: sensitivities
  variables:
    spacecraft.cp_offset_m: {min: 0.01, max: 0.14}
    spacecraft.transverse_inertia_kg_m2: {min: 0.008, max: 0.03}
    orbit.altitude_km: {min: 300, max: 500}
    initial.rates.sigma_deg_s: {min: 0.01, max: 0.5}
  requirement: {alpha_star_deg: 20, p_star: 0.95, horizon_s: 5400}
  optimiser: {realisations: 20000, seed: 1}
  verification: {realisations: 20000, seed: 2}
