"""Moment characteristics (1)-(7): fitted coefficients against SciPy quadrature and the closed forms,
the |sin φ| + |cos φ| approximation against a dense grid, the reduced forms against (1) (docs/models.md#torques)."""

import numpy as np
import pytest
from scipy.integrate import quad

from aerostab import analytic as an

SIDE_RATIOS = [0.5, 1.0, 2.0, 3.0, 4.7]


def least_squares_sin_coefficient(shape):
    """∫₀^π g sin α / ∫₀^π sin² α by adaptive quadrature (kink of |cos α| at π/2 split out)."""
    num = sum(
        quad(lambda a: shape(a) * np.sin(a), lo, hi, epsabs=1e-15, epsrel=1e-13)[0]
        for lo, hi in ((0.0, np.pi / 2), (np.pi / 2, np.pi))
    )
    den = quad(lambda a: np.sin(a) ** 2, 0.0, np.pi, epsabs=1e-15, epsrel=1e-13)[0]
    return num / den


@pytest.mark.parametrize("k_s", SIDE_RATIOS)
def test_a_nk_against_quad_and_closed_form(k_s):
    reference = least_squares_sin_coefficient(lambda a: (abs(np.cos(a)) + k_s * 4 / np.pi * np.sin(a)) * np.sin(a))
    assert float(an.fit_coefficient_a_nk(k_s)) == pytest.approx(reference, rel=1e-13)
    # ∫|cos| sin² = 2/3, ∫ sin³ = 4/3, ∫ sin² = π/2
    assert reference == pytest.approx(4 / (3 * np.pi) + 32 * k_s / (3 * np.pi**2), rel=1e-12)


@pytest.mark.parametrize("k_s", SIDE_RATIOS)
def test_m_nk_against_quad_and_closed_form(k_s):
    reference = least_squares_sin_coefficient(lambda a: (abs(np.cos(a)) + k_s * np.sin(a)) * np.sin(a))
    assert float(an.fit_coefficient_m_nk(k_s)) == pytest.approx(reference, rel=1e-13)
    assert reference == pytest.approx(4 / (3 * np.pi) + 8 * k_s / (3 * np.pi), rel=1e-12)


def test_fits_are_vectorised_and_least_squares():
    k_s = np.array([[1.0, 2.0], [3.0, 0.25]])
    a_nk = np.asarray(an.fit_coefficient_a_nk(k_s))
    assert a_nk.shape == (2, 2)
    np.testing.assert_allclose(a_nk, 4 / (3 * np.pi) + 32 * k_s / (3 * np.pi**2), rtol=1e-13)
    # the residual of the fit is orthogonal to sin α (normal equation), on a dense grid
    alpha = np.linspace(0.0, np.pi, 200001)
    residual = np.asarray(an.moment_averaged(alpha, 1.0, 3.0)) - float(an.fit_coefficient_a_nk(3.0)) * np.sin(alpha)
    assert abs(np.trapezoid(residual * np.sin(alpha), alpha)) < 1e-9


def test_approximation_max_error_against_dense_grid():
    phi = np.linspace(0.0, 2 * np.pi, 2_000_001)
    error = np.abs(np.abs(np.sin(phi)) + np.abs(np.cos(phi)) - 1 - np.abs(np.sin(2 * phi)) / (1 + np.sqrt(2)))
    max_error, phi_max = (float(v) for v in an.approximation_max_error())
    assert max_error == pytest.approx(error.max(), rel=1e-10)
    assert max_error == pytest.approx(0.0177669529663688, rel=1e-12)
    first = phi[np.argmax(error[phi < np.pi / 4])]
    assert phi_max == pytest.approx(first, abs=2e-6)
    assert np.rad2deg(phi_max) == pytest.approx(13.6, abs=0.01)


def test_reduced_forms_against_spatial_characteristic():
    rng = np.random.default_rng(3)
    alpha, phi = rng.uniform(0, np.pi, 1000), rng.uniform(-np.pi, np.pi, 1000)
    m0, k_s = -2.5e-5, 3.0
    exact = np.asarray(an.moment_spatial(alpha, phi, m0, k_s))
    by_hand = m0 * (abs(np.cos(alpha)) + k_s * np.sin(alpha) * (abs(np.sin(phi)) + abs(np.cos(phi)))) * np.sin(alpha)
    np.testing.assert_allclose(exact, by_hand, rtol=1e-14)
    resonant = np.asarray(
        an.moment_resonant_mean(alpha, m0, k_s) + an.moment_resonant_perturbation(alpha, phi, m0, k_s)
    )
    bound = float(an.approximation_max_error()[0]) * abs(m0) * k_s * np.sin(alpha) ** 2
    assert np.all(np.abs(resonant - exact) <= bound * (1 + 1e-12) + 1e-30)
    assert np.max(np.abs(resonant - exact) / np.maximum(bound, 1e-300)) > 0.9  # the bound is attained
    # (2) is the mean of (1) over a period of φ (quadrature in φ)
    for a in (0.2, 1.0, 2.5):
        mean = quad(
            lambda p, a=a: float(an.moment_spatial(a, p, m0, k_s)),
            0,
            2 * np.pi,
            points=[np.pi / 2, np.pi, 3 * np.pi / 2],
            epsabs=1e-20,
            epsrel=1e-13,
        )[0] / (2 * np.pi)
        assert float(an.moment_averaged(a, m0, k_s)) == pytest.approx(mean, rel=1e-11)
    np.testing.assert_allclose(an.moment_sinusoidal(alpha, m0, 2.97), m0 * 2.97 * np.sin(alpha), rtol=1e-14)


def test_m0_units_and_sign():
    # SamSat-QB50 at q = 3e-4 Pa: Δx c0 S q / J_n = 0.055·2.2·0.01·3e-4/0.012
    assert float(an.moment_coefficient_m0(0.055, 2.2, 0.01, 0.012, 3e-4)) == pytest.approx(-3.025e-5, rel=1e-13)
