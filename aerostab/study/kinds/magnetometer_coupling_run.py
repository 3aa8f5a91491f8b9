"""The run of a ``magnetometer_coupling`` case: build the loop from the sections, read, judge the delays, tabulate.

What is computed is described in :mod:`aerostab.study.kinds.magnetometer_coupling`.
"""

import jax.numpy as jnp
import numpy as np

from aerostab.control.bdot import PHASE_NAMES
from aerostab.magnetometer_readings import bdot_error_against_delay, readings_through_cycles
from aerostab.montecarlo.dispersions import realisation_key, realisation_keys
from aerostab.study.build import build_controller, build_cyclogram, build_magnetometer, build_model, build_tip_off
from aerostab.study.kinds.base import KindOutputs
from aerostab.study.kinds.magnetic.runner import initial_states
from aerostab.study.kinds.magnetometer_coupling import PAPER_MIN_DELAY_S
from aerostab.study.kinds.values import finite_or_none
from aerostab.study.schema import grid_values

AXES = "xyz"

#: What the kind assumes, written into summary.json.
ASSUMPTIONS = (
    "The coils' field at the sensor is linear in the dipole, κ·m, with the same coupling while they are on "
    "(f = 1) as in the exponential decay exp(−t_off/τ_d) after switch-off.",
    "The motion is the closed loop's: the attitude integrated with the coils' torque m × B in the control "
    "intervals (RK4, one step per sample interval).",
    "The error against the delay keeps the last cycle's measurement where the loop took it (same samples, same "
    "true field); only the age of the previous dipole's residual changes. The noise draws are the same at "
    "every delay.",
    "All vectors in body axes; the true Ḃ is the field's rate as the body sees it, C_BN dB_N/dt − ω_B × B_B, "
    "at the measurement's last sample.",
)


def _nano(values) -> np.ndarray:
    return np.asarray(values, dtype=float) * 1e9


def _readings_table(readings) -> dict:
    table = dict(
        t_s=readings.time_s,
        cycle=readings.cycle_index.astype(np.int64),
        phase=np.array([PHASE_NAMES[p] for p in readings.phase], dtype=object),
        in_measurement=readings.in_measurement.astype(bool),
    )
    for name, values in (
        ("field", readings.field_B),
        ("reading", readings.reading_B),
        ("coil_field", readings.coil_field_B),
    ):
        for i, axis in enumerate(AXES):
            table[f"{name}_{axis}_nT"] = _nano(values[:, i])
    return table


def _cycles_table(readings, cyclogram) -> dict:
    cycles = readings.dipole_A_m2.shape[0]
    omega = readings.cycle_start_states[:cycles, 4:7]
    table = dict(
        cycle=np.arange(cycles, dtype=np.int64),
        start_s=np.arange(cycles) * float(cyclogram.period_s),
        rate_deg_s=np.degrees(np.linalg.norm(omega, axis=1)),
    )
    for name, values, scale in (
        ("dipole", readings.dipole_A_m2, 1.0),
        ("bdot_estimate", readings.bdot_estimate_T_s, 1e9),
        ("bdot_true", readings.bdot_true_T_s, 1e9),
    ):
        unit = "A_m2" if name == "dipole" else "nT_s"
        for i, axis in enumerate(AXES):
            table[f"{name}_{axis}_{unit}"] = np.asarray(values[:, i]) * scale
    return table


def _delay_table(errors) -> dict:
    table = dict(delay_s=errors.delays_s, residual_first_sample_nT=_nano(errors.residual_first_sample_T))
    for name, values in (
        ("bias_closed_form", errors.closed_form_bias_T_s),
        ("noise_free_error", errors.noise_free_error_T_s),
        ("mean_error", errors.mean_error_T_s),
        ("std_error", errors.std_error_T_s),
    ):
        for i, axis in enumerate(AXES):
            table[f"{name}_{axis}_nT_s"] = _nano(values[:, i])
    table["noise_closed_form_nT_s"] = np.full(errors.delays_s.size, errors.noise_std_T_s * 1e9)
    table["dipole_angle_noise_free_deg"] = errors.dipole_angle_noise_free_deg
    for j, p in enumerate(("p05", "p50", "p95")):
        table[f"dipole_angle_{p}_deg"] = errors.dipole_angle_quantiles_deg[:, j]
    return table


def _by_delay(errors) -> list[dict]:
    axis = errors.worst_axis
    standard_error = errors.std_error_T_s[:, axis] / np.sqrt(errors.realisations)
    return [
        dict(
            delay_s=float(errors.delays_s[k]),
            residual_first_sample_nT=float(errors.residual_first_sample_T[k] * 1e9),
            bias_closed_form_nT_s=float(errors.closed_form_bias_T_s[k, axis] * 1e9),
            mean_error_nT_s=float(errors.mean_error_T_s[k, axis] * 1e9),
            standard_error_nT_s=float(standard_error[k] * 1e9),
            std_error_nT_s=float(errors.std_error_T_s[k, axis] * 1e9),
            dipole_angle_noise_free_deg=finite_or_none(errors.dipole_angle_noise_free_deg[k]),
            dipole_angle_p50_deg=finite_or_none(errors.dipole_angle_quantiles_deg[k, 1]),
            dipole_angle_p95_deg=finite_or_none(errors.dipole_angle_quantiles_deg[k, 2]),
        )
        for k in range(errors.delays_s.size)
    ]


def _summary(study, cyclogram, magnetometer, errors) -> dict:
    bdot = study.control.bdot
    weights_norm = float(np.linalg.norm(np.asarray(cyclogram.derivative_weights())))
    axis = errors.worst_axis
    coupling = float(magnetometer.coil_coupling_T_per_A_m2)
    return dict(
        cyclogram=dict(
            dt_measure_s=bdot.dt_measure_s,
            dt_compute_s=bdot.dt_compute_s,
            dt_control_s=bdot.dt_control_s,
            dt_delay_s=bdot.dt_delay_s,
            samples=int(cyclogram.n_samples),
        ),
        assumptions=list(ASSUMPTIONS),
        previous_dipole_A_m2=errors.previous_dipole_A_m2.tolist(),
        worst_axis=AXES[axis],
        coil_field_on_nT=coupling * abs(float(errors.previous_dipole_A_m2[axis])) * 1e9,
        residual_gain_per_s=errors.residual_gain_per_s,
        derivative_weights_norm_per_s=weights_norm,
        noise_closed_form_nT_s=errors.noise_std_T_s * 1e9,
        noise_with_quantiser_nT_s=errors.noise_std_with_quantiser_T_s * 1e9,
        noise_monte_carlo_nT_s=float(np.mean(errors.std_error_T_s) * 1e9),
        one_lsb_bias_nT_s=errors.one_lsb_bias_T_s * 1e9,
        truncation_error_nT_s=_nano(errors.truncation_error_T_s).tolist(),
        true_bdot_nT_s=_nano(errors.field_rate_B).tolist(),
        delay_residual_below_lsb_s=errors.delay_residual_below_lsb_s,
        delay_bias_below_noise_s=errors.delay_bias_below_noise_s,
        delay_bias_below_tenth_noise_s=errors.delay_bias_below_tenth_noise_s,
        paper_min_delay_s=PAPER_MIN_DELAY_S,
        realisations=errors.realisations,
        by_delay=_by_delay(errors),
    )


def run_coupling_case(case) -> KindOutputs:
    """Readings through ``coupling.cycles`` cycles and the Ḃ error at every delay of ``coupling.delays_s``."""
    study = case.study
    model = build_model(study)
    magnetometer = build_magnetometer(study.magnetometer)
    controller = build_controller(study.control)
    cyclogram = build_cyclogram(study.control, study.magnetometer)
    seed = int(study.montecarlo.seed)
    y0 = initial_states(model, build_tip_off(study.initial), seed, jnp.arange(1))[0][0]
    readings = readings_through_cycles(
        model,
        y0,
        cyclogram=cyclogram,
        magnetometer=magnetometer,
        controller=controller,
        key=realisation_key(seed, "sensor_noise", 0),
        n_cycles=study.coupling.cycles,
    )
    errors = bdot_error_against_delay(
        readings,
        cyclogram=cyclogram,
        magnetometer=magnetometer,
        controller=controller,
        keys=realisation_keys(seed, "sensor_noise", np.arange(study.montecarlo.realisations)),
        delays_s=grid_values(study.coupling.delays_s),
    )
    return KindOutputs(
        summary=_summary(study, cyclogram, magnetometer, errors),
        tables={
            "readings.csv": _readings_table(readings),
            "cycles.csv": _cycles_table(readings, cyclogram),
            "bdot_error_vs_delay.csv": _delay_table(errors),
        },
        seeds={case.label: seed},
    )
