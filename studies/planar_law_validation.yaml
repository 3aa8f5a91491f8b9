# Planar limit of the alpha_max distribution, where the energy-integral law is exact (docs/models.md#analytic-laws, docs/models.md#monte-carlo-conventions).
#
# The check that the spatial engine and the analytic laws agree where they must: SamSat-QB50 at
# 330 km (GOST 4401-81), alpha0 = 15 deg in the orbit plane, the aerodynamic torque only (no
# gravity gradient), atmosphere at rest, no decay, and a normal pitch rate about body z only
# (3 sigma_x = 3 sigma_y = 0, 3 sigma_z = 2.5 deg/s, relative to the orbital frame). The motion
# then stays in the orbit plane with phi = 90 deg in moment (1), |alpha_dot0| is half-normal
# (not Rayleigh: Rayleigh needs two transverse components, which makes the motion spatial), and
#   F(A) = erf(sqrt(W(A))/sigma),  W(A) = -int_{alpha0}^{A} m0 (|cos a| + k_s sin a) sin a da
# with the exact moment, not the sinusoidal fit of (11) (derivation: aerostab/study/kinds/alpha_max_cdf.py).
# The sup distance should be within the Monte Carlo noise (DKW 95 % half-width 0.0136 at n = 10000;
# measured 0.015 with seed 1, 0.010 with seeds 2 and 3), and the tumbling fraction should equal
# 1 - F(180 deg) (measured 20.8 % against 20.8 %).
#
# Run:  aerostab run studies/planar_law_validation.yaml     (10000 realisations, about 20 s on a CPU)
name: planar-law-validation
kind: alpha_max_cdf
description: >
  Planar limit (pitch rate only, aerodynamic torque only): spatial Monte Carlo against the exact
  energy-integral law for a half-normal |alpha_dot0|.
spacecraft:
  preset: samsat-qb50
orbit:
  altitude_km: 330
  decay: false
environment:
  atmosphere: gost4401-81
  corotation: false
  torques: [aerodynamic]
initial:
  alpha0_deg: 15
  plane_angle_deg: 0
  rates:
    frame: orbital
    law: normal
    three_sigma_deg_s: {x: 0, y: 0, z: 2.5}
simulation:
  horizon_s: 5400
  step_s: 2.0
montecarlo:
  realisations: 10000
  seed: 1
analytic:
  law: half_normal
  alpha_star_deg: 30
  tumbling_threshold_deg: 175
