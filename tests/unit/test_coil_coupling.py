"""The coils' residual in the B-dot measurement (aerostab.control.coil_coupling) against independent references.

- the bias in Ḃ of the decaying residual ``κ m e^{−(τ_i+Δd)/τ_d}``: the closed form
  ``κ m e^{−Δd/τ_d} Σ w_i e^{−τ_i/τ_d}`` against numpy.polyfit of the residual samples, and against the
  noise-free sensor on an exactly quadratic field (no fit truncation) through :func:`derivative_errors`;
- the noise part: Monte Carlo std of the estimate against ``σ‖w‖`` (:func:`derivative_noise_std`), which is itself
  checked against numpy's pseudo-inverse of the quadratic design matrix;
- Ḃ of a field turning in body axes at ω (the body's rotation): the LSQ estimate against the analytic
  ``−ω × B``, converging as Δm² at a fixed sample count;
- the closed-form delays: the residual is one LSB at τ_d ln(κm/q) (0.244 s at the defaults), the bias equals the
  noise at τ_d ln(κm|g|/(σ‖w‖)).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerostab.control import BdotController, Cyclogram, Magnetometer, derivative_noise_std
from aerostab.control.coil_coupling import (
    angle_between_deg,
    coil_derivative_bias,
    coil_field_in_cycle,
    coil_residual_at_samples,
    delay_bias_below_s,
    delay_residual_below_s,
    derivative_errors,
    residual_gain_per_s,
)

DIPOLE_A_M2 = np.array([0.1, -0.04, 0.007])
DELAYS_S = np.array([0.0, 0.05, 0.1, 0.2, 0.25, 0.3])


def polyfit_end_derivative(tau, samples):
    """numpy.polyfit (degree 2) per column, derivative at the last time."""
    a2, a1, _ = np.polyfit(tau, samples, 2)
    return a1 + 2.0 * a2 * tau[-1]


@pytest.mark.parametrize("dt_measure_s", [0.3, 1.5, 3.0])
def test_bias_closed_form_is_the_polyfit_derivative_of_the_residual(dt_measure_s):
    magnetometer = Magnetometer()
    cyclogram = Cyclogram(dt_measure_s, 0.1, 1.0)
    tau = np.asarray(cyclogram.sample_times_s())
    bias = np.asarray(coil_derivative_bias(magnetometer, cyclogram.derivative_weights(), tau, DELAYS_S, DIPOLE_A_M2))
    for k, delay in enumerate(DELAYS_S):
        # the residual the samples read, written out here from the model κ m exp(−t_off/τ_d)
        residual = 1.6e-3 * np.exp(-(tau[:, None] + delay) / 0.035) * DIPOLE_A_M2
        np.testing.assert_allclose(bias[k], polyfit_end_derivative(tau, residual), rtol=1e-9, atol=1e-18)
        direct = np.asarray(coil_residual_at_samples(magnetometer, tau, delay, DIPOLE_A_M2))
        np.testing.assert_allclose(direct, residual, rtol=1e-12)
    # the bias is exponential in the delay with τ_d, along the previous dipole
    np.testing.assert_allclose(bias[1:, 0] / bias[:-1, 0], np.exp(-np.diff(DELAYS_S) / 0.035), rtol=1e-12)


def test_noise_free_error_on_a_quadratic_field_is_the_closed_form_bias():
    magnetometer = Magnetometer()
    controller = BdotController(2.0e4)
    cyclogram = Cyclogram(1.5, 0.1, 1.0)
    tau = np.asarray(cyclogram.sample_times_s())
    b0, b1, b2 = np.array([20e-6, -5e-6, 30e-6]), np.array([3e-6, -1e-6, 2e-7]), np.array([-4e-7, 2e-7, 1e-7])
    field = b0 + b1 * tau[:, None] + b2 * tau[:, None] ** 2
    true_rate = b1 + 2.0 * b2 * tau[-1]
    draws = jax.random.normal(jax.random.key(0), (8, tau.size, 3))
    result = derivative_errors(
        magnetometer, controller, cyclogram.derivative_weights(), tau, field, true_rate, DIPOLE_A_M2, DELAYS_S, draws
    )
    closed = np.asarray(coil_derivative_bias(magnetometer, cyclogram.derivative_weights(), tau, DELAYS_S, DIPOLE_A_M2))
    np.testing.assert_allclose(np.asarray(result["noise_free_error"]), closed, rtol=1e-7, atol=1e-16)
    # the noise-free command against the ideal one: the angle of the two saturated dipoles
    ideal = controller.dipole_A_m2(true_rate)
    expected = [float(angle_between_deg(controller.dipole_A_m2(true_rate + b), ideal)) for b in closed]
    np.testing.assert_allclose(np.asarray(result["noise_free_dipole_angle_deg"]), expected, atol=1e-9)
    assert expected[0] > 10.0 and expected[-1] < 1.0  # at Δd = 0 the bias turns the command away


def test_noise_part_against_derivative_noise_std_and_the_pseudo_inverse():
    magnetometer = Magnetometer()
    cyclogram = Cyclogram(1.5, 0.1, 1.0)
    tau = np.asarray(cyclogram.sample_times_s())
    # independent: Ḃ(τ_n) = eᵀ(VᵀV)⁻¹Vᵀ B, e = (0, 1, 2τ_n), so ‖w‖ from numpy's pseudo-inverse
    vandermonde = np.stack([np.ones_like(tau), tau, tau**2], axis=1)
    weights = np.array([0.0, 1.0, 2.0 * tau[-1]]) @ np.linalg.pinv(vandermonde)
    sigma = 1500e-9
    assert float(derivative_noise_std(tau, sigma)) == pytest.approx(sigma * np.linalg.norm(weights), rel=1e-9)
    field = np.tile([20e-6, -5e-6, 30e-6], (tau.size, 1))
    realisations = 4000
    draws = jax.random.normal(jax.random.key(7), (realisations, tau.size, 3))
    result = derivative_errors(
        magnetometer,
        BdotController(2.0e4),
        cyclogram.derivative_weights(),
        tau,
        field,
        np.zeros(3),
        DIPOLE_A_M2,
        np.array([0.25, 1.0]),
        draws,
    )
    error = np.asarray(result["error"])
    # the std of a sample std from R normal draws is σ/√(2R) (1.1 % here); the quantiser adds q²/12 (0.04 %)
    np.testing.assert_allclose(error.std(axis=1, ddof=1), sigma * np.linalg.norm(weights), rtol=0.045)
    # the same draws at both delays: the errors differ by the bias difference alone
    closed = np.asarray(coil_derivative_bias(magnetometer, weights, tau, np.array([0.25, 1.0]), DIPOLE_A_M2))
    spread = (error[0] - error[1]).mean(axis=0) - (closed[0] - closed[1])
    assert np.all(np.abs(spread) < 4 * 150e-9 * np.linalg.norm(weights) / np.sqrt(realisations) + 1e-12)


@pytest.mark.parametrize("rate_deg_s", [10.0, 30.0])
def test_bdot_of_a_field_turning_in_body_axes(rate_deg_s):
    """B_B(τ) = R(−ωτ) B0 (a body turning at ω about ê = (1, 2, 2)/3): Ḃ_B = −ω × B_B; the estimate converges as Δm²."""
    omega = np.deg2rad(rate_deg_s) * np.array([1.0, 2.0, 2.0]) / 3.0
    b0 = np.array([20e-6, -12e-6, 35e-6])

    def field(tau):
        angle = -np.linalg.norm(omega) * tau
        axis = omega / np.linalg.norm(omega)
        # Rodrigues' formula, rotating b0 by `angle` about `axis`
        return (
            b0 * np.cos(angle)[:, None]
            + np.cross(axis, b0) * np.sin(angle)[:, None]
            + np.outer(1 - np.cos(angle), axis * (axis @ b0))
        )

    errors = []
    for dt_measure in (0.4, 0.2, 0.1):
        tau = np.linspace(0.0, dt_measure, 21)
        cyclogram = Cyclogram(dt_measure, 0.1, 1.0, sample_interval_s=dt_measure / 20, n_samples=21)
        samples = field(tau)
        estimate = np.asarray(cyclogram.derivative_weights()) @ samples
        analytic = -np.cross(omega, samples[-1])
        errors.append(np.linalg.norm(estimate - analytic) / np.linalg.norm(analytic))
    assert errors[-1] < 1e-3
    np.testing.assert_allclose(np.array(errors[:-1]) / np.array(errors[1:]), 4.0, rtol=0.05)


def test_closed_form_delays():
    magnetometer = Magnetometer()
    saturated = np.array([0.1, -0.1, 0.02])
    delay = delay_residual_below_s(magnetometer, saturated)
    assert delay == pytest.approx(0.035 * np.log(160e-6 / 150e-9), rel=1e-12)
    assert delay == pytest.approx(0.244, abs=5e-4)
    at = np.abs(np.asarray(magnetometer.coil_field_residual(delay, saturated)))
    assert np.max(at) == pytest.approx(150e-9, rel=1e-9)  # exactly one LSB on the saturated axes
    cyclogram = Cyclogram(1.5, 0.1, 1.0)
    tau, weights = cyclogram.sample_times_s(), cyclogram.derivative_weights()
    noise = float(derivative_noise_std(tau, 1500e-9))
    crossing = delay_bias_below_s(magnetometer, weights, tau, saturated, noise)
    bias = np.asarray(coil_derivative_bias(magnetometer, weights, tau, np.array([crossing]), saturated))
    assert np.max(np.abs(bias)) == pytest.approx(noise, rel=1e-9)
    gain = float(residual_gain_per_s(weights, tau, 0.035))
    assert float(np.max(np.abs(bias))) / gain == pytest.approx(
        float(np.max(np.abs(np.asarray(magnetometer.coil_field_residual(crossing, saturated))))), rel=1e-9
    )
    assert delay_residual_below_s(magnetometer, np.array([1e-5, 0.0, 0.0])) == 0.0  # 16 nT: below one LSB at once


def test_coil_field_through_a_cycle():
    magnetometer = Magnetometer()
    cyclogram = Cyclogram(0.5, 0.1, 0.4, 0.3)
    previous, held = np.array([0.1, 0.0, -0.05]), np.array([-0.02, 0.1, 0.0])
    tau = jnp.array([0.0, 0.3, 0.59, 0.6, 0.8, 0.999, 1.0, 1.1, 1.29])
    coil = np.asarray(coil_field_in_cycle(magnetometer, cyclogram, tau, previous, held))
    kappa, decay = 1.6e-3, 0.035
    expected = [kappa * previous * np.exp(-(t + 0.3) / decay) for t in (0.0, 0.3, 0.59)]
    expected += [kappa * held] * 3
    expected += [kappa * held * np.exp(-(t - 1.0) / decay) for t in (1.0, 1.1, 1.29)]
    np.testing.assert_allclose(coil, np.array(expected), rtol=1e-12, atol=1e-30)
