# Quick start: a small version of Fig. 3 -- the distribution of alpha_max of SamSat-QB50 after
# separation, spatial Monte Carlo against the planar law (11) (docs/models.md#analytic-laws, docs/models.md#monte-carlo-conventions).
#
# The conditions of studies/fig3_alpha_max_cdf.yaml, one case and fewer realisations: SamSat-QB50
# at 330 km (GOST 4401-81), alpha0 = 15 deg in the orbit plane, atmosphere at rest (corotation
# false, as in the paper's analysis), aerodynamic + gravity-gradient torques, one orbit (5400 s)
# with RK4 steps of 2 s landing on face crossings. Tip-off: per-axis normal rates relative to the
# orbital frame, 3 sigma = (0.5, 2.5, 2.5) deg/s, so |transverse rate| is Rayleigh with
# sigma = 2.5/3 deg/s, the scale of law (11). 1000 realisations: the empirical CDF lies within
# about 0.04 of the true one (95 % DKW band), and the run takes well under a minute on a CPU.
#
# Run:  aerostab run studies/quickstart.yaml        (writes results/quickstart/)
# Outputs: alpha_max_cdf.png (the figure), summary.json (quantiles of alpha_max, tumbling fraction
# against 1 - F(180 deg), ks_distance), samples.npz, alpha_max_cdf_cases.csv, alpha_max_cdf_curves.csv.
# For the full figure (three roll-rate spreads, 10000 realisations each) see studies/fig3_alpha_max_cdf.yaml.
name: quickstart
kind: alpha_max_cdf
description: >
  alpha_max CDF of SamSat-QB50 at 330 km, alpha0 = 15 deg, normal tip-off 3 sigma = (0.5, 2.5, 2.5) deg/s,
  1000 realisations over one orbit, against law (11) (a small version of Fig. 3).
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
  realisations: 1000
  seed: 1
analytic:
  law: rayleigh
  alpha_star_deg: 30
  tumbling_threshold_deg: 175
