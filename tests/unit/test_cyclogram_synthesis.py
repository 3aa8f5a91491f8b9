"""The cyclogram synthesis (aerostab.design.cyclogram): the estimate of the damping time against closed
forms, the noise stand-in against the hardware's LSQ weights, the forward-mode gradient of the objective
against central differences of the same objective, and a short synthesis that improves it, compiled once.

The tiny problem: SamSat-QB50 in a tilted dipole field at 400 km, 2 rate bands from 2 to 10 °/s, 4 common
random numbers per band over 10 s windows, noise on (fixed draws), a 1 A·m² tanh current limit (strong, so
that 10 s decelerate measurably; smooth, so that central differences do not straddle a clip's kink).
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import aerostab as A
from aerostab.control import BdotController, Magnetometer, lsq_quadratic_derivative_weights
from aerostab.design import cyclogram
from aerostab.design.bounded import MinimiserSettings
from aerostab.design.cyclogram import (
    CyclogramProblem,
    SynthesisSettings,
    damping_time_estimate,
    rate_bands,
    synthesise_cyclogram,
)
from aerostab.environment import CircularOrbit, Environment, TiltedDipole
from aerostab.montecarlo.dispersions import AngleDispersion, MagnitudeRates, TipOff

LOWER, UPPER = [0.2, 0.3, 3.5], [0.6, 1.0, 5.0]


@pytest.fixture(scope="module")
def problem():
    orbit = CircularOrbit(400e3, math.radians(51.6))
    model = A.AttitudeModel(
        A.spacecraft_from_preset("samsat-qb50"),
        Environment(orbit, magnetic_field=TiltedDipole.from_igrf(2025.0)),
        (A.GravityGradientTorque(),),
    )
    tip_off = TipOff(
        MagnitudeRates(jnp.asarray(math.radians(10.0)), jnp.asarray([0.0, 0.0, 1.0]), random=True, frame="inertial"),
        AngleDispersion(0.0, "fixed", 0.0),
    )
    settings = SynthesisSettings(bands=2, realisations=4, window_s=10.0, seed=3, control_step_s=0.1, horizon_s=2000.0)
    controller = BdotController(2e4, current_limit_A=2.0, saturation="tanh")  # 1 A m²: fast
    magnetometer = Magnetometer(sample_interval_s=0.05)
    return CyclogramProblem(model, magnetometer, controller, tip_off, 10.0, 0.05, 0.25, LOWER, UPPER, settings)


def test_damping_time_estimate_against_closed_forms():
    edges, nodes = rate_bands(90.0, 2.0, 6)
    assert edges[0] == pytest.approx(2.0) and edges[-1] == pytest.approx(90.0)
    np.testing.assert_allclose(edges[1:] / edges[:-1], 45.0 ** (1 / 6))
    # a constant deceleration a: t = (ω0 − ω_th)/a exactly (ε = width/H negligible)
    estimate, _ = damping_time_estimate(np.full(6, 0.005), edges, 1e9)
    assert estimate == pytest.approx(88.0 / 0.005, rel=1e-9)
    # an exponential decay a = ω/τ: the quadrature of dω/a is τ ln(ω0/ω_th); the geometric midpoint rule is
    # within (r − 1)/√r against ln r of it
    tau = 670.0
    exact = quad(lambda w: tau / w, 2.0, 90.0)[0]
    estimate, _ = damping_time_estimate(nodes / tau, edges, 1e9)
    r = 45.0 ** (1 / 6)
    assert estimate == pytest.approx(exact * (r - 1) / (math.sqrt(r) * math.log(r)), rel=1e-9)
    assert estimate == pytest.approx(exact, rel=0.02)  # 1.7 % for r = 1.89
    # a band that cannot be crossed (a = 0) costs H; a spin-up costs H·|a|/ε (linear); the slopes are those
    # of central differences
    widths = np.diff(edges)
    one_band = np.array([1.0, 1e9, 1e9, 1e9, 1e9, 1e9])  # only the first band costs anything
    assert damping_time_estimate(0.0 * one_band, edges, 50000.0)[0] == pytest.approx(6 * 50000.0)
    spin_up = -100.0 * widths[0] / 50000.0  # a = −100 ε
    estimate = damping_time_estimate(np.where(one_band == 1.0, spin_up, 1e9), edges, 50000.0)[0]
    assert estimate == pytest.approx(50000.0 * 100.0, rel=1e-3)
    a = np.array([-0.001, 0.004, 0.006, 0.007, 0.01, 0.008])
    estimate, slopes = damping_time_estimate(a, edges, 50000.0)
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-7
        fd = (damping_time_estimate(a + e, edges, 50000.0)[0] - damping_time_estimate(a - e, edges, 50000.0)[0]) / 2e-7
        assert slopes[j] == pytest.approx(fd, rel=1e-5)


def test_weight_norms_are_those_of_the_lsq_derivative():
    norms = cyclogram._weight_norms(40)
    for n in (3, 7, 21, 40):
        span = 1.7  # ‖w‖ scales as 1/span
        weights = lsq_quadratic_derivative_weights(jnp.linspace(0.0, span, n))
        assert norms[n] == pytest.approx(float(jnp.linalg.norm(weights)) * span, rel=1e-10)
    assert np.all(np.diff(norms[3:]) < 0)  # more samples, less noise


def test_the_path_samples_no_faster_than_the_sensor(problem):
    spacing = LOWER[0] / (problem.path.n_samples - 1)
    assert spacing >= 0.05 * (1 - 1e-12)
    assert problem.path.n_samples == 5  # floor(0.2/0.05) + 1


def test_gradient_matches_central_differences_of_the_same_objective(problem):
    """Forward mode against central differences of t̂_d on the same common random numbers: the discrepancy
    falls as δ² until round-off. Measured, relative errors at δ = 1e-3, 1e-4: Δm 3.9e-5, 3.9e-7; Δctr 2.7e-7,
    2.7e-9; log10 k 2.2e-6, 2.2e-8."""
    point = np.array([0.4, 0.6, math.log10(2e4)])
    evaluation = problem.evaluate(point)
    for j in range(3):
        errors = []
        for delta in (1e-3, 1e-4):
            up, down = point.copy(), point.copy()
            up[j] += delta
            down[j] -= delta
            fd = (problem.evaluate(up).damping_time_s - problem.evaluate(down).damping_time_s) / (2 * delta)
            errors.append(abs(fd - evaluation.gradient[j]) / abs(evaluation.gradient[j]))
        print(f"variable {j}: gradient {evaluation.gradient[j]:.6e}, relative errors {errors}")
        assert errors[1] < 1e-5
        assert errors[1] < 0.05 * errors[0] or errors[0] < 1e-7


@pytest.mark.slow
def test_a_short_synthesis_improves_the_objective_and_compiles_once(problem, monkeypatch):
    traced = eqx.debug.assert_max_traces(cyclogram._lanes_value_and_jacobian, max_traces=1)
    monkeypatch.setattr(cyclogram, "_LANES_VALUE_AND_JACOBIAN", eqx.filter_jit(traced))
    settings = MinimiserSettings(learning_rate=0.2, learning_rate_decay=0.8, iterations=5)
    start = [0.3, 0.9, math.log10(2e4)]
    result = synthesise_cyclogram(problem, start, settings, free=("dt_measure_s", "dt_control_s"))
    assert result.objective < 0.97 * result.history[0].objective, result.message
    assert all(LOWER[j] <= v <= UPPER[j] for record in result.history for j, v in enumerate(record.values))
    assert eqx.debug.get_num_traces(traced) == 1
    # the gain was held at its start: the free set is two variables
    assert len(result.values) == 2
