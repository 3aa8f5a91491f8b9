"""Laws (11), (12) of α_max against a Monte Carlo of the planar model (8) integrated numerically
(independent numpy RK4, turning point located per draw), with a one-sample KS test on the draws
that do not tumble and a binomial test of the tumbling fraction against 1 − F(π); quantile ∘ CDF
= identity; density = dF/dα by central differences (docs/models.md#analytic-laws)."""

import numpy as np
import pytest
from scipy import stats

from aerostab import analytic as an

A, C, ALPHA0 = -1.0e-4, 2.0e-5, 0.26  # [1/s²], [1/s²], [rad]
THRESHOLD = float(an.tumbling_rate_threshold(A, C, ALPHA0))  # ≈ 0.0199 rad/s
SIGMA = 0.012  # Rayleigh scale [rad/s]: 25 % tumble
RATE_MAX = THRESHOLD / 0.7  # uniform law: 30 % tumble
DRAWS = 3000


def planar_alpha_max(rates, a=A, c=C, alpha0=ALPHA0, step=1.0, max_steps=40000):
    """α_max of (8) per draw: vectorised RK4 from (α0, |α̇0|) until α̇ changes sign (then a
    third-order Taylor refinement of the turning point) or α reaches π (tumbling: π)."""
    alpha = np.full(rates.shape, alpha0, dtype=float)
    rate = np.abs(rates).astype(float)
    result = np.full(rates.shape, np.nan)
    active = np.arange(rates.size)

    def accel(x):
        return a * np.sin(x) + c * np.sin(2 * x)

    for _ in range(max_steps):
        if active.size == 0:
            break
        x, v = alpha[active], rate[active]
        k1x, k1v = v, accel(x)
        k2x, k2v = v + 0.5 * step * k1v, accel(x + 0.5 * step * k1x)
        k3x, k3v = v + 0.5 * step * k2v, accel(x + 0.5 * step * k2x)
        k4x, k4v = v + step * k3v, accel(x + step * k3x)
        x_new = x + step / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v_new = v + step / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        turned = v_new <= 0.0
        tumbled = (x_new >= np.pi) & ~turned
        # turning point inside the step: α(τ) ≈ x + vτ + ½ẍτ² + ⅙ x⃛ τ³ with α̇(τ) = 0
        xdd = accel(x)
        xddd = (a * np.cos(x) + 2 * c * np.cos(2 * x)) * v
        tau = -v / xdd
        tau = tau - (v + xdd * tau + 0.5 * xddd * tau**2) / (xdd + xddd * tau)
        peak = x + v * tau + 0.5 * xdd * tau**2 + xddd * tau**3 / 6
        result[active[turned]] = peak[turned]
        result[active[tumbled]] = np.pi
        alpha[active], rate[active] = x_new, v_new
        active = active[~(turned | tumbled)]
    assert active.size == 0, f"{active.size} draws neither turned nor tumbled"
    return result


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(20180626)
    rayleigh = SIGMA * np.sqrt(-2.0 * np.log(rng.uniform(size=DRAWS)))
    uniform = rng.uniform(0.0, RATE_MAX, size=DRAWS)
    return {"rayleigh": planar_alpha_max(rayleigh), "uniform": planar_alpha_max(uniform)}


def law(name, sigma=SIGMA, rate_max=RATE_MAX, c=C):
    if name == "rayleigh":
        return lambda x: np.asarray(an.rayleigh_cdf(x, A, c, ALPHA0, sigma))
    return lambda x: np.asarray(an.uniform_cdf(x, A, c, ALPHA0, rate_max))


def ks_and_tumbling(alpha_max, cdf):
    f_pi = float(cdf(np.pi))
    turning = alpha_max[alpha_max < np.pi]
    ks = stats.kstest(turning, lambda x: cdf(x) / f_pi)
    tumbles = int(np.sum(alpha_max >= np.pi))
    binomial = stats.binomtest(tumbles, alpha_max.size, 1.0 - f_pi)
    return ks, binomial, tumbles / alpha_max.size, 1 - f_pi


def test_monte_carlo_integrator_matches_formula_10():
    rates = np.linspace(0.0, 0.99 * THRESHOLD, 25)
    np.testing.assert_allclose(planar_alpha_max(rates), an.alpha_max(A, C, ALPHA0, rates), atol=1e-7)


@pytest.mark.parametrize("name", ["rayleigh", "uniform"])
def test_law_against_monte_carlo_of_planar_model(samples, name):
    ks, binomial, tumbling, analytic_tumbling = ks_and_tumbling(samples[name], law(name))
    assert 0.2 < analytic_tumbling < 0.35
    assert ks.pvalue > 0.01, (ks.statistic, ks.pvalue)
    assert binomial.pvalue > 0.01, (tumbling, analytic_tumbling)


@pytest.mark.parametrize("name", ["rayleigh", "uniform"])
def test_the_ks_test_can_tell_a_wrong_law(samples, name):
    """Power check: σ (or α̇0max) 10 % off, or the gravity gradient dropped, is rejected."""
    wrong_scale = law(name, sigma=1.1 * SIGMA, rate_max=1.1 * RATE_MAX)
    wrong_model = law(name, c=0.0)
    for cdf in (wrong_scale, wrong_model):
        ks, binomial, _, _ = ks_and_tumbling(samples[name], cdf)
        assert min(ks.pvalue, binomial.pvalue) < 1e-3


def test_cdf_shape_zero_below_alpha0_defective_at_pi():
    for cdf in (law("rayleigh"), law("uniform")):
        assert float(cdf(ALPHA0 - 0.1)) == 0.0 and float(cdf(ALPHA0)) == 0.0
        values = cdf(np.linspace(0, np.pi, 500))
        assert np.all(np.diff(values) >= -1e-15)
        assert 0.6 < float(cdf(np.pi)) < 0.8
        assert float(cdf(3.5)) == float(cdf(np.pi))
    # a closed form check of (11) as printed
    x = 0.9
    printed = 1 - np.exp((-A * (np.cos(x) - np.cos(ALPHA0)) - C * (np.cos(x) ** 2 - np.cos(ALPHA0) ** 2)) / SIGMA**2)
    assert float(law("rayleigh")(x)) == pytest.approx(printed, rel=1e-14)
    printed = np.sqrt(2 * A * (np.cos(x) - np.cos(ALPHA0)) + 2 * C * (np.cos(x) ** 2 - np.cos(ALPHA0) ** 2)) / RATE_MAX
    assert float(law("uniform")(x)) == pytest.approx(printed, rel=1e-14)
    # F(π) is the probability that |α̇0| is below the tumbling threshold
    assert float(law("rayleigh")(np.pi)) == pytest.approx(1 - np.exp(-(THRESHOLD**2) / (2 * SIGMA**2)), rel=1e-13)
    assert float(law("uniform")(np.pi)) == pytest.approx(0.7, rel=1e-13)


@pytest.mark.parametrize("name", ["rayleigh", "uniform"])
def test_quantile_inverts_cdf(name):
    alpha = np.linspace(ALPHA0 + 1e-3, np.pi - 1e-3, 200)
    if name == "rayleigh":
        p = an.rayleigh_cdf(alpha, A, C, ALPHA0, SIGMA)
        back = an.rayleigh_quantile(p, A, C, ALPHA0, SIGMA)
        f_pi = an.rayleigh_cdf(np.pi, A, C, ALPHA0, SIGMA)
        above = an.rayleigh_quantile(np.array([f_pi + 1e-6, 0.999, 1.0]), A, C, ALPHA0, SIGMA)
    else:
        p = an.uniform_cdf(alpha, A, C, ALPHA0, RATE_MAX)
        back = an.uniform_quantile(p, A, C, ALPHA0, RATE_MAX)
        f_pi = an.uniform_cdf(np.pi, A, C, ALPHA0, RATE_MAX)
        above = an.uniform_quantile(np.array([f_pi + 1e-6, 0.999, 1.0]), A, C, ALPHA0, RATE_MAX)
    np.testing.assert_allclose(back, alpha, atol=2e-7)  # sqrt-conditioned near α0 and π
    np.testing.assert_allclose(back[5:-5], alpha[5:-5], rtol=1e-10)
    np.testing.assert_array_equal(np.asarray(above), np.pi)


@pytest.mark.parametrize("name", ["rayleigh", "uniform"])
def test_density_is_derivative_of_cdf(name):
    alpha = np.linspace(ALPHA0 + 0.01, np.pi - 0.01, 300)
    h = 1e-6
    if name == "rayleigh":
        cdf, pdf = an.rayleigh_cdf, an.rayleigh_pdf
        args = (A, C, ALPHA0, SIGMA)
    else:
        cdf, pdf = an.uniform_cdf, an.uniform_pdf
        args = (A, C, ALPHA0, RATE_MAX)
    fd = (np.asarray(cdf(alpha + h, *args)) - np.asarray(cdf(alpha - h, *args))) / (2 * h)
    np.testing.assert_allclose(pdf(alpha, *args), fd, rtol=1e-7, atol=1e-9)
    # the continuous part integrates to F(π)
    grid = np.linspace(ALPHA0, np.pi, 400001)
    mass = np.trapezoid(np.asarray(pdf(grid, *args)), grid)
    assert mass == pytest.approx(float(cdf(np.pi, *args)), abs=3e-3 if name == "uniform" else 1e-8)
    assert float(pdf(ALPHA0 - 0.1, *args)) == 0.0 and float(pdf(3.3, *args)) == 0.0
