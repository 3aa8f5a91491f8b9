"""What the coils' own field does to the B-dot measurement: the residual after switch-off, the bias it leaves
in the derivative of B, and that bias against the derivative's noise (``docs/magnetometer-coupling.md``).

Sensor-level functions only (no motion): the true field at the samples comes from the caller
(:mod:`aerostab.magnetometer_readings` integrates the attitude). Everything is in body axes.

**The residual in a measurement.** The coils switch off at the end of the control interval of cycle
k − 1; the n samples of cycle k's measurement, at ``τ_i`` into the cycle, are taken ``τ_i + Δd``
after that (``Δd`` the delay). The coils' field at the sensor then is (the model of
:meth:`aerostab.control.Magnetometer.coil_field_residual`, ``f = 1`` while on)

    ``r_i = κ·m_{k−1}·exp(−(τ_i + Δd)/τ_d)``        (κ [T/(A·m²)], τ_d [s], m_{k−1} the held dipole [A·m²]).

**The bias it leaves in Ḃ.** The estimate is linear in the samples, ``Ḃ = Σ_i w_i B̃_i`` with the
weights of the least-squares quadratic (:func:`aerostab.control.lsq_quadratic_derivative_weights`),
so a noise-free, unquantised reading gives the bias

    ``β(Δd) = Σ_i w_i r_i = κ·m_{k−1}·e^{−Δd/τ_d}·g``,   ``g = Σ_i w_i e^{−τ_i/τ_d}`` [1/s]

(:func:`residual_gain_per_s`), the same for every axis and exponential in Δd. The noise of the
estimate is ``σ_B·‖w‖₂`` per axis (:func:`aerostab.control.derivative_noise_std`); with the
quantiser dithered by that noise (σ_B = 10 LSB) it adds ``q²/12`` to the variance (0.04 % at the
defaults). Two delays follow in closed form, for the axis with the largest ``|m_{k−1}|``:

- the residual at the first sample falls below one LSB q at ``Δd = τ_d·ln(κ|m|/q)``
  (:func:`delay_residual_below_s`; 0.244 s for the saturated 0.1 A·m² and the paper's sensor);
- the bias falls below the noise at ``Δd = τ_d·ln(κ|m||g|/(σ_B‖w‖))`` (:func:`delay_bias_below_s`).

A residual of one LSB at the first sample leaves the bias ``q·|g|``: the derivative's share of one
LSB, below which the bias is smaller than anything the sensor resolves (``bias < q|g|`` exactly when
the first residual is below q).
"""

import jax
import jax.numpy as jnp
import numpy as np

from aerostab.control.magnetometer import Magnetometer
from aerostab.rotations import safe_arccos, safe_norm


def residual_gain_per_s(weights, sample_times_s, decay_time_s):
    """``g = Σ_i w_i exp(−τ_i/τ_d)`` [1/s]: the bias in Ḃ per tesla of coil residual at τ = 0.

    Args:
        weights: LSQ derivative weights w (n,) [1/s].
        sample_times_s: the samples' times τ_i (n,) [s] from the start of the measurement.
        decay_time_s: τ_d [s].
    """
    return jnp.asarray(weights, dtype=float) @ jnp.exp(-jnp.asarray(sample_times_s, dtype=float) / decay_time_s)


def coil_residual_at_samples(magnetometer: Magnetometer, sample_times_s, delay_s, previous_dipole_A_m2):
    """The coils' field at the sensor at the samples, ``κ·m·exp(−(τ_i + Δd)/τ_d)`` (n, 3) [T]."""
    tau = jnp.asarray(sample_times_s, dtype=float)
    return jax.vmap(lambda t: magnetometer.coil_field_residual(t + delay_s, previous_dipole_A_m2))(tau)


def coil_derivative_bias(magnetometer: Magnetometer, weights, sample_times_s, delays_s, previous_dipole_A_m2):
    """Closed-form bias of Ḃ from the residual, ``κ·m·e^{−Δd/τ_d}·g`` (..., 3) [T/s] for delays Δd (...) [s]."""
    gain = residual_gain_per_s(weights, sample_times_s, magnetometer.coil_decay_time_s)
    decay = jnp.exp(-jnp.asarray(delays_s, dtype=float) / magnetometer.coil_decay_time_s)
    dipole = jnp.asarray(previous_dipole_A_m2, dtype=float)
    return magnetometer.coil_coupling_T_per_A_m2 * gain * decay[..., None] * dipole


def quantised_noise_std(magnetometer: Magnetometer):
    """Per-sample std [T] of noise plus a dithered quantiser, ``sqrt(σ_B² + q²/12)``."""
    return jnp.sqrt(magnetometer.noise_std_T**2 + magnetometer.resolution_T**2 / 12.0)


def delay_residual_below_s(magnetometer: Magnetometer, dipole_A_m2, level_T=None) -> float:
    """Delay [s] after which the residual of ``dipole_A_m2`` (largest axis) at the first sample is below
    ``level_T`` (default one LSB): ``τ_d·ln(κ|m|_∞/level)``, 0 when it starts below."""
    level = float(magnetometer.resolution_T) if level_T is None else float(level_T)
    start = float(magnetometer.coil_coupling_T_per_A_m2) * float(np.max(np.abs(np.asarray(dipole_A_m2))))
    if start <= level:
        return 0.0
    return float(magnetometer.coil_decay_time_s) * float(np.log(start / level))


def delay_bias_below_s(magnetometer: Magnetometer, weights, sample_times_s, dipole_A_m2, level_T_per_s) -> float:
    """Delay [s] after which the closed-form bias (largest axis) is below ``level_T_per_s``:
    ``τ_d·ln(κ|m|_∞|g|/level)``, 0 when it starts below."""
    gain = abs(float(residual_gain_per_s(weights, sample_times_s, magnetometer.coil_decay_time_s)))
    start = float(magnetometer.coil_coupling_T_per_A_m2) * float(np.max(np.abs(np.asarray(dipole_A_m2)))) * gain
    if start <= level_T_per_s:
        return 0.0
    return float(magnetometer.coil_decay_time_s) * float(np.log(start / level_T_per_s))


def angle_between_deg(a, b):
    """Angle [°] between vectors along the last axis (0 where either is zero)."""
    a, b = jnp.asarray(a, dtype=float), jnp.asarray(b, dtype=float)
    cosine = jnp.sum(a * b, axis=-1) / (safe_norm(a) * safe_norm(b))
    return jnp.degrees(safe_arccos(jnp.clip(cosine, -1.0, 1.0)))


def derivative_errors(
    magnetometer: Magnetometer,
    controller,
    weights,
    sample_times_s,
    field_B,
    field_rate_B,
    previous_dipole_A_m2,
    delays_s,
    standard_normals,
):
    """The measured Ḃ against the true one, delay by delay, over noise draws (common to every delay).

    Reading i of draw r at delay Δd is ``magnetometer.measure_drawn(ν_ri, B_i, r_i(Δd))`` (noise,
    clipping, quantisation; :func:`coil_residual_at_samples`), the estimate ``Σ_i w_i B̃_i``.

    Args:
        magnetometer, controller: the sensor and the B-dot law (for the dipoles).
        weights, sample_times_s: w (n,) [1/s] and τ_i (n,) [s] of the measurement.
        field_B: the true field at the samples (n, 3) [T], body axes.
        field_rate_B: the true Ḃ_B at the last sample (3,) [T/s].
        previous_dipole_A_m2: the dipole held in the previous control interval (3,) [A·m²].
        delays_s: the delays Δd (d,) [s].
        standard_normals: noise draws ν (R, n, 3).

    Returns:
        dict of arrays: ``error`` (d, R, 3) estimate − true [T/s]; ``noise_free_error`` (d, 3) the same
        with no noise and no quantisation (fit truncation + coil bias); ``dipole_angle_deg`` (d, R) between
        the commanded dipole and the one the true Ḃ commands; ``noise_free_dipole_angle_deg`` (d,).
    """
    weights = jnp.asarray(weights, dtype=float)
    field_B = jnp.asarray(field_B, dtype=float)
    ideal_dipole = controller.dipole_A_m2(field_rate_B)
    exact = magnetometer.ideal()

    def at_delay(delay):
        residual = coil_residual_at_samples(magnetometer, sample_times_s, delay, previous_dipole_A_m2)
        readings = jax.vmap(lambda nu: magnetometer.measure_drawn(nu, field_B, residual))(standard_normals)
        estimate = jnp.einsum("i,rij->rj", weights, readings)
        noise_free = weights @ exact.measure_drawn(None, field_B, residual)
        dipoles = jax.vmap(controller.dipole_A_m2)(estimate)
        return (
            estimate - field_rate_B,
            noise_free - field_rate_B,
            angle_between_deg(dipoles, ideal_dipole),
            angle_between_deg(controller.dipole_A_m2(noise_free), ideal_dipole),
        )

    error, noise_free_error, angle, noise_free_angle = jax.lax.map(at_delay, jnp.asarray(delays_s, dtype=float))
    return dict(
        error=error,
        noise_free_error=noise_free_error,
        dipole_angle_deg=angle,
        noise_free_dipole_angle_deg=noise_free_angle,
    )


def coil_field_in_cycle(magnetometer: Magnetometer, cyclogram, time_in_cycle_s, previous_dipole_A_m2, held_dipole_A_m2):
    """The coils' field at the sensor (..., 3) [T] at ``time_in_cycle_s`` (...) [s] of a cycle that holds
    ``held_dipole_A_m2`` in its control interval, the previous cycle having held ``previous_dipole_A_m2``.

    Before the coils switch on (measure, compute) it is the previous dipole's residual, switched off
    ``τ + Δd`` before; from switch-on to switch-off ``κ·m`` (f = 1); in the delay the held dipole's
    residual, switched off ``τ − (Δm + Δc + Δctr)`` before (:meth:`Magnetometer.coil_field_residual`).
    """
    tau = jnp.asarray(time_in_cycle_s, dtype=float)
    on_or_after = tau >= cyclogram.control_start_in_cycle_s
    t_off = jnp.where(on_or_after, tau - cyclogram.control_end_in_cycle_s, tau + cyclogram.dt_delay_s)
    dipole = jnp.where(
        on_or_after[..., None], jnp.asarray(held_dipole_A_m2, dtype=float), jnp.asarray(previous_dipole_A_m2, float)
    )
    return magnetometer.coil_field_residual(t_off[..., None], dipole)
