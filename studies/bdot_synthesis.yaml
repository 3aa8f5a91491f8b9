# The B-dot cyclogram found by optimisation, not only by grid (issue 16; docs/cyclogram-synthesis.md; the law
# (24), (25) and the cyclogram of docs/models.md#magnetic-control): at 10, 40 and 90 deg/s, the (dt_measure,
# dt_control) of least estimated damping time, with gradients through the closed loop and optax, then
# verified by plain Monte Carlo beside the paper's recommended cyclogram and the best cell of the grid.
#
# The set-up of bdot_paper_table.yaml: SamSat-QB50 at 400 km, 51.6 deg, IGRF-14, GOST 4401-81 co-rotating,
# aerodynamic and gravity-gradient torques, tumbling at |omega0| about a random body axis (inertial),
# nose-first; coils of 0.5 m^2, dipole limit 0.1 A m^2 per axis (0.2 A), gain 2e4 A m^2 s/T, compute 0.1 s,
# delay 0.25 s, magnetometer sampled at 20 Hz, damping threshold 2 deg/s (assumed, as the paper does not
# state them).
# Optimiser: dt_measure in [0.5, 3] s and dt_control in [0.5, 5] s (the grid's span), from the box's centre
# (1.75 s, 2.75 s) at every rate; the gain stays at 2e4 (freed, it runs to its upper bound, where the
# sensor noise breaks the damping criterion: docs/cyclogram-synthesis.md). Objective: the damping time
# estimated from the loop's decelerations in 6 geometric rate bands from 2 deg/s to |omega0|, 32 common
# random numbers per band (random axes, window starts along the orbit, sensor noise) over 300 s windows;
# a 3 x 3 screening of the box (and the centre), then Adam on the unit box, 15 evaluations from the best.
# Verification: 30 realisations (seed 2, independent of the optimiser's 0 and of the grid's 1), the full
# quantised, noisy sensor, 50000 s. The grid's best: the 17 cyclograms of the damping table (dt_measure in
# {0.5, 1, 3} x dt_control in {0.5, 1, 2, 5} and the paper's five), 30 realisations each, 50000 s.
#
# Run:  aerostab run studies/bdot_synthesis.yaml        (156 s on a 2-core CPU, 307 s when shared)
name: bdot-synthesis
kind: bdot_synthesis
description: >
  The B-dot cyclogram (dt_measure, dt_control) found by optimisation with forward-mode gradients through the
  closed loop at 10, 40 and 90 deg/s, verified by 30-realisation Monte Carlo beside the paper's and the grid's best.
spacecraft:
  preset: samsat-qb50
orbit:
  altitude_km: 400
  inclination_deg: 51.6
  raan_deg: 0
  epoch: 2026-01-01
environment:
  atmosphere: gost4401-81
  magnetic_field: igrf
  torques: [aerodynamic, gravity_gradient]
initial:
  alpha0_deg: 0
  rates:
    law: tumbling
    frame: inertial
    magnitude_deg_s: 10
    direction: random
control:
  mode: bdot
  bdot:
    gain: 2.0e4
    dt_measure_s: 1.75           # the optimiser's start: the centre of the box
    dt_compute_s: 0.1
    dt_control_s: 2.75
    dt_delay_s: 0.25
    max_current_A: 0.2
    coil_area_m2: 0.5
magnetometer:
  noise_std_nT: 1500
  resolution_nT: 150
  range_uT: 4800
  sample_interval_s: 0.05
simulation:
  horizon_s: 50000
  output_step_s: 1000
montecarlo:
  realisations: 30
  seed: 2
detumbling:
  rate_threshold_deg_s: 2.0
bdot_synthesis:
  variables: [dt_measure_s, dt_control_s]
  bounds:
    dt_measure_s: [0.5, 3.0]
    dt_control_s: [0.5, 5.0]
    gain: [2.0e3, 2.0e5]
  bands: 6
  realisations: 32
  window_s: 300
  seed: 0
  noise: true
  optimiser:
    method: adam
    learning_rate: 0.1
    learning_rate_decay: 0.9
    iterations: 15
# grid_best: the fastest of the 17 cyclograms of bdot_damping_table.yaml (the same set-up, 30 realisations each,
# seed 1, 50000 s) at each rate, from results/bdot-damping-table/summary.json ("recommended").
cases:
  - label: "10 deg/s"
    initial.rates.magnitude_deg_s: 10
    bdot_synthesis.grid_best: {dt_measure_s: 2.0, dt_control_s: 3.0, damping_time_s: 1782, damping_q05_s: 797,
                               damping_q95_s: 2573, source: "results/bdot-damping-table"}
  - label: "40 deg/s"
    initial.rates.magnitude_deg_s: 40
    bdot_synthesis.grid_best: {dt_measure_s: 2.0, dt_control_s: 2.0, damping_time_s: 5598, damping_q05_s: 3193,
                               damping_q95_s: 7391, source: "results/bdot-damping-table"}
  - label: "90 deg/s"
    initial.rates.magnitude_deg_s: 90
    bdot_synthesis.grid_best: {dt_measure_s: 1.0, dt_control_s: 1.0, damping_time_s: 15266, damping_q05_s: 7487,
                               damping_q95_s: 18074, source: "results/bdot-damping-table"}
