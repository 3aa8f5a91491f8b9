# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: fig4-resonance-avoidance
kind: resonance
description: |
  The Fig. 4 descent at 0.4 deg/s without and with hysteresis rods switched on from separation: the jump of the alpha envelope, and whether the rods suppress it.
confirm_large_run: false
spacecraft:
  preset: samsat-218d
  size_m: [0.3, 0.1, 0.1]
  mass_kg: 2.0
  inertia_kg_m2: [0.005, 0.025, 0.025]
  cp_offset_m: 0.05
  drag_coefficient: 2.2
orbit:
  altitude_km: 270.0
  inclination_deg: 51.6
  raan_deg: 0.0
  decay: true
  mu_m3_s2: 398600441800000.0
  earth_radius_km: 6371.0
  epoch: '2026-01-01'
environment:
  atmosphere: gost4401-81
  corotation: false
  torques: [aerodynamic, gravity_gradient]
  magnetic_field: igrf
  residual_dipole_A_m2:
    x: 0.0
    y: 0.0
    z: 0.0
initial:
  alpha0_deg: 30.0
  plane_angle_deg: 0.0
  rates:
    law: fixed
    frame: orbital
    deg_s:
      x: 0.4
      y: 0.0
      z: 0.0
simulation:
  horizon_s: 200000.0
  method: rk4
  step_s: 2.0
  output_step_s: 1.0
  locate_face_crossings: true
resonance:
  threshold_deg: 20.0
  window_orbits: 3.0
  altitude_step_km: 0.1
  segment_s: 43200.0
rods:
  loop_model: parallelogram
  material: hymu80_apparent
  axes: [y, z]
  per_axis: 1
  volume_m3: 9.5e-08
  relative_permeability: 1.0
  saturate: true
  demagnetising_factor: null
  coercive_force_A_m: null
  remanence_T: null
  saturation_T: null
cases:
- label: no rods, roll 0.4 °/s
- label: rods from separation, roll 0.4 °/s
  environment:
    torques: [aerodynamic, gravity_gradient, hysteresis_rods]
