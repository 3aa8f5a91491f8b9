# How alpha_max grows with the horizon (docs/models.md#monte-carlo-conventions: the planar laws describe the first swing at
# constant H; the spatial motion keeps exchanging energy between pitch, yaw and roll).
#
# The Fig. 3 case with 3 sigma_x = 0.5 deg/s (studies/fig3_alpha_max_cdf.yaml), the same seed and
# so the same tip-offs in every case, integrated over a quarter, a half, one, two and three
# orbits. Law (11) does not depend on the horizon: the growth of the distance to it and of the
# tumbling fraction with the horizon is the point of the study.
#
# Run:  aerostab run studies/fig3_horizon_growth.yaml     (2000 realisations per case)
name: fig3-horizon-growth
kind: alpha_max_cdf
description: >
  Growth of alpha_max with the horizon: the Fig. 3 case (3 sigma_x = 0.5 deg/s) over 0.25 to 3 orbits.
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
  realisations: 2000
  seed: 1
analytic:
  law: rayleigh
  alpha_star_deg: 30
  tumbling_threshold_deg: 175
sweep:
  simulation.horizon_s: [1350, 2700, 5400, 10800, 16200]
