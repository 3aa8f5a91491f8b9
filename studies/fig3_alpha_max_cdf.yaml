# Distribution of alpha_max: spatial Monte Carlo against the planar law (11) (docs/models.md#analytic-laws, docs/models.md#monte-carlo-conventions; paper Fig. 3).
#
# SamSat-QB50 at 330 km (GOST 4401-81), alpha0 = 15 deg in the orbit plane, atmosphere at rest
# (corotation false, as in the paper's analysis), aerodynamic + gravity-gradient torques, one
# orbit (5400 s) with RK4 steps of 2 s landing on face crossings. Tip-off: per-axis normal rates
# relative to the orbital frame, 3 sigma_y = 3 sigma_z = 2.5 deg/s (so |transverse rate| is
# Rayleigh with sigma = 2.5/3 deg/s, the scale of law (11), curve "1"), and 3 sigma_x swept over
# 0.5, 1.5, 2.5 deg/s. The law: a = m0 a_nk (sinusoidal fit (3) of moment (2)), c from the
# gravity gradient; it does not depend on the roll rate, so the three cases share curve "1".
# ks_distance is the sup distance on alpha below the tumbling threshold (175 deg); the tumbling
# fraction (alpha_max >= 175 deg) is compared with 1 - F(180 deg) separately.
#
# Run:  aerostab run studies/fig3_alpha_max_cdf.yaml        (10000 per case; about 1 min on a 2-core CPU)
# A quick look:  aerostab run studies/fig3_alpha_max_cdf.yaml --set montecarlo.realisations=2000
name: fig3-alpha-max-cdf
kind: alpha_max_cdf
description: >
  alpha_max CDF of SamSat-QB50 at 330 km, alpha0 = 15 deg, normal tip-off 3 sigma_y = 3 sigma_z = 2.5 deg/s,
  3 sigma_x = 0.5, 1.5, 2.5 deg/s, against law (11).
spacecraft:
  preset: samsat-qb50
orbit:
  altitude_km: 330
  inclination_deg: 51.6
  decay: false
environment:
  atmosphere: gost4401-81
  corotation: false
  torques: [aerodynamic, gravity_gradient]
initial:
  alpha0_deg: 15
  rates:
    frame: orbital
    law: normal
    three_sigma_deg_s: {x: 0.5, y: 2.5, z: 2.5}
simulation:
  horizon_s: 5400
  step_s: 2.0
montecarlo:
  realisations: 10000
  seed: 1
analytic:
  law: rayleigh
  alpha_star_deg: 30
  tumbling_threshold_deg: 175
sweep:
  initial.rates.three_sigma_deg_s.x: [0.5, 1.5, 2.5]
