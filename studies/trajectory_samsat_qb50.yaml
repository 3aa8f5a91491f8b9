# One realisation of SamSat-QB50 after separation from the deployer (docs/models.md#monte-carlo-conventions).
#
# Conditions of the paper's Fig. 3 (H = 330 km, alpha0 = 15 deg) with the tip-off rates set to
# one standard deviation of that deployer (3 sigma = 0.5 deg/s about x, 2.5 deg/s about y and z):
# 0.1667, 0.8333, 0.8333 deg/s relative to the orbital frame. Two orbits, so the spatial
# alpha_max can be compared with the first swing that the planar law (10) describes.
# Assumed where the paper gives nothing: ISS-like inclination 51.6 deg, node 0, no co-rotation
# of the atmosphere (the paper's analysis ignores it), GOST 4401-81 density, constant altitude.
name: trajectory-samsat-qb50
kind: trajectory
description: >
  SamSat-QB50, 330 km, alpha0 = 15 deg, 1-sigma deployer tip-off, two orbits (10800 s).
spacecraft:
  preset: samsat-qb50
orbit:
  altitude_km: 330
  inclination_deg: 51.6
  raan_deg: 0
  decay: false
environment:
  atmosphere: gost4401-81
  corotation: false
  torques: [aerodynamic, gravity_gradient]
initial:
  alpha0_deg: 15
  plane_angle_deg: 0
  rates:
    law: fixed
    frame: orbital
    deg_s: {x: 0.1667, y: 0.8333, z: 0.8333}
simulation:
  horizon_s: 10800
  step_s: 0.5
  output_step_s: 10.0
  locate_face_crossings: true
