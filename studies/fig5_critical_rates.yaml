# Critical roll rates of the resonances versus altitude (docs/models.md#analytic-laws; paper Fig. 5).
#
# SamSat-218D (3U, Jx = 0.005, Jn = 0.025 kg m^2, dx = 0.05 m, so Jx/Jn = 0.2, k_s = 3) from
# 200 to 300 km: omega_a(H) = sqrt(-m0(H) m_nk) with q(H) from GOST 4401-81 on a circular orbit
# (atmosphere at rest, as in the paper's analysis), and the critical roll rates (19)-(21) of
# the relations omega = -4 lambda, 3 omega = 4 lambda (both (19)), omega = 2 lambda (20) and
# omega = 4 lambda (21). The resonance run of the paper's Fig. 4 starts at 270 km with a roll
# rate of 0.4 deg/s: drawn as the reference line, and its crossings with the curves reported.
# Run:  aerostab run studies/fig5_critical_rates.yaml       (writes results/fig5-critical-rates/)
name: fig5-critical-rates
kind: critical_rates
description: >
  Critical roll rates (19)-(21) of SamSat-218D versus altitude, 200-300 km, GOST 4401-81.
spacecraft:
  preset: samsat-218d
environment:
  atmosphere: gost4401-81
critical:
  altitudes_km: {min: 200, max: 300, step: 1}
  reference_roll_rate_deg_s: 0.4
