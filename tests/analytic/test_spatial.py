"""Spatial laws (13)-(16) against the spatial integrator (docs/models.md#analytic-laws).

Model: SamSat-QB50 (J_y = J_z) with the sinusoidal aerodynamic torque (7) only
(``SinusoidalAerodynamicTorque(m_nk)``), no co-rotation, no decay, inertial initial rates.

The analytic solution is that of a Lagrange top whose "vertical" — the flow direction — is
fixed in inertial space, while in orbit it turns at ω_orb. Two set-ups:

- *isolated*: the same spacecraft and dynamic pressure (q = 0.03 Pa, ω_a = 0.095 rad/s) on an
  orbit whose gravitational parameter is scaled by 1e-8 (ω_orb = 1.2e-7 rad/s, the flow turns
  by 2e-5 rad over the run): the laws are then exact up to the integrator. Measured, h = 0.15 s,
  200 s (≈ 6 periods): max |Δcos α| ≤ 2.7e-7 for α_max ≤ 20° and 2.0e-6 for the 61° case
  (tolerance 5e-6); ω from the α maxima within 2e-7 of πβ/K. (15), (16) are small-α forms:
  measured relative errors of ω 0.94 %, 0.24 %, 0.059 % at α_max = 20°, 10°, 5° (≈ 0.077 α_max²,
  α in rad), of λ 0.96 %, 0.24 %, 0.060 % (reverse precession; 0.84 % for direct at 10°).
- *physical*: Earth's μ, GOST 4401-81 at 130 km (q = 0.30 Pa, ω_a/ω_orb ≈ 250): over three
  periods the flow turns by ≈ 0.04 rad and (13) holds to 7.4e-4 in cos α (tolerance 2e-3);
  at 200 km (ω_a/ω_orb ≈ 40) the same comparison gives 7e-3 over 8 periods.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import aerostab as A
from aerostab import analytic as an
from aerostab.constants import EARTH_MU_M3_S2
from aerostab.dynamics import environment_at
from aerostab.environment import CircularOrbit, Environment, EnvironmentSample, ExponentialAtmosphere
from aerostab.torques import SinusoidalAerodynamicTorque

SPACECRAFT = A.spacecraft_from_preset("samsat-qb50")
INERTIA_RATIO_X = 0.0033 / 0.012
M_NK = float(an.fit_coefficient_m_nk(3.0))
HORIZON_S, STEP_S = 200.0, 0.15
DENSE_DT = 0.01
#: (label, α0 [rad], inertial body rates [rad/s]); φ0 = −90° so G = R cos α0 − ω_y sin α0
CASES = [
    ("reverse-20deg", np.deg2rad(20.0), (0.05, 0.01, -0.004)),
    ("reverse-10deg", np.deg2rad(10.0), (0.05, 0.005, -0.002)),
    ("reverse-5deg", np.deg2rad(5.0), (0.05, 0.0025, -0.001)),
    ("direct-10deg", np.deg2rad(10.0), (0.05, -0.01, 0.004)),
    ("large-amplitude", 1.0, (0.03, 0.08, 0.02)),
]


def sinusoidal_model(orbit, atmosphere):
    return A.AttitudeModel(SPACECRAFT, Environment(orbit, atmosphere), (SinusoidalAerodynamicTorque(M_NK),))


def isolated_model():
    mu = EARTH_MU_M3_S2 * 1e-8
    orbit = CircularOrbit(330e3, 0.9, 0.3, corotation=False, mu_m3_s2=mu)
    speed = float(orbit.speed(orbit.altitude_m))
    rho = 2 * 0.03 / speed**2
    return sinusoidal_model(orbit, ExponentialAtmosphere(jnp.asarray(rho), jnp.asarray(330e3), jnp.asarray(50e3)))


def initial_conditions(model, y0):
    """m0, R, G, α0, α̇0 of a state (the analytic inputs), from the engine's environment sample."""
    _, env = environment_at(model, y0)
    m0 = float(an.moment_coefficient_m0(0.055, 2.2, 0.01, 0.012, env.dynamic_pressure_Pa))
    alpha0, phi0 = A.angle_of_attack_and_spin(model, y0)
    R, G = an.momentum_projections(INERTIA_RATIO_X, y0[4:7], alpha0, phi0)
    return m0, float(R), float(G), float(alpha0), float(an.alpha_rate(y0[4:7], phi0))


@eqx.filter_jit
def simulate_batch(model, y0s, horizon_s, step_s):
    return jax.vmap(lambda y: A.simulate(model, y, horizon_s, A.Integrator(step_s=step_s), keep_history=True))(y0s)


def dense_angles(model, result, index, times):
    states = A.interpolate_history(
        result.history_t_s[index], result.history_state[index], result.history_rate[index], times
    )
    alpha, phi = jax.jit(jax.vmap(lambda y: A.angle_of_attack_and_spin(model, y)))(jnp.asarray(states))
    return np.asarray(alpha), np.asarray(phi), states


def maxima_times(times, values):
    """Times of the local maxima of a sampled smooth signal (parabola through the three points)."""
    i = np.where((values[1:-1] > values[:-2]) & (values[1:-1] >= values[2:]))[0] + 1
    left, mid, right = values[i - 1], values[i], values[i + 1]
    offset = 0.5 * (left - right) / (left - 2 * mid + right)
    return times[i] + offset * (times[1] - times[0])


@pytest.fixture(scope="module")
def isolated_runs():
    model = isolated_model()
    y0s = jnp.stack(
        [A.initial_state(model, alpha0, jnp.asarray(rates), rates_frame="inertial") for _, alpha0, rates in CASES]
    )
    result = simulate_batch(model, y0s, HORIZON_S, STEP_S)
    times = np.arange(0.0, HORIZON_S, DENSE_DT)
    runs = {}
    for index, (label, _, _) in enumerate(CASES):
        alpha, phi, states = dense_angles(model, result, index, times)
        runs[label] = dict(inputs=initial_conditions(model, y0s[index]), alpha=alpha, phi=phi, states=states)
    return model, times, runs


@pytest.mark.parametrize("label", [case[0] for case in CASES])
def test_elliptic_solution_13_against_integrator(isolated_runs, label):
    model, times, runs = isolated_runs
    run = runs[label]
    m0, R, G, alpha0, alpha_dot0 = run["inputs"]
    cos_analytic = np.asarray(an.elliptic_initial_value_solution(times, m0, M_NK, R, G, alpha0, alpha_dot0))
    cos_numeric = np.cos(run["alpha"])
    assert np.ptp(cos_numeric) > 2e-3  # a real nutation
    assert np.max(np.abs(cos_analytic - cos_numeric)) < 5e-6
    # α_max, α_min of the run are the roots x, x2
    x, x2 = (float(v) for v in an.cos_alpha_extrema(m0, M_NK, R, G, alpha0, alpha_dot0))
    assert cos_numeric.min() == pytest.approx(x, abs=5e-6) and cos_numeric.max() == pytest.approx(x2, abs=5e-6)
    expected_type = 1 if label.startswith("direct") else -1
    if label != "large-amplitude":
        assert int(an.precession_type(R, G)) == expected_type


@pytest.mark.parametrize("label", [case[0] for case in CASES])
def test_frequency_of_13_and_small_alpha_laws_15_16(isolated_runs, label):
    model, times, runs = isolated_runs
    run = runs[label]
    m0, R, G, alpha0, alpha_dot0 = run["inputs"]
    x, _ = an.cos_alpha_extrema(m0, M_NK, R, G, alpha0, alpha_dot0)
    params = an.elliptic_parameters(m0, M_NK, R, G, x)
    peaks = maxima_times(times, run["alpha"])
    assert peaks.size >= 4
    measured_omega = 2 * np.pi * (peaks.size - 1) / (peaks[-1] - peaks[0])
    assert measured_omega == pytest.approx(float(params.frequency), rel=1e-6)
    t0 = float(an.time_of_alpha_max(m0, M_NK, R, G, alpha0, alpha_dot0))
    assert np.min(np.abs(peaks - t0 - np.round((peaks - t0) / float(params.period)) * float(params.period))) < 1e-3
    if label == "large-amplitude":
        return
    # mean spin rate over whole nutation periods (first to last α maximum)
    phi = np.unwrap(run["phi"])
    measured_lambda = (np.interp(peaks[-1], times, phi) - np.interp(peaks[0], times, phi)) / (peaks[-1] - peaks[0])
    omega_a = float(an.omega_a(m0, M_NK))
    alpha_max = float(np.arccos(x))
    omega_16 = float(an.oscillation_frequency(R, omega_a))
    lambda_15 = float(an.spin_rate_lambda(R, G, INERTIA_RATIO_X, omega_a))
    assert abs(measured_omega / omega_16 - 1) < 0.1 * alpha_max**2
    # λ is a difference of two terms (small for direct precession): its error is measured on the
    # scale sqrt(ω_a² + R²/4) — 0.11 α_max² (reverse), 0.14 α_max² (direct)
    assert abs(measured_lambda - lambda_15) < 0.2 * alpha_max**2 * np.sqrt(omega_a**2 + R**2 / 4)
    # the precession type matters: the other sign of sqrt(ω_a² + R²/4) is far off
    other = R * (1 / INERTIA_RATIO_X - 0.5) - np.sign(R - G) * np.sqrt(omega_a**2 + R**2 / 4)
    assert abs(measured_lambda / other - 1) > 0.5


def test_small_alpha_errors_shrink_as_alpha_squared(isolated_runs):
    model, times, runs = isolated_runs
    errors = []
    for label in ("reverse-20deg", "reverse-10deg", "reverse-5deg"):
        m0, R, G, alpha0, alpha_dot0 = runs[label]["inputs"]
        params = an.elliptic_parameters(m0, M_NK, R, G, an.cos_alpha_extrema(m0, M_NK, R, G, alpha0, alpha_dot0)[0])
        errors.append(abs(float(an.oscillation_frequency(R, an.omega_a(m0, M_NK)) / params.frequency) - 1))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), ratios


def test_small_k_solution_14(isolated_runs):
    model, times, runs = isolated_runs
    for label in ("reverse-20deg", "reverse-10deg", "reverse-5deg"):
        m0, R, G, alpha0, alpha_dot0 = runs[label]["inputs"]
        x, _ = an.cos_alpha_extrema(m0, M_NK, R, G, alpha0, alpha_dot0)
        params = an.elliptic_parameters(m0, M_NK, R, G, x)
        t0 = an.time_of_alpha_max(m0, M_NK, R, G, alpha0, alpha_dot0)
        approx = np.asarray(an.small_k_solution(times, t0, m0, M_NK, R, G, x))
        error = np.max(np.abs(approx - np.cos(runs[label]["alpha"])))
        # O(k²) relative to the amplitude A1 (measured 0.13 k² A1)
        assert error < 0.25 * float(params.modulus) ** 2 * float(params.amplitude)


def test_momentum_projections_are_the_integrals(isolated_runs):
    """G = (Jω)·ê/J_n (docs/models.md#analytic-laws) and R, G stay constant along the motion with the flow fixed."""
    model, times, runs = isolated_runs
    run = runs["large-amplitude"]
    states = run["states"][::500]
    omega = states[:, 4:7]
    R, G = an.momentum_projections(INERTIA_RATIO_X, omega, run["alpha"][::500], run["phi"][::500])
    flows = np.asarray(jax.vmap(lambda y: environment_at(model, y)[1].flow_direction_B)(jnp.asarray(states)))
    momentum = omega * np.array([0.0033, 0.012, 0.012]) / 0.012
    np.testing.assert_allclose(G, np.sum(momentum * flows, axis=1), atol=1e-15)
    np.testing.assert_allclose(R, R[0], rtol=1e-10)
    # G drifts by 1.1e-7 rad/s (measured): the flow turns by ω_orb t = 2.4e-5 rad over the run
    np.testing.assert_allclose(G, G[0], rtol=0, atol=1e-6)


def test_elliptic_solution_in_orbit_at_low_altitude():
    """Earth's μ, GOST 4401-81 at 130 km: ω_a/ω_orb ≈ 250, three periods, |Δcos α| < 2e-3 (measured 7.4e-4)."""
    model = sinusoidal_model(CircularOrbit(130e3, 0.9, 0.3, corotation=False), A.load_table_atmosphere("gost4401-81"))
    y0 = A.initial_state(model, np.deg2rad(20.0), jnp.asarray(CASES[0][2]), rates_frame="inertial")
    m0, R, G, alpha0, alpha_dot0 = initial_conditions(model, y0)
    params = an.elliptic_parameters(m0, M_NK, R, G, an.cos_alpha_extrema(m0, M_NK, R, G, alpha0, alpha_dot0)[0])
    ratio = float(an.omega_a(m0, M_NK)) / float(model.environment.orbit.orbital_rate(130e3))
    assert 200 < ratio < 300
    horizon = 3 * float(params.period)
    result = simulate_batch(model, y0[None], horizon, float(params.period) / 200)
    times = np.linspace(0.0, horizon, 3001)
    alpha, _, _ = dense_angles(model, result, 0, times)
    cos_analytic = np.asarray(an.elliptic_initial_value_solution(times, m0, M_NK, R, G, alpha0, alpha_dot0))
    assert np.max(np.abs(cos_analytic - np.cos(alpha))) < 2e-3


def test_sinusoidal_torque_direction_and_magnitude():
    torque = SinusoidalAerodynamicTorque(M_NK)
    rng = np.random.default_rng(5)
    q = 3e-4
    m0 = float(an.moment_coefficient_m0(0.055, 2.2, 0.01, 0.012, q))
    for alpha, phi in zip(rng.uniform(1e-3, np.pi - 1e-3, 50), rng.uniform(-np.pi, np.pi, 50), strict=True):
        e = np.array([np.cos(alpha), np.sin(alpha) * np.sin(phi), np.sin(alpha) * np.cos(phi)])
        env = EnvironmentSample(
            dcm_BN=jnp.eye(3),
            flow_direction_B=jnp.asarray(e),
            radius_unit_B=jnp.asarray([0.0, 1.0, 0.0]),
            dynamic_pressure_Pa=jnp.asarray(q),
            density_kg_m3=jnp.asarray(1e-11),
            speed_rel_m_s=jnp.asarray(7700.0),
            orbital_rate_rad_s=jnp.asarray(1.15e-3),
            position_N=jnp.zeros(3),
            velocity_N=jnp.zeros(3),
            face_signs=jnp.sign(jnp.asarray(e)),
        )
        M = np.asarray(torque(0.0, None, env, SPACECRAFT))
        box = np.asarray(A.AerodynamicTorque()(0.0, None, env, SPACECRAFT))
        increase_alpha = np.cross(e, [1.0, 0.0, 0.0]) / np.sin(alpha)
        assert (M @ increase_alpha) / 0.012 == pytest.approx(m0 * M_NK * np.sin(alpha), rel=1e-13)
        assert np.linalg.norm(np.cross(M, box)) < 1e-12 * np.linalg.norm(M) * np.linalg.norm(box)
        assert M @ box > 0  # same (restoring) sense as the box torque
    # smooth through α = 0: zero torque and a finite Jacobian
    env0 = env.__class__(**{**env.__dict__, "flow_direction_B": jnp.asarray([1.0, 0.0, 0.0])})
    np.testing.assert_array_equal(np.asarray(torque(0.0, None, env0, SPACECRAFT)), 0.0)
    jac = jax.jacobian(
        lambda f: torque(0.0, None, env0.__class__(**{**env0.__dict__, "flow_direction_B": f}), SPACECRAFT)
    )(jnp.asarray([1.0, 0.0, 0.0]))
    assert np.all(np.isfinite(np.asarray(jac)))


def test_elliptic_solution_differentiates():
    """d cos α(t)/d m0 and /dR of (13) from initial values, against central differences."""
    m0, R, G, alpha0, alpha_dot0, t = -3e-3, 0.0137, 0.0095, 0.35, 0.01, 17.0

    def cos_alpha(m0, R):
        return an.elliptic_initial_value_solution(t, m0, M_NK, R, G, alpha0, alpha_dot0)

    grads = jax.grad(cos_alpha, argnums=(0, 1))(m0, R)
    for index, h in enumerate((1e-9, 1e-8)):
        plus = cos_alpha(*[(v + h if i == index else v) for i, v in enumerate((m0, R))])
        minus = cos_alpha(*[(v - h if i == index else v) for i, v in enumerate((m0, R))])
        assert float(grads[index]) == pytest.approx(float(plus - minus) / (2 * h), rel=1e-6)
