# Design through the simulator (b): two variables, the static margin dx and the transverse inertia J_n.
#
# The worked example of studies/design_worked_example.yaml (SamSat-QB50, 380 km, sigma = 0.05 deg/s,
# alpha* = 20 deg, p* = 0.95, one orbit) with J_n = J_y = J_z free in [0.008, 0.03] kg m^2 as well:
# minimise dx (the least ballast). P grows with d = dx l b / J_n, so the cheapest design lies where
# the boundary P = p* meets the lowest J_n. For the figure, the exact P of plain Monte Carlo on a
# 13 x 13 grid of the bounds (2000 realisations per point, seed 3) is drawn with its P = p*
# contour, and the optimiser's path over it.
#
# Run:  aerostab run studies/design_two_variables.yaml        (about 2 min on a 2-core CPU)
name: design-two-variables
kind: design_optimisation
description: >
  The smallest static margin with the transverse inertia free as well: the boundary P = p* in the (dx, J_n)
  plane and the optimiser's path over it (SamSat-QB50, 380 km, alpha* = 20 deg, p* = 0.95).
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
    spacecraft.transverse_inertia_kg_m2: {min: 0.008, max: 0.03}
  requirement: {alpha_star_deg: 20, p_star: 0.95, horizon_s: 5400}
  objective: {minimise: spacecraft.cp_offset_m}
  optimiser: {method: adam, realisations: 10000, seed: 1}
  verification: {realisations: 20000, seed: 2}
  boundary_map: {points: 13, realisations: 2000, seed: 3}
