"""The magnetometer read continuously through B-dot control cycles, along the closed loop's own motion
(``docs/magnetometer-coupling.md``; the paper's Fig. 8).

:func:`readings_through_cycles` runs the loop of :func:`aerostab.detumbling.simulate_detumbling`
cycle by cycle, but samples the sensor at its own rate through every phase, not only in the
measurement interval:

1. *measure* and *compute* (coils off): the attitude is integrated by :func:`aerostab.simulate.simulate`
   (RK4, one step per sample interval h, dense output by its Hermite interpolant) with the model's
   own torques; the readings carry the residual of the previous cycle's dipole,
   ``κ m_{k−1} e^{−(τ+Δd)/τ_d}``;
2. at the end of the measurement, ``Ḃ = Σ_i w_i B̃_i`` and ``m_k = controller.dipole_A_m2(Ḃ)``, exactly as
   the loop computes them (the same noise: cycle k's samples read ``normal(fold_in(key, k), (n, 3))``);
3. *control*: the coils hold m_k, the torque ``m_k × B`` acts (:class:`aerostab.torques.CoilTorque`), the
   readings carry ``κ m_k`` (f = 1: the field of the coils at the sensor while on is the same linear
   coupling as after switch-off);
4. *delay*: coils off, the readings carry ``κ m_k e^{−t_off/τ_d}``.

The samples outside the measurement draw their noise from ``fold_in(fold_in(key, k), 1)``, so the
measurement's draws are the loop's. All vectors are in body axes; the true field ``B_B = C_BN B_N(t, r_N)``
and its rate as the body sees it, ``Ḃ_B = C_BN Ḃ_N − ω_B × B_B``, come from
:func:`aerostab.dynamics.environment_at` along the integrated motion.
"""

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab.control.bdot import COMPUTE, CONTROL, DELAY, MEASURE, BdotController, Cyclogram, derivative_noise_std
from aerostab.control.coil_coupling import (
    coil_derivative_bias,
    coil_field_in_cycle,
    delay_bias_below_s,
    delay_residual_below_s,
    derivative_errors,
    quantised_noise_std,
    residual_gain_per_s,
)
from aerostab.control.magnetometer import Magnetometer
from aerostab.detumbling import with_coils
from aerostab.dynamics import AttitudeModel, environment_at
from aerostab.simulate import Integrator, interpolate_history, simulate


class CycleReadings(NamedTuple):
    """What :func:`readings_through_cycles` returns (numpy; N samples over K cycles).

    Attributes:
        time_s: (N,) sample times [s]. cycle_index: (N,) the cycle k of each sample.
        phase: (N,) ``MEASURE``, ``COMPUTE``, ``CONTROL`` or ``DELAY`` (a measurement sample is ``MEASURE``).
        in_measurement: (N,) the sample is one of the n that the B-dot estimate uses.
        field_B: (N, 3) the true field B_B [T]. field_rate_B: (N, 3) the true Ḃ_B [T/s].
        coil_field_B: (N, 3) the coils' field at the sensor [T]. reading_B: (N, 3) the reading [T].
        dipole_A_m2: (K, 3) the dipole m_k held in cycle k's control interval.
        bdot_estimate_T_s: (K, 3) the estimated Ḃ of cycle k. bdot_true_T_s: (K, 3) the true Ḃ_B at its last sample.
        cycle_start_states: (K + 1, 9) the state at each cycle start and at the end.
    """

    time_s: np.ndarray
    cycle_index: np.ndarray
    phase: np.ndarray
    in_measurement: np.ndarray
    field_B: np.ndarray
    field_rate_B: np.ndarray
    coil_field_B: np.ndarray
    reading_B: np.ndarray
    dipole_A_m2: np.ndarray
    bdot_estimate_T_s: np.ndarray
    bdot_true_T_s: np.ndarray
    cycle_start_states: np.ndarray


@eqx.filter_jit
def _integrate(model, dipole_A_m2, y0, t0_s, horizon_s: float, step_s: float):
    """One phase with the coils holding ``dipole_A_m2``: the history of :func:`simulate` (dense output)."""
    integrator = Integrator(step_s=step_s)
    result = simulate(with_coils(model, dipole_A_m2), y0, horizon_s, integrator, keep_history=True, t0_s=t0_s)
    return result.final_state, result.history_t_s, result.history_state, result.history_rate


@eqx.filter_jit
def _fields(model, states, times_s):
    """B_B and Ḃ_B (N, 3) at states (N, 9) and times (N,)."""

    def one(y, t):
        env = environment_at(model, y, t=t)[1]
        return env.field_B, env.field_rate_B

    return jax.vmap(one)(states, times_s)


@eqx.filter_jit
def _readings(magnetometer, draws, field_B, coil_field_B):
    return jax.vmap(magnetometer.measure_drawn)(draws, field_B, coil_field_B)


def cycle_sample_times_s(cyclogram: Cyclogram, sample_interval_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Times within a cycle at which the sensor is read: the n measurement samples ``τ_i``, then every
    ``sample_interval_s`` from the end of the measurement to the end of the cycle (exclusive);
    and the flag of the measurement samples."""
    measure = np.asarray(cyclogram.sample_times_s(), dtype=float)
    period = float(cyclogram.period_s)
    end = float(cyclogram.dt_measure_s)
    count = math.ceil((period - end) / sample_interval_s - 1e-9)
    rest = end + sample_interval_s * np.arange(1, count)
    rest = rest[rest < period - 1e-9 * sample_interval_s]
    times = np.concatenate([measure, rest])
    return times, np.arange(times.size) < measure.size


def _phase_of(cyclogram: Cyclogram, tau: np.ndarray, in_measurement: np.ndarray) -> np.ndarray:
    tolerance = 1e-9
    phase = np.full(tau.shape, DELAY)
    phase[tau < float(cyclogram.control_end_in_cycle_s) - tolerance] = CONTROL
    phase[tau < float(cyclogram.control_start_in_cycle_s) - tolerance] = COMPUTE
    phase[in_measurement] = MEASURE
    return phase


class _CycleGrid(NamedTuple):
    """The sample times of one cycle and the phase boundaries (the same in every cycle)."""

    tau: np.ndarray  # (m,) times in the cycle [s]
    in_measurement: np.ndarray  # (m,) the n measurement samples first
    segment: np.ndarray  # (m,) 0 before switch-on, 1 coils on, 2 after switch-off
    edges: tuple[float, float, float, float]  # 0, switch-on, switch-off, period [s]


def _cycle_grid(cyclogram: Cyclogram, sample_interval_s: float) -> _CycleGrid:
    tau, in_measurement = cycle_sample_times_s(cyclogram, sample_interval_s)
    on, off = float(cyclogram.control_start_in_cycle_s), float(cyclogram.control_end_in_cycle_s)
    segment = np.searchsorted(np.array([on, off]), tau + 1e-9 * sample_interval_s, side="right")
    return _CycleGrid(tau, in_measurement, segment, (0.0, on, off, float(cyclogram.period_s)))


def _read_cycle(model, y, k: int, previous, grid: _CycleGrid, cyclogram, magnetometer, controller, key):
    """Cycle k from state y (previous cycle's dipole ``previous``): the end state and the cycle's records."""
    h = float(magnetometer.sample_interval_s)
    n = cyclogram.n_samples
    start = k * grid.edges[3]
    cycle_key = jax.random.fold_in(key, k)
    measurement_draws = jax.random.normal(cycle_key, (n, 3))  # the loop's draw of cycle k
    states = np.zeros((grid.tau.size, 9))
    held = jnp.zeros(3)
    for segment in range(3):
        length = grid.edges[segment + 1] - grid.edges[segment]
        dipole = held if segment == 1 else jnp.zeros(3)
        y, ts, ys, ks = _integrate(model, dipole, y, jnp.asarray(start + grid.edges[segment]), length, h)
        rows = grid.segment == segment
        if rows.any():
            states[rows] = interpolate_history(ts, ys, ks, start + grid.tau[rows])
        if segment == 0:  # the measurement is complete: the loop's estimate and dipole
            rows = grid.in_measurement
            field_B, _ = _fields(model, jnp.asarray(states[rows]), jnp.asarray(start + grid.tau[rows]))
            coil = coil_field_in_cycle(magnetometer, cyclogram, grid.tau[rows], previous, jnp.zeros(3))
            estimate = cyclogram.derivative_weights() @ _readings(magnetometer, measurement_draws, field_B, coil)
            held = controller.dipole_A_m2(estimate)
    field_B, field_rate_B = _fields(model, jnp.asarray(states), jnp.asarray(start + grid.tau))
    coil = coil_field_in_cycle(magnetometer, cyclogram, grid.tau, previous, held)
    others = jax.random.normal(jax.random.fold_in(cycle_key, 1), (grid.tau.size - n, 3))
    reading = _readings(magnetometer, jnp.concatenate([measurement_draws, others]), field_B, coil)
    records = dict(
        time_s=start + grid.tau,
        cycle_index=np.full(grid.tau.size, k),
        field_B=np.asarray(field_B),
        field_rate_B=np.asarray(field_rate_B),
        coil_field_B=np.asarray(coil),
        reading_B=np.asarray(reading),
    )
    return y, held, estimate, records


def readings_through_cycles(
    model: AttitudeModel,
    y0,
    *,
    cyclogram: Cyclogram,
    magnetometer: Magnetometer,
    controller: BdotController,
    key,
    n_cycles: int,
) -> CycleReadings:
    """The sensor read every ``magnetometer.sample_interval_s`` through ``n_cycles`` B-dot cycles (module docstring).

    Args:
        model: spacecraft, environment with a magnetic field, torques (the coils' torque is added here).
        y0: state at t = 0 (9,). cyclogram, magnetometer, controller: the loop's.
        key: the sensor-noise key (``realisation_key(seed, "sensor_noise", i)`` for realisation i of a study).
        n_cycles: cycles to run, from t = 0.
    """
    if model.environment.magnetic_field is None:
        raise ValueError("readings_through_cycles needs a geomagnetic field in the model's environment")
    grid = _cycle_grid(cyclogram, float(magnetometer.sample_interval_s))
    y = jnp.asarray(y0, dtype=float)
    previous = jnp.zeros(3)
    parts, dipoles, estimates, starts = [], [], [], [np.asarray(y)]
    for k in range(n_cycles):
        y, previous, estimate, records = _read_cycle(
            model, y, k, previous, grid, cyclogram, magnetometer, controller, key
        )
        parts.append(records)
        dipoles.append(previous)
        estimates.append(estimate)
        starts.append(np.asarray(y))
    joined = {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}
    last_samples = np.flatnonzero(grid.in_measurement)[-1] + grid.tau.size * np.arange(n_cycles)
    return CycleReadings(
        **joined,
        phase=np.tile(_phase_of(cyclogram, grid.tau, grid.in_measurement), n_cycles),
        in_measurement=np.tile(grid.in_measurement, n_cycles),
        dipole_A_m2=np.asarray(dipoles),
        bdot_estimate_T_s=np.asarray(estimates),
        bdot_true_T_s=joined["field_rate_B"][last_samples],
        cycle_start_states=np.asarray(starts),
    )


class DelayErrors(NamedTuple):
    """What :func:`bdot_error_against_delay` returns (numpy; d delays, R noise draws).

    Attributes:
        delays_s: (d,) the delays Δd [s].
        previous_dipole_A_m2: (3,) the dipole whose residual the measurement reads. worst_axis: the axis of its
            largest component (where the bias is largest).
        field_rate_B: (3,) the true Ḃ_B at the measurement's last sample [T/s].
        truncation_error_T_s: (3,) ``Σ w_i B_i − Ḃ_B`` of the true field (the fit's own error, no sensor).
        closed_form_bias_T_s: (d, 3) ``κ m e^{−Δd/τ_d} g``
            (:func:`aerostab.control.coil_coupling.coil_derivative_bias`).
        noise_free_error_T_s: (d, 3) the error with the sensor's clipping but no noise or quantisation.
        mean_error_T_s, std_error_T_s: (d, 3) mean and std of the error over the R draws.
        noise_std_T_s: ``σ_B‖w‖`` (:func:`aerostab.control.derivative_noise_std`).
        noise_std_with_quantiser_T_s: ``sqrt(σ_B² + q²/12)‖w‖``.
        residual_first_sample_T: (d,) the residual at the first sample on the worst axis.
        residual_gain_per_s: g. one_lsb_bias_T_s: ``q|g|``, the bias a one-LSB residual at the first sample leaves.
        dipole_angle_noise_free_deg: (d,) angle between the noise-free command and the ideal dipole (true Ḃ).
        dipole_angle_quantiles_deg: (d, 3) its 5, 50 and 95 % quantiles over the draws.
        delay_residual_below_lsb_s, delay_bias_below_noise_s, delay_bias_below_tenth_noise_s: closed-form delays
            (:mod:`aerostab.control.coil_coupling`).
        realisations: R.
    """

    delays_s: np.ndarray
    previous_dipole_A_m2: np.ndarray
    worst_axis: int
    field_rate_B: np.ndarray
    truncation_error_T_s: np.ndarray
    closed_form_bias_T_s: np.ndarray
    noise_free_error_T_s: np.ndarray
    mean_error_T_s: np.ndarray
    std_error_T_s: np.ndarray
    noise_std_T_s: float
    noise_std_with_quantiser_T_s: float
    residual_first_sample_T: np.ndarray
    residual_gain_per_s: float
    one_lsb_bias_T_s: float
    dipole_angle_noise_free_deg: np.ndarray
    dipole_angle_quantiles_deg: np.ndarray
    delay_residual_below_lsb_s: float
    delay_bias_below_noise_s: float
    delay_bias_below_tenth_noise_s: float
    realisations: int


@eqx.filter_jit
def _errors(magnetometer, controller, weights, tau, field_B, field_rate_B, previous, delays, keys, cycle):
    draws = jax.vmap(lambda key: jax.random.normal(jax.random.fold_in(key, cycle), (tau.size, 3)))(keys)
    return derivative_errors(magnetometer, controller, weights, tau, field_B, field_rate_B, previous, delays, draws)


def bdot_error_against_delay(
    readings: CycleReadings,
    *,
    cyclogram: Cyclogram,
    magnetometer: Magnetometer,
    controller: BdotController,
    keys,
    delays_s,
) -> DelayErrors:
    """The error of the last cycle's Ḃ estimate against the true Ḃ_B, had its measurement started Δd after
    the previous cycle's switch-off, for each of ``delays_s``.

    The measurement stays where :func:`readings_through_cycles` put it (the same true field at the same
    samples); only the age of the previous dipole's residual changes, so the delays differ by the bias
    alone. Draw r reads the noise ``normal(fold_in(keys[r], K − 1), (n, 3))`` at every delay (common random
    numbers), the draw of realisation r's last cycle in the loop: with ``keys[0]`` the readings' own key,
    draw 0 at the loop's Δd is the readings' estimate.

    Args:
        readings: from :func:`readings_through_cycles` (at least two cycles).
        cyclogram, magnetometer, controller: those of the readings.
        keys: (R,) sensor-noise keys, one per draw.
        delays_s: (d,) delays Δd [s] ≥ 0.
    """
    cycles = readings.dipole_A_m2.shape[0]
    if cycles < 2:
        raise ValueError("bdot_error_against_delay needs readings of at least two cycles (a previous dipole)")
    last = (readings.cycle_index == cycles - 1) & readings.in_measurement
    tau = cyclogram.sample_times_s()
    weights = cyclogram.derivative_weights()
    field_B = jnp.asarray(readings.field_B[last])
    true_rate = jnp.asarray(readings.bdot_true_T_s[-1])
    previous = jnp.asarray(readings.dipole_A_m2[-2])
    delays = jnp.asarray(delays_s, dtype=float)
    result = _errors(magnetometer, controller, weights, tau, field_B, true_rate, previous, delays, keys, cycles - 1)
    error = np.asarray(result["error"])
    noise = float(derivative_noise_std(tau, magnetometer.noise_std_T))
    gain = float(residual_gain_per_s(weights, tau, magnetometer.coil_decay_time_s))
    worst = int(np.argmax(np.abs(np.asarray(previous))))
    residual = magnetometer.coil_field_residual(tau[0] + delays[:, None], previous)  # at the first sample
    return DelayErrors(
        delays_s=np.asarray(delays),
        previous_dipole_A_m2=np.asarray(previous),
        worst_axis=worst,
        field_rate_B=np.asarray(true_rate),
        truncation_error_T_s=np.asarray(weights @ field_B - true_rate),
        closed_form_bias_T_s=np.asarray(coil_derivative_bias(magnetometer, weights, tau, delays, previous)),
        noise_free_error_T_s=np.asarray(result["noise_free_error"]),
        mean_error_T_s=error.mean(axis=1),
        std_error_T_s=error.std(axis=1, ddof=1),
        noise_std_T_s=noise,
        noise_std_with_quantiser_T_s=float(quantised_noise_std(magnetometer) * jnp.linalg.norm(weights)),
        residual_first_sample_T=np.abs(np.asarray(residual))[:, worst],
        residual_gain_per_s=gain,
        one_lsb_bias_T_s=float(magnetometer.resolution_T) * abs(gain),
        dipole_angle_noise_free_deg=np.asarray(result["noise_free_dipole_angle_deg"]),
        dipole_angle_quantiles_deg=np.quantile(np.asarray(result["dipole_angle_deg"]), [0.05, 0.5, 0.95], axis=1).T,
        delay_residual_below_lsb_s=delay_residual_below_s(magnetometer, previous),
        delay_bias_below_noise_s=delay_bias_below_s(magnetometer, weights, tau, previous, noise),
        delay_bias_below_tenth_noise_s=delay_bias_below_s(magnetometer, weights, tau, previous, 0.1 * noise),
        realisations=int(error.shape[1]),
    )
