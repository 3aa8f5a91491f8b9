"""The B-dot building blocks (docs/models.md#magnetic-control) against independent references.

- LSQ quadratic derivative: exact derivative of quadratics; numpy.polyfit on the same samples;
  for a sinusoid, the continuous-limit bias in closed form (Legendre projection, spherical
  Bessel functions) and the leading-order (ω·Δm)² law; noise gain σ·‖w‖ against Monte Carlo
  and numpy.polyfit on the same noisy samples.
- B-dot law (24), (25), its current limit, and its sign: for a field rotating in body axes
  because the body rotates, ``Ḃ_B = −ω × B_B`` and ``m = −kḂ`` give ``(m × B)·ω ≤ 0``.
- Cyclogram phases and validation.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerostab.control import (
    COMPUTE,
    CONTROL,
    DELAY,
    MEASURE,
    BdotController,
    Cyclogram,
    derivative_noise_std,
    lsq_quadratic_derivative,
    lsq_quadratic_derivative_weights,
)

SIGMA_B_T = 1500e-9
SAMPLE_INTERVAL_S = 0.01
RATES_DEG_S = (10.0, 50.0, 90.0)
MEASURE_INTERVALS_S = (0.05, 0.1, 0.2, 0.3, 0.5, 1.0)


def polyfit_end_derivative(tau, samples):
    """Independent reference: numpy.polyfit (degree 2) per column, derivative at the last time."""
    coefficients = np.polyfit(tau, samples, 2)  # (3, columns): a2, a1, a0
    return coefficients[1] + 2.0 * coefficients[0] * tau[-1]


def uniform_times(dt_measure_s, sample_interval_s=SAMPLE_INTERVAL_S):
    return np.asarray(Cyclogram(dt_measure_s, 0.05, 0.5, sample_interval_s=sample_interval_s).sample_times_s())


def spherical_j1(a):
    return np.sin(a) / a**2 - np.cos(a) / a


def spherical_j2(a):
    return (3.0 / a**2 - 1.0) * np.sin(a) / a - 3.0 * np.cos(a) / a**2


def continuous_sinusoid_estimate(omega, phase, dt_measure):
    """Continuous-limit (n → ∞, uniform samples) LSQ-quadratic Ḃ at τ = Δm of sin(ωτ + φ).

    With x = 2τ/Δm − 1 ∈ [−1, 1], g(x) = sin(a x + β), a = ωΔm/2, β = a + φ. The L² projection on
    P0, P1, P2 has derivative at x = 1: (3/2)⟨g,P1⟩ + (15/2)⟨g,P2⟩ (P_k'(1) = k(k+1)/2), and
    ∫ e^{iax} P_k dx = 2 i^k j_k(a) gives ⟨g,P1⟩ = 2 j1(a) cos β, ⟨g,P2⟩ = −2 j2(a) sin β.
    """
    a = 0.5 * omega * dt_measure
    beta = a + phase
    return (2.0 / dt_measure) * (3.0 * spherical_j1(a) * np.cos(beta) - 15.0 * spherical_j2(a) * np.sin(beta))


# ------------------------------------------------------------------------------------ estimator


def test_exact_on_quadratics_nonuniform_times():
    rng = np.random.default_rng(1)
    for n in (3, 3, 4, 7, 7, 16, 33, 33):
        tau = np.sort(rng.uniform(0.0, 0.4, n))
        a0, a1, a2 = rng.normal(0.0, 3e-5, (3, 3)), rng.normal(0.0, 5e-5, 3), rng.normal(0.0, 1e-4, 3)
        samples = a0[0] + a1 * tau[:, None] + a2 * tau[:, None] ** 2
        exact = a1 + 2.0 * a2 * tau[-1]
        estimate = np.asarray(lsq_quadratic_derivative(tau, samples))
        np.testing.assert_allclose(estimate, exact, rtol=1e-12, atol=1e-12 * np.max(np.abs(exact)))


def test_weight_moments_and_translation_invariance():
    tau = uniform_times(0.2)
    weights = np.asarray(lsq_quadratic_derivative_weights(tau))
    # exact on 1, τ, τ²: Σw = 0, Σwτ = 1, Σwτ² = 2τ_n
    np.testing.assert_allclose([weights.sum(), weights @ tau, weights @ tau**2], [0.0, 1.0, 2 * tau[-1]], atol=1e-12)
    # centring makes absolute times (mission time ~1e4 s) as good as cycle-relative ones
    shifted = np.asarray(lsq_quadratic_derivative_weights(tau + 1.0e4))
    np.testing.assert_allclose(shifted, weights, rtol=1e-8, atol=1e-8 * np.max(np.abs(weights)))


def test_matches_numpy_polyfit_on_random_samples():
    rng = np.random.default_rng(2)
    tau = np.sort(rng.uniform(0.0, 0.3, 17))
    samples = rng.normal(0.0, 3e-5, (17, 3))
    np.testing.assert_allclose(
        np.asarray(lsq_quadratic_derivative(tau, samples)), polyfit_end_derivative(tau, samples), rtol=1e-10
    )


def test_too_few_samples_rejected():
    with pytest.raises(ValueError, match="n >= 3"):
        lsq_quadratic_derivative_weights(np.array([0.0, 0.1]))


@pytest.mark.parametrize("rate_deg_s", RATES_DEG_S)
def test_sinusoid_bias_against_polyfit_and_leading_order(rate_deg_s):
    """Bias of Ḃ for B = B0 sin(ωt + φ) at the sensor's 100 Hz sampling, growing like (ω·Δm)²."""
    omega = np.deg2rad(rate_deg_s)
    amplitude = 30e-6
    relative_bias = []
    for dt_measure in MEASURE_INTERVALS_S:
        tau = uniform_times(dt_measure)
        weights = np.asarray(lsq_quadratic_derivative_weights(tau))
        # bias(φ) = Im(e^{iφ} E): the amplitude |E| from φ = 0 and φ = π/2 (sin and cos signals)
        signals = amplitude * np.stack([np.sin(omega * tau), np.cos(omega * tau)], axis=1)
        exact = amplitude * omega * np.array([np.cos(omega * tau[-1]), -np.sin(omega * tau[-1])])
        ours = weights @ signals
        reference = polyfit_end_derivative(tau, signals)
        np.testing.assert_allclose(ours, reference, rtol=1e-9, atol=1e-9 * amplitude * omega)
        bias_amplitude = np.hypot(*(reference - exact)) / (amplitude * omega)
        # leading order: B''' = −ω² Ḃ, so bias/|Ḃ|max → ω² |Σ w_i (τ_i − τ_n)³| / 6, from polyfit of a cubic
        cubic_moment = polyfit_end_derivative(tau, (tau - tau[-1])[:, None] ** 3)[0]
        leading = omega**2 * abs(cubic_moment) / 6.0
        if omega * dt_measure < 0.3:
            assert bias_amplitude == pytest.approx(leading, rel=(omega * dt_measure) ** 2)
        relative_bias.append(bias_amplitude)
    relative_bias = np.array(relative_bias)
    print(f"\n{rate_deg_s:.0f} deg/s: relative bias of Ḃ vs Δm {MEASURE_INTERVALS_S}: {np.round(relative_bias, 5)}")
    assert np.all(np.diff(relative_bias) > 0.0)
    # the constant of the (ωΔm)² law in the continuous limit is 0.1 (0.4 a², a = ωΔm/2)
    assert relative_bias[0] == pytest.approx(0.1 * (omega * MEASURE_INTERVALS_S[0]) ** 2, rel=0.4)


@pytest.mark.parametrize("rate_deg_s", RATES_DEG_S)
@pytest.mark.parametrize("dt_measure", (0.2, 1.0))
def test_sinusoid_bias_continuous_limit(rate_deg_s, dt_measure):
    """Dense sampling (n = 2001) tends to the closed-form Legendre/Bessel estimate, error O(1/n)."""
    omega, n = np.deg2rad(rate_deg_s), 2001
    tau = np.linspace(0.0, dt_measure, n)
    weights = np.asarray(lsq_quadratic_derivative_weights(tau))
    for phase in (0.0, 0.7, 2.0):
        exact = omega * np.cos(omega * dt_measure + phase)
        bias = weights @ np.sin(omega * tau + phase) - exact
        closed_form_bias = continuous_sinusoid_estimate(omega, phase, dt_measure) - exact
        assert bias == pytest.approx(closed_form_bias, rel=3.0 / n, abs=1e-12)


def test_noise_gain_against_monte_carlo_and_polyfit():
    """σ = 1500 nT white noise: std of Ḃ = σ‖w‖ (closed form), and the same numbers as polyfit."""
    draws = 20000
    key = jax.random.fold_in(jax.random.key(7), 1)
    gains = []
    for dt_measure in (0.1, 0.3):
        tau = uniform_times(dt_measure)
        noise = SIGMA_B_T * np.asarray(jax.random.normal(jax.random.fold_in(key, len(tau)), (len(tau), draws)))
        estimates = np.asarray(lsq_quadratic_derivative(tau, noise))
        np.testing.assert_allclose(
            estimates, polyfit_end_derivative(tau, noise), rtol=1e-8, atol=1e-10 * np.std(estimates)
        )
        closed_form = float(derivative_noise_std(tau, SIGMA_B_T))
        assert np.std(estimates) == pytest.approx(closed_form, rel=4.0 / np.sqrt(2 * draws))
        assert abs(np.mean(estimates)) < 4.0 * closed_form / np.sqrt(draws)
        gains.append(closed_form)
    assert gains[1] < gains[0]


def test_noise_gain_decreases_with_measurement_interval():
    """At the fixed 100 Hz sampling the noise std falls roughly like Δm^(−3/2); the bias rises like Δm²."""
    stds = np.array([float(derivative_noise_std(uniform_times(dt), SIGMA_B_T)) for dt in MEASURE_INTERVALS_S])
    print(f"\nnoise std of Ḃ [μT/s] vs Δm {MEASURE_INTERVALS_S}: {np.round(stds * 1e6, 3)}")
    assert np.all(np.diff(stds) < 0.0)
    slope = np.polyfit(np.log(MEASURE_INTERVALS_S[2:]), np.log(stds[2:]), 1)[0]
    assert slope == pytest.approx(-1.5, abs=0.1)
    # at fixed n the gain scales exactly like 1/Δm
    tau = np.linspace(0.0, 0.2, 11)
    assert float(derivative_noise_std(2.0 * tau, 1.0)) == pytest.approx(0.5 * float(derivative_noise_std(tau, 1.0)))


def test_estimator_compiles_once_and_is_differentiable_in_dt_measure():
    @eqx.debug.assert_max_traces(max_traces=1)
    def estimate(dt_measure, samples):
        cyclogram = Cyclogram(dt_measure, 0.05, 0.5, n_samples=21)
        return cyclogram.derivative_weights() @ samples

    jitted = jax.jit(estimate)
    rng = np.random.default_rng(3)
    for dt in (0.2, 0.25, 0.3):
        jitted(jnp.asarray(dt), jnp.asarray(rng.normal(size=(21, 3))))
    # d/dΔm of the estimate on a fixed signal B(τ) = sin(ωτ): central finite differences
    omega = np.deg2rad(50.0)

    def on_signal(dt_measure):
        tau = Cyclogram(dt_measure, 0.05, 0.5, n_samples=21).sample_times_s()
        return lsq_quadratic_derivative(tau, jnp.stack([jnp.sin(omega * tau)] * 3, axis=1))[0]

    step = 1e-6
    finite_difference = (on_signal(0.25 + step) - on_signal(0.25 - step)) / (2 * step)
    assert float(jax.grad(on_signal)(0.25)) == pytest.approx(float(finite_difference), rel=1e-6)


# ------------------------------------------------------------------------------------ controller


def test_bdot_law_and_current():
    controller = BdotController(gain_A_m2_s_per_T=2000.0)
    Bdot = np.array([3e-6, -1e-5, 2e-5])
    np.testing.assert_allclose(np.asarray(controller.dipole_A_m2(Bdot)), -2000.0 * Bdot, rtol=1e-14)
    np.testing.assert_allclose(np.asarray(controller.current_A(Bdot)), -(2000.0 / 0.5) * Bdot, rtol=1e-14)
    assert float(controller.dipole_limit_A_m2) == pytest.approx(0.1)


@pytest.mark.parametrize("saturation", ("clip", "tanh"))
def test_current_limit(saturation):
    controller = BdotController(gain_A_m2_s_per_T=1e5, saturation=saturation)
    Bdot = np.array([1e-4, -1e-4, 1e-9])  # unsaturated command ±20 A on x, y
    current = np.asarray(controller.current_A(Bdot))
    assert np.all(np.abs(current) <= 0.2)
    np.testing.assert_allclose(np.abs(current[:2]), 0.2, rtol=1e-12)
    assert np.all(np.sign(current) == -np.sign(Bdot))
    np.testing.assert_allclose(np.asarray(controller.dipole_A_m2(Bdot)), 0.5 * current, rtol=1e-14)
    # small commands pass (tanh to first order)
    small = np.array([1e-8, -2e-8, 3e-8])
    np.testing.assert_allclose(np.asarray(controller.dipole_A_m2(small)), -1e5 * small, rtol=1e-3)
    # per-axis limits
    per_axis = BdotController(gain_A_m2_s_per_T=1e5, current_limit_A=[0.1, 0.2, 0.3], saturation=saturation)
    np.testing.assert_allclose(np.abs(np.asarray(per_axis.current_A(np.full(3, 1e-3)))), [0.1, 0.2, 0.3], rtol=1e-12)


def test_gain_gradient_smooth_saturation():
    Bdot = jnp.array([1e-5, -2e-5, 4e-6])

    def dipole_x(gain):
        return BdotController(gain_A_m2_s_per_T=gain, saturation="tanh").dipole_A_m2(Bdot)[1]

    step = 1.0
    finite_difference = (dipole_x(5000.0 + step) - dipole_x(5000.0 - step)) / (2 * step)
    gradient = jax.grad(dipole_x)(5000.0)
    assert float(gradient) == pytest.approx(float(finite_difference), rel=1e-7)
    assert float(gradient) > 0.0


def skew(vector):
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@pytest.mark.parametrize("saturation", ("clip", "tanh"))
def test_bdot_removes_rotational_energy(saturation):
    """Ḃ_B = −ω × B_B for a constant inertial field; the torque m × B then does power (m × B)·ω ≤ 0."""
    rng = np.random.default_rng(4)
    omega = rng.normal(0.0, np.deg2rad(30.0), (2000, 3))
    B = rng.normal(0.0, 30e-6, (2000, 3))
    Bdot = -np.cross(omega, B)
    controller = BdotController(gain_A_m2_s_per_T=3e4, saturation=saturation)  # saturates often
    dipole = np.asarray(jax.vmap(controller.dipole_A_m2)(Bdot))
    power = np.einsum("ij,ij->i", np.cross(dipole, B), omega)
    assert np.mean(np.any(np.abs(dipole) > 0.9 * 0.1, axis=1)) > 0.2  # the limit matters
    assert np.all(power <= 1e-30)
    assert np.mean(power < 0.0) > 0.99
    # unsaturated: exactly −k |ω × B|²
    free = BdotController(gain_A_m2_s_per_T=10.0)
    free_power = np.einsum("ij,ij->i", np.cross(np.asarray(jax.vmap(free.dipole_A_m2)(Bdot)), B), omega)
    np.testing.assert_allclose(free_power, -10.0 * np.sum(np.cross(omega, B) ** 2, axis=1), rtol=1e-12)


def test_estimated_bdot_on_rotating_body_damps():
    """Samples of B_B(τ) = exp(−[ω×]τ) B_B(0) through the estimator: m from the fit still removes energy."""
    rng = np.random.default_rng(5)
    cyclogram = Cyclogram(0.2, 0.05, 0.5)
    tau = np.asarray(cyclogram.sample_times_s())
    controller = BdotController(gain_A_m2_s_per_T=3e3)
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rate = np.deg2rad(rng.uniform(10.0, 90.0))
        omega = rate * axis
        B0 = rng.normal(0.0, 30e-6, 3)
        # Rodrigues: rotation by −rate·τ about the axis (the field seen from the rotating body)
        samples = []
        for time in tau:
            angle = -rate * time
            K = skew(axis)
            rotation = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K
            samples.append(rotation @ B0)
        samples = np.array(samples)
        B_end = samples[-1]
        exact = -np.cross(omega, B_end)
        estimate = np.asarray(lsq_quadratic_derivative(tau, samples))
        np.testing.assert_allclose(estimate, exact, atol=0.02 * np.linalg.norm(exact))
        dipole = np.asarray(controller.dipole_from_samples(cyclogram.derivative_weights(), samples))
        assert np.dot(np.cross(dipole, B_end), omega) < 0.0


# ------------------------------------------------------------------------------------ cyclogram


def test_cyclogram_phases():
    cyclogram = Cyclogram(0.2, 0.05, 0.5, 0.25)
    assert cyclogram.n_samples == 21
    assert float(cyclogram.period_s) == pytest.approx(1.0)
    cases = [
        (0.0, MEASURE, 0),
        (0.1999, MEASURE, 0),
        (0.2, COMPUTE, 0),
        (0.2499, COMPUTE, 0),
        (0.25, CONTROL, 0),
        (0.7499, CONTROL, 0),
        (0.75, DELAY, 0),
        (0.9999, DELAY, 0),
        (1.0, MEASURE, 1),
        (3.22, COMPUTE, 3),
        (1000.6, CONTROL, 1000),
        (1000.8, DELAY, 1000),
    ]
    times = jnp.array([case[0] for case in cases])
    where = jax.jit(jax.vmap(cyclogram.phase))(times)
    np.testing.assert_array_equal(np.asarray(where.phase), [case[1] for case in cases])
    np.testing.assert_array_equal(np.asarray(where.cycle_index), [case[2] for case in cases])
    np.testing.assert_allclose(np.asarray(where.cycle_start_s), [float(case[2]) for case in cases], atol=1e-12)
    np.testing.assert_allclose(np.asarray(where.time_in_cycle_s), [case[0] - case[2] for case in cases], atol=1e-9)
    control = np.asarray(jax.vmap(cyclogram.control_indicator)(times))
    np.testing.assert_array_equal(control, [float(case[1] == CONTROL) for case in cases])
    smooth = np.asarray(jax.vmap(lambda t: cyclogram.control_indicator(t, 1e-4))(times))
    in_cycle = np.asarray(where.time_in_cycle_s)
    away = np.minimum(np.abs(in_cycle - 0.25), np.abs(in_cycle - 0.75)) > 1e-3  # > 10 widths from a switch
    np.testing.assert_allclose(smooth[away], control[away], atol=1e-3)
    assert float(cyclogram.control_indicator(0.25, 1e-4)) == pytest.approx(0.5)
    # time since switch-off: +Δd at cycle start, negative while on, 0 at switch-off
    since = np.asarray(jax.vmap(cyclogram.time_since_switch_off_s)(jnp.array([1.0, 1.1, 1.5, 1.75, 1.9])))
    np.testing.assert_allclose(since, [0.25, 0.35, -0.25, 0.0, 0.15], atol=1e-9)


def test_cyclogram_sample_times_and_counts():
    assert Cyclogram(0.3, 0.05, 0.5).n_samples == 31
    assert Cyclogram(0.305, 0.05, 0.5).n_samples == 31
    assert Cyclogram(0.3, 0.05, 0.5, sample_interval_s=0.1).n_samples == 4
    tau = np.asarray(Cyclogram(0.305, 0.05, 0.5).sample_times_s())
    assert tau[0] == 0.0 and tau[-1] == pytest.approx(0.305)
    assert np.min(np.diff(tau)) >= 0.01


def test_cyclogram_validation():
    with pytest.raises(ValueError, match="minimum delay 0.25 s"):
        Cyclogram(0.2, 0.05, 0.5, 0.2)
    Cyclogram(0.2, 0.05, 0.5, 0.25)  # the limit itself is allowed
    for bad in ((0.0, 0.05, 0.5), (0.2, -0.05, 0.5), (0.2, 0.05, 0.0), (0.2, 0.05, np.nan)):
        with pytest.raises(ValueError, match="finite positive"):
            Cyclogram(*bad)
    with pytest.raises(ValueError, match="at least 3"):
        Cyclogram(0.015, 0.05, 0.5)
    with pytest.raises(ValueError, match="closer than"):
        Cyclogram(0.1, 0.05, 0.5, n_samples=30)
    with pytest.raises(ValueError, match="saturation"):
        BdotController(gain_A_m2_s_per_T=1.0, saturation="hard")
    with pytest.raises(ValueError, match="coil_area_m2"):
        BdotController(gain_A_m2_s_per_T=1.0, coil_area_m2=0.0)
