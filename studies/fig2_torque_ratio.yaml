# Aerodynamic versus gravity-gradient moment (docs/models.md#analytic-laws; paper Fig. 2).
#
# ratio = max over attitude of the aerodynamic moment (1) / max over attitude of the gravity-
# gradient moment, 3 |Jn - Jx| w_orb^2 / 2. Circular orbits, GOST 4401-81, atmosphere at rest
# (as in the paper's analysis), c0 = 2.2.
#
# Map: the (H, relative margin dx/l) plane for a 3U and for a satellite 10 times larger in
# every dimension with the same density (mass x1000, inertia x1e5, dx x10 at equal dx/l).
# Assumed where the paper gives none: the 3U of the map is SamSat-QB50 (0.3 x 0.1 x 0.1 m,
# Jx = 0.0033, Jn = 0.012 kg m^2); the ratio is linear in dx/l, so the boundary ratio = 1 is
# a curve dx/l(H). Altitudes 200-800 km.
#
# Cases: the two presets at their own altitudes: SamSat-218D at 486 km and
# SamSat-QB50 at 405 km, each with its own inertia and dx.
# Run:  aerostab run studies/fig2_torque_ratio.yaml        (writes results/fig2-torque-ratio/)
name: fig2-torque-ratio
kind: torque_ratio
description: >
  Region of (H, relative margin) where the largest aerodynamic moment exceeds the largest
  gravity-gradient moment, 3U and 10x larger; ratio for SamSat-218D (486 km), SamSat-QB50 (405 km).
environment:
  atmosphere: gost4401-81
map:
  spacecraft: {preset: samsat-qb50}
  altitude_km: [200, 800, 10]
  relative_margin: [0.001, 0.499, 0.002]
  scale: [1, 10]
  density_ratio: 1.0
cases:
  - label: SamSat-218D
    spacecraft: {preset: samsat-218d}
    orbit: {altitude_km: 486}
  - label: SamSat-QB50
    spacecraft: {preset: samsat-qb50}
    orbit: {altitude_km: 405}
