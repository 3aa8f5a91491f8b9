"""ω, λ and amplitude jumps measured in the motion, against the Lagrange top's elliptic solution.

Reference motion, independent of aerostab's integrator: the Lagrange top of the sinusoidal moment (7)
with the flow fixed in inertial space (the setting of solution (13)), integrated by SciPy's DOP853
at rtol 1e-12. Per unit J_n, with J̄x = J_x/J_n and ω_a² = −m0 m_nk:

    ω̇_x = 0,  ω̇_y = −ω_a² e_z − (J̄x − 1) ω_z ω_x,  ω̇_z = ω_a² e_y − (1 − J̄x) ω_x ω_y,
    ė = −ω × e,

(the torque ω_a² (x̂ × ê) turns body x toward the flow ê; α = arccos e_x, φ = atan2(e_y, e_z)).
The measured ω must equal the exact ``πβ/K`` of (13) at any amplitude, and λ the small-α rate (15)
where α is small (its error is O(α²)).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aerostab.analytic.resonance import RESONANCE_RELATIONS
from aerostab.analytic.spatial import (
    alpha_rate,
    cos_alpha_extrema,
    elliptic_parameters,
    momentum_projections,
    oscillation_frequency,
    spin_rate_lambda,
)
from aerostab.resonance_detection import (
    RELATIONS,
    MotionFrequencies,
    amplitude_jumps,
    detunings,
    extrema,
    first_envelope_jump,
    first_exceedance,
    motion_frequencies,
)

OMEGA_A = 0.01  # rad/s
JX = 0.275  # J_x/J_n of SamSat-QB50


def _lagrange_top(alpha0, phi0, omega0, horizon_s, dt_s=0.5):
    def rhs(_, y):
        w, e = y[:3], y[3:]
        dw = np.array([0.0, -(OMEGA_A**2) * e[2] - (JX - 1) * w[2] * w[0], OMEGA_A**2 * e[1] - (1 - JX) * w[0] * w[1]])
        return np.concatenate([dw, -np.cross(w, e)])

    e0 = [math.cos(alpha0), math.sin(alpha0) * math.sin(phi0), math.sin(alpha0) * math.cos(phi0)]
    t = np.arange(0.0, horizon_s + dt_s / 2, dt_s)
    solution = solve_ivp(rhs, (0.0, horizon_s), [*omega0, *e0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t)
    e = solution.y[3:]
    return t, np.arccos(np.clip(e[0], -1, 1)), np.arctan2(e[1], e[2])


def _closed_form(alpha0, phi0, omega0):
    m0, m_nk = -(OMEGA_A**2), 1.0
    R, G = momentum_projections(JX, np.asarray(omega0), alpha0, phi0)
    x, _ = cos_alpha_extrema(m0, m_nk, R, G, alpha0, alpha_rate(np.asarray(omega0), phi0))
    exact = float(elliptic_parameters(m0, m_nk, R, G, x).frequency)
    return exact, float(R), float(G)


def test_relations_are_those_of_the_analytic_module():
    assert RELATIONS == RESONANCE_RELATIONS


def test_extrema_of_a_sampled_cosine_are_refined_to_the_sampling_error():
    t = np.linspace(0.0, 100.0, 1001)  # dt = 0.1 s
    maxima = extrema(t, np.cos(0.7 * t + 0.3))
    expected = (2 * np.pi * np.arange(1, 12) - 0.3) / 0.7
    expected = expected[(expected > t[1]) & (expected < t[-2])]
    assert maxima.t == pytest.approx(expected, abs=1e-4)
    assert maxima.value == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("alpha0_deg", [10.0, 40.0])
def test_measured_omega_is_the_exact_frequency_of_the_elliptic_solution(alpha0_deg):
    alpha0, phi0 = math.radians(alpha0_deg), 0.4
    omega0 = (0.02, 0.004, -0.002)
    t, alpha, phi = _lagrange_top(alpha0, phi0, omega0, 6000.0)
    measured = motion_frequencies(t, alpha, phi)
    exact, R, _ = _closed_form(alpha0, phi0, omega0)
    assert measured.omega_rad_s == pytest.approx(exact, rel=2e-5)
    if alpha0_deg == 40.0:  # beyond small α the approximation (16) is off, the measurement is not
        assert abs(float(oscillation_frequency(R, OMEGA_A)) / exact - 1) > 1e-3


def test_measured_lambda_tends_to_the_small_alpha_rate_15():
    alpha0, phi0 = math.radians(2.0), 0.4
    omega0 = (0.02, 0.0005, 0.0)
    t, alpha, phi = _lagrange_top(alpha0, phi0, omega0, 6000.0, dt_s=0.25)
    measured = motion_frequencies(t, alpha, phi)
    _, R, G = _closed_form(alpha0, phi0, omega0)
    expected = float(spin_rate_lambda(R, G, JX, OMEGA_A))
    amplitude = float(np.max(alpha))
    assert np.mean(measured.lambda_rad_s) == pytest.approx(expected, rel=5 * amplitude**2)
    # the detunings are the combinations of these two numbers
    tuned = detunings(measured)
    for name, m, n in RELATIONS:
        assert tuned[name] == pytest.approx(m * measured.omega_rad_s - n * measured.lambda_rad_s)


def _frequencies(t, envelope_deg, omega, lam):
    t = np.asarray(t, dtype=float)
    return MotionFrequencies(
        t_s=t,
        omega_rad_s=np.asarray(omega, dtype=float),
        lambda_rad_s=np.asarray(lam, dtype=float),
        alpha_max_rad=np.deg2rad(envelope_deg),
        alpha_min_rad=np.zeros_like(t),
        maxima=None,
    )


def test_a_jump_is_attributed_to_the_relation_the_motion_dwelt_at_before_it():
    t = np.arange(0.0, 20000.0, 500.0)
    envelope = np.where(t < 10000.0, 30.0, 170.0)  # the swing grows from 30° to 170° at t = 10000 s
    lam = np.full(t.shape, 0.01)
    omega = 0.02 + 1e-7 * (t - 9800.0)  # ω ≈ 2λ (1 % detuned at most) through the window before the jump
    (jump,) = amplitude_jumps(_frequencies(t, envelope, omega, lam), threshold_deg=20.0, window_s=2000.0)
    assert jump.t_s == 10000.0
    assert (jump.envelope_before_deg, jump.envelope_after_deg) == pytest.approx((30.0, 170.0))
    assert jump.relation == "omega=2lambda"
    # the median of |ω − 2λ|/ω over the four periods before t = 10000 s, computed by hand
    before = (t >= 8000.0) & (t < 10000.0)
    assert jump.relative_detuning == pytest.approx(np.median(np.abs(omega[before] - 0.02) / omega[before]))


def test_lambda_flips_after_the_jump_do_not_change_the_relation():
    """After a jump α passes close to 0 and λ of single periods is off by a turn per period, so every
    detuning changes sign there; the relation is the one held before the jump (3ω = 4λ here)."""
    t = np.arange(0.0, 40000.0, 250.0)
    envelope = np.where(t < 20000.0, 30.0, 120.0)
    omega = np.full(t.shape, 0.024)
    lam = np.full(t.shape, 0.018)  # 3ω = 4λ exactly
    flipped = (t >= 20000.0) & (np.arange(t.size) % 2 == 0)
    lam = np.where(flipped, lam - 2.0 * np.pi / 250.0, lam)
    (jump,) = amplitude_jumps(_frequencies(t, envelope, omega, lam), threshold_deg=20.0, window_s=5000.0)
    assert jump.relation == "3omega=4lambda"
    assert jump.relative_detuning == pytest.approx(0.0, abs=1e-12)


def test_a_jump_far_from_every_relation_has_none():
    t = np.arange(0.0, 20000.0, 500.0)
    envelope = np.where(t < 10000.0, 30.0, 170.0)
    # ω/λ = 3: relative detunings |1 ± 4/3|, |1 − 2/3|, |1 − 4·(1/3)/... all ≥ 1/3
    (jump,) = amplitude_jumps(
        _frequencies(t, envelope, np.full(t.shape, 0.03), np.full(t.shape, 0.01)), threshold_deg=20.0, window_s=2000.0
    )
    assert jump.relation is None
    assert jump.relative_detuning == pytest.approx(1.0 / 3.0)
    assert jump.omega_over_lambda == pytest.approx(3.0)  # the measured ratio names what (17) does not


def test_no_jump_in_a_steady_or_slowly_drifting_envelope():
    t = np.arange(0.0, 20000.0, 500.0)
    drifting = 30.0 + 5.0 * t / 20000.0  # 5° over the run: below 20° in any window
    frequencies = _frequencies(t, drifting, np.full(t.shape, 0.02), np.full(t.shape, 0.003))
    assert amplitude_jumps(frequencies, threshold_deg=20.0, window_s=2000.0) == []


def test_a_spin_angle_step_that_sampling_cannot_resolve_gives_no_lambda():
    """Close to α = 0 the spin angle turns by about π between two samples: λ of that period is unknown."""
    t = np.arange(0.0, 3000.0, 1.0)
    alpha = 0.3 + 0.2 * np.cos(2 * np.pi * t / 500.0)
    phi = 0.001 * t
    phi[(t >= 1200.0)] += 3.0  # a jump of 3 rad at t = 1200 s, inside the third period
    measured = motion_frequencies(t, alpha, phi)
    blind = (measured.t_s - 250.0 < 1200.0) & (measured.t_s + 250.0 >= 1200.0)
    assert np.all(np.isnan(measured.lambda_rad_s[blind])) and blind.sum() == 1
    assert measured.lambda_rad_s[~blind] == pytest.approx(0.001)
    assert np.all(np.isnan(detunings(measured)["omega=2lambda"][blind]))


def test_windowed_envelope_jumps_and_exceedances():
    envelope = np.array(
        [
            [30.0, 31.0, 32.0, 60.0, 170.0, 175.0],  # +28° over the two windows before window 3
            [30.0, 35.0, 40.0, 45.0, 50.0, 55.0],  # +10° per two windows: a drift, no jump
            [30.0, np.nan, np.nan, np.nan, np.nan, np.nan],  # failed after one window
            [95.0, 95.0, 95.0, 95.0, 95.0, 95.0],  # above α* from the start, never jumps
        ]
    )
    np.testing.assert_array_equal(first_envelope_jump(envelope, lag=2, threshold_deg=20.0), [3, -1, -1, -1])
    np.testing.assert_array_equal(first_envelope_jump(envelope, lag=1, threshold_deg=20.0), [3, -1, -1, -1])
    np.testing.assert_array_equal(first_exceedance(envelope, alpha_star_deg=90.0), [4, -1, -1, 0])
