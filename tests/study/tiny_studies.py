"""Tiny study mappings shared by the checkpoint and resume tests (seconds of simulated time)."""

#: A B-dot Monte Carlo of 3 realisations over 4 s in chunks of 2 (random tip-off directions and the
#: default magnetometer noise, so both random streams matter).
TINY_BDOT = {
    "kind": "bdot",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 400, "inclination_deg": 51.6},
    "environment": {"magnetic_field": "dipole", "torques": ["aerodynamic", "gravity_gradient"]},
    "initial": {"rates": {"law": "tumbling", "frame": "inertial", "magnitude_deg_s": 20.0, "direction": "random"}},
    "control": {"bdot": {"dt_measure_s": 0.2, "dt_compute_s": 0.05, "dt_control_s": 0.25, "dt_delay_s": 0.25}},
    "magnetometer": {"sample_interval_s": 0.05},
    "simulation": {"horizon_s": 4.0, "output_step_s": 1.0, "max_step_s": 0.1},
    "montecarlo": {"realisations": 3, "seed": 11, "chunk_size": 2},
}
