# The study as it was run: every default filled in, --set overrides applied.
# The sections are those of the first case; `cases` lists each case with what differs from it.
# Running this file again gives the same cases.
name: fig1-orbit-decay
kind: orbit_decay
description: |
  Decay from a 486 km circular orbit over 22 months of SamSat-218D (stabilised and tumbling), Mikhailo Lomonosov and Aist-2D (GOST 4401-81); ballistic coefficients, lifetimes, decay-rate ratios.
confirm_large_run: false
environment:
  atmosphere: gost4401-81
  corotation: true
  torques: [aerodynamic, gravity_gradient]
  magnetic_field: none
  residual_dipole_A_m2:
    x: 0.0
    y: 0.0
    z: 0.0
decay:
  altitude0_km: 486.0
  duration_days: 670.0
  end_altitude_km: 150.0
  step_days: 0.5
  satellites:
  - label: SamSat-218D, stabilised
    mass_kg: 1.4
    area_m2: null
    spacecraft:
      preset: samsat-218d
      size_m: null
      mass_kg: null
      inertia_kg_m2: null
      cp_offset_m: null
      drag_coefficient: null
    attitude: stabilised
    drag_coefficient: null
    source: 3U 0.3 x 0.1 x 0.1 m; mass 1.4 kg (TASS, 4 May 2016); A = S = b^2 (nose-first)
  - label: SamSat-218D, tumbling
    mass_kg: 1.4
    area_m2: null
    spacecraft:
      preset: samsat-218d
      size_m: null
      mass_kg: null
      inertia_kg_m2: null
      cp_offset_m: null
      drag_coefficient: null
    attitude: tumbling
    drag_coefficient: null
    source: as above; A = surface/4 (random orientation); the real satellite spun after separation
  - label: Aist-2D
    mass_kg: 531.0
    area_m2: 3.1
    spacecraft: null
    attitude: null
    drag_coefficient: null
    source: mass 531 kg (Progress / Samara University); area ESTIMATED from Lomonosov's by (m ratio)^(2/3)
  - label: Mikhailo Lomonosov
    mass_kg: 645.0
    area_m2: 3.5
    spacecraft: null
    attitude: null
    drag_coefficient: null
    source: 'mass 645 kg (Spaceflight101); area ESTIMATED: ~0.9 m x 3 m body broadside + solar panels'
  reference: Mikhailo Lomonosov
