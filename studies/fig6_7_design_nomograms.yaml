# Design nomograms (docs/models.md#analytic-laws; paper Figs. 6, 7).
#
# The design parameter d = dx l b / Jn [m/kg] that keeps alpha_max < alpha* with probability
# p* = 0.95 when the tip-off rate |d alpha/dt (0)| is Rayleigh-distributed with scale sigma and
# alpha0 = 0, bound (22): d >= pi sigma^2 ln(1 - p*) / (4 c0 (cos alpha* - cos alpha0) q(H)),
# for alpha* = 20 and 30 deg, H from 250 to 500 km (GOST 4401-81, circular orbit, atmosphere at
# rest as in the paper's analysis). Beside them, d of the 3U box (l = 0.3 m, b = 0.1 m) against
# dx for several Jn. The study's spacecraft is SamSat-QB50 (d = 0.055 * 0.3 * 0.1 / 0.012 =
# 0.1375 m/kg); the largest sigma it tolerates is reported at every altitude and, for the
# paper's worked example, at 380 km (summary.json: tolerated).
# Assumed where the paper gives none: the sigma values of the curves (0.02 to 0.5 deg/s, around
# the ~0.1 deg/s that a 3U tolerates at these altitudes) and the Jn values of the right panel.
# Bound (22) neglects the gravity-gradient moment (c = 0) and keeps the side-face term (4/pi) l b
# of moment (2); a Monte Carlo check of it belongs to the alpha_max_cdf studies.
# Run:  aerostab run studies/fig6_7_design_nomograms.yaml      (writes results/fig6-7-design-nomograms/)
name: fig6-7-design-nomograms
kind: design_bound
description: >
  Required d = dx l b / Jn for alpha_max < alpha* (20, 30 deg) with p* = 0.95, Rayleigh tip-off,
  H = 250-500 km; tolerated sigma of SamSat-QB50, at 380 km in particular.
spacecraft:
  preset: samsat-qb50
environment:
  atmosphere: gost4401-81
design:
  altitude_km: {min: 250, max: 500, step: 10}
  alpha_star_deg: [20, 30]
  p_star: 0.95
  alpha0_deg: 0
  rates:
    law: rayleigh
    sigma_deg_s: [0.02, 0.05, 0.1, 0.2, 0.5]
  report_altitude_km: 380
  nomogram:
    cp_offset_m: {min: 0, max: 0.1, step: 0.001}
    transverse_inertia_kg_m2: [0.008, 0.012, 0.016, 0.02, 0.025]
