# Ballistic coefficient and orbit decay (docs/models.md#orbit-and-atmosphere; paper Fig. 1).
#
# The three satellites of the first Vostochny launch (28 April 2016), from the same 486 km
# circular orbit over 22 months (670 days): dh/dt = -sigma_x rho(h) sqrt(mu (R_E + h)),
# sigma_x = c0 A / m, GOST 4401-81 (a mean-solar-activity standard: the real 2016-2018 decline
# toward solar minimum had a thinner atmosphere, so real decay was slower than this). c0 = 2.2
# for all (free-molecular flow, totally inelastic impact).
#
# Masses and areas (A = mean projected area normal to the flow):
# - SamSat-218D: 3U, 0.3 x 0.1 x 0.1 m. Mass 1.4 kg ("the mass of SamSat-218 is 1.4 kg", TASS,
#   4 May 2016; SSAU to TASS the same day: "less than two kilograms"); the aerostab preset's
#   2.0 kg is an assumption that only matters here. Two attitudes: aerodynamically stabilised,
#   A = S = 0.1 x 0.1 = 0.01 m^2; tumbling, A = surface/4 = 0.035 m^2 (Cauchy's mean projected
#   area of a convex body). The real SamSat-218D spun rapidly after separation (SSAU, TASS,
#   4 May 2016), so "tumbling" is the case closer to its flight.
# - Mikhailo Lomonosov (MVL-300): 645 kg (Spaceflight101; Moscow State University at launch;
#   RussianSpaceWeb gives 625 kg). ESTIMATED area: a Kanopus-V-type bus about 0.9 m across
#   (Kanopus-V: "0.9 x 0.75 m"), about 3 m long with the TUS detector (RussianSpaceWeb),
#   three-axis stabilised, long axis toward nadir, so it flies broadside: ~0.9 m x 3 m = 2.7 m^2
#   of body plus ~0.8 m^2 of solar panels seen obliquely on average -> A ~ 3.5 m^2 (+-40 %).
# - Aist-2D: 531 kg (Progress / Samara University; early reports 500 kg). ESTIMATED area: no
#   dimensions found in the sources consulted here; A scaled from Lomonosov's with the mass to
#   the 2/3 power (similar shape and density): 3.5 * (531/645)^(2/3) ~ 3.1 m^2 (+-50 %).
# The ratio of decay rates is given against Lomonosov (decay.reference).
# Run:  aerostab run studies/fig1_orbit_decay.yaml         (writes results/fig1-orbit-decay/)
name: fig1-orbit-decay
kind: orbit_decay
description: >
  Decay from a 486 km circular orbit over 22 months of SamSat-218D (stabilised and tumbling),
  Mikhailo Lomonosov and Aist-2D (GOST 4401-81); ballistic coefficients, lifetimes, decay-rate ratios.
environment:
  atmosphere: gost4401-81
decay:
  altitude0_km: 486
  duration_days: 670
  end_altitude_km: 150
  step_days: 0.5
  reference: Mikhailo Lomonosov
  satellites:
    - label: SamSat-218D, stabilised
      spacecraft: {preset: samsat-218d}
      attitude: stabilised
      mass_kg: 1.4
      source: "3U 0.3 x 0.1 x 0.1 m; mass 1.4 kg (TASS, 4 May 2016); A = S = b^2 (nose-first)"
    - label: SamSat-218D, tumbling
      spacecraft: {preset: samsat-218d}
      attitude: tumbling
      mass_kg: 1.4
      source: "as above; A = surface/4 (random orientation); the real satellite spun after separation"
    - label: Aist-2D
      mass_kg: 531
      area_m2: 3.1
      source: "mass 531 kg (Progress / Samara University); area ESTIMATED from Lomonosov's by (m ratio)^(2/3)"
    - label: Mikhailo Lomonosov
      mass_kg: 645
      area_m2: 3.5
      source: "mass 645 kg (Spaceflight101); area ESTIMATED: ~0.9 m x 3 m body broadside + solar panels"
