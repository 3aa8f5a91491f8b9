"""Planar model (8): α_max (10) against SciPy DOP853 integration of (8) to the turning point, the
c → 0 limit without cancellation (against 60-digit decimal arithmetic), the tumbling threshold,
and gradients with respect to Δx and J_n against central finite differences
(docs/models.md#equations-of-motion)."""

from decimal import Decimal, getcontext

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aerostab import analytic as an

A_QB50 = -1.0e-4  # [1/s²], the order of m0·a_nk for SamSat-QB50 at ~300 km
#: (a, c, α0, α̇0): gravity gradient from 0 to strong, both signs of α̇0, down to c = 1e-12 |a|
CASES = [
    (A_QB50, 1.5e-6, 0.26, 0.008),
    (A_QB50, 0.0, 0.26, 0.008),
    (A_QB50, 1e-12 * 1e-4, 0.26, -0.012),
    (A_QB50, 2.0e-5, 0.1, 0.015),
    (A_QB50, 4.0e-5, 0.5, 0.004),
    (A_QB50, -1.0e-5, 0.3, 0.01),  # c < 0 (J_x > J_n), still a turning point
    (-3.0e-3, 1.0e-4, 1.2, 0.05),
]


def planar_turning_point(a, c, alpha0, rate, horizon):
    """First α̇ = 0 of (8) from (α0, |α̇0|) by DOP853 with event location; None if α reaches π first."""

    def rhs(t, y):
        return [y[1], a * np.sin(y[0]) + c * np.sin(2 * y[0])]

    def turn(t, y):
        return y[1]

    def over(t, y):
        return y[0] - np.pi

    turn.terminal, turn.direction = True, -1
    over.terminal = True
    sol = solve_ivp(
        rhs, (0, horizon), [alpha0, abs(rate)], method="DOP853", rtol=1e-13, atol=1e-15, events=(turn, over)
    )
    if sol.t_events[0].size:
        return sol.y_events[0][0][0]
    assert sol.t_events[1].size, "no turning point within the horizon"
    return None


@pytest.mark.parametrize("case", CASES, ids=[f"c={c:.1e},rate={r}" for _, c, _, r in CASES])
def test_alpha_max_against_integration_of_8(case):
    a, c, alpha0, rate = case
    reference = planar_turning_point(a, c, alpha0, rate, horizon=20 * 2 * np.pi / np.sqrt(abs(a)))
    assert reference is not None and reference < np.pi
    assert float(an.alpha_max(a, c, alpha0, rate)) == pytest.approx(reference, abs=2e-10)
    # the energy (9) at the turning point equals E0
    e0 = float(an.energy(alpha0, rate, a, c))
    assert float(an.energy(reference, 0.0, a, c)) == pytest.approx(e0, abs=1e-11 * abs(a))  # DOP853 at rtol 1e-13


def test_tumbling_threshold_separates_turning_from_tumbling():
    a, c, alpha0 = A_QB50, 2.0e-5, 0.26
    threshold = float(an.tumbling_rate_threshold(a, c, alpha0))
    expected = np.sqrt(2 * (-a * (1 + np.cos(alpha0)) + c * (1 - np.cos(alpha0) ** 2)))
    assert threshold == pytest.approx(expected, rel=1e-14)
    horizon = 40 * 2 * np.pi / np.sqrt(abs(a))
    below = planar_turning_point(a, c, alpha0, 0.999 * threshold, horizon)
    assert below is not None and below > 2.5  # close to the separatrix, still turns
    assert float(an.alpha_max(a, c, alpha0, 0.999 * threshold)) == pytest.approx(below, abs=1e-8)
    assert planar_turning_point(a, c, alpha0, 1.001 * threshold, horizon) is None
    assert float(an.alpha_max(a, c, alpha0, 1.001 * threshold)) == np.pi
    # gravity-gradient only destabilising (a = 0, c > 0) or too weak a restoring moment: tumbles
    assert float(an.alpha_max(0.0, 1e-6, 0.3, 0.01)) == np.pi
    # c < 0: a potential with a hump (vertex inside [−1, cos α0]) also tumbles above its threshold
    a, c = -1e-4, -4e-5
    threshold = float(an.tumbling_rate_threshold(a, c, 0.3))
    assert float(an.alpha_max(a, c, 0.3, 0.999 * threshold)) < np.pi
    assert float(an.alpha_max(a, c, 0.3, 1.001 * threshold)) == np.pi
    assert planar_turning_point(a, c, 0.3, 1.001 * threshold, horizon) is None


def printed_formula_10(a, c, alpha0, rate, digits=60):
    """(10) exactly as printed, in `digits`-digit decimal arithmetic (cos α0 rounded to double first)."""
    getcontext().prec = digits
    a, c, x0, rate = Decimal(a), Decimal(c), Decimal(float(np.cos(alpha0))), Decimal(rate)
    half = a / (2 * c)
    return -half - (half * half + (a / c) * x0 + x0 * x0 + rate * rate / (2 * c)).sqrt()


@pytest.mark.parametrize("ratio", [1e-6, 1e-10, 1e-12, 1e-14])
def test_small_c_has_no_cancellation(ratio):
    a, alpha0, rate = A_QB50, 0.26, 0.008
    c = ratio * abs(a)
    x, turns = an.cos_alpha_max(a, c, alpha0, rate)
    reference = float(printed_formula_10(a, c, alpha0, rate))
    assert bool(turns) and float(x) == pytest.approx(reference, rel=4e-16, abs=4e-16)
    # the same formula in double precision loses ~ |a|/c · eps (shows why the rewrite is needed)
    half = a / (2 * c)
    naive = -half - np.sqrt(half**2 + (a / c) * np.cos(alpha0) + np.cos(alpha0) ** 2 + rate**2 / (2 * c))
    if ratio <= 1e-12:
        assert abs(naive - reference) > 1e-6
    # and the limit c → 0: cos α_max = cos α0 − α̇0²/(2|a|) + O(c)
    assert float(x) == pytest.approx(np.cos(alpha0) - rate**2 / (2 * abs(a)), abs=10 * ratio)


def test_c_zero_exact_and_smooth():
    a, alpha0, rate = A_QB50, 0.26, 0.008
    x0 = float(an.cos_alpha_max(a, 0.0, alpha0, rate)[0])
    assert x0 == pytest.approx(np.cos(alpha0) - rate**2 / (2 * abs(a)), rel=1e-15)
    # derivative in c at c = 0 is finite and matches finite differences across c = 0
    d_c = float(jax.grad(lambda c: an.cos_alpha_max(a, c, alpha0, rate)[0])(0.0))
    h = 1e-9
    fd = (float(an.cos_alpha_max(a, h, alpha0, rate)[0]) - float(an.cos_alpha_max(a, -h, alpha0, rate)[0])) / (2 * h)
    assert np.isfinite(d_c) and d_c == pytest.approx(fd, rel=1e-6)


def test_alpha_max_vectorised_and_clipped():
    rates = jnp.linspace(0.0, 0.05, 11)
    values = np.asarray(an.alpha_max(A_QB50, 1e-6, 0.26, rates))
    assert values.shape == (11,) and values[0] == pytest.approx(0.26, abs=1e-7)
    assert np.all(np.diff(values) >= 0) and values[-1] == np.pi and np.all(values <= np.pi)
    np.testing.assert_allclose(an.alpha_max(A_QB50, 1e-6, 0.26, -rates), values, rtol=0, atol=0)


# --- gradients with respect to the design: Δx and J_n enter through m0 (a) and c -----------------

Q_PA, ORBITAL_RATE, INERTIA_X = 3.0e-4, 1.16e-3, 0.0033
A_NK = float(an.fit_coefficient_a_nk(3.0))


def planar_coefficients(cp_offset, inertia_n):
    m0 = an.moment_coefficient_m0(cp_offset, 2.2, 0.01, inertia_n, Q_PA)
    return an.coefficient_a(m0, A_NK), an.coefficient_c(INERTIA_X, inertia_n, ORBITAL_RATE)


def central_difference(fn, x, rel_step=1e-6):
    h = rel_step * abs(x)
    return (fn(x + h) - fn(x - h)) / (2 * h)


@pytest.mark.parametrize("law", ["alpha_max", "rayleigh_cdf", "uniform_cdf"])
def test_gradients_wrt_margin_and_inertia(law):
    alpha0, rate, sigma, rate_max, alpha_star = 0.26, 0.006, 0.004, 0.012, 0.8

    def objective(cp_offset, inertia_n):
        a, c = planar_coefficients(cp_offset, inertia_n)
        if law == "alpha_max":
            return an.alpha_max(a, c, alpha0, rate)
        if law == "rayleigh_cdf":
            return an.rayleigh_cdf(alpha_star, a, c, alpha0, sigma)
        return an.uniform_cdf(alpha_star, a, c, alpha0, rate_max)

    grads = jax.grad(objective, argnums=(0, 1))(0.055, 0.012)
    fd_dx = central_difference(lambda v: float(objective(v, 0.012)), 0.055)
    fd_jn = central_difference(lambda v: float(objective(0.055, v)), 0.012)
    assert float(grads[0]) == pytest.approx(fd_dx, rel=1e-7)
    assert float(grads[1]) == pytest.approx(fd_jn, rel=1e-7)
    assert float(grads[0]) * (1 if law == "alpha_max" else -1) < 0  # a larger margin: smaller α_max


def test_laws_compile_once_for_new_values():
    """Values change, shapes don't: one trace for many (a, c, α0, σ): sweeps reuse one compiled function."""
    import equinox as eqx

    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def laws(a, c, alpha0, sigma, alpha):
        return (
            an.alpha_max(a, c, alpha0, sigma),
            an.rayleigh_cdf(alpha, a, c, alpha0, sigma),
            an.uniform_quantile(0.5, a, c, alpha0, sigma),
        )

    for scale in (1.0, 2.0, 3.0):
        values = laws(
            jnp.asarray(A_QB50 * scale),
            jnp.asarray(1e-6),
            jnp.asarray(0.2),
            jnp.asarray(0.01),
            jnp.linspace(0.0, 3.0, 7),
        )
        assert all(np.all(np.isfinite(np.asarray(v))) for v in values)
