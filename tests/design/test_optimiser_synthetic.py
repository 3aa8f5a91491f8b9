"""The constrained search and the smoothed requirement on a closed-form ensemble (no simulator).

Synthetic ensemble with the scaling of the planar law: a realisation's swing is
``α_i(Δx, J) = r_i sqrt(J/(κ Δx))`` [deg] (energy ½α̇0² = W, W ∝ Δx/J·α² for small α), with
``r_i`` Rayleigh(1) (a swing beyond 180° is a turn-over: α_max = 180°). Then
``P(α_max < α*) = 1 − exp(−α*² κ Δx/(2J))`` in closed form, so

- at fixed J the requirement P ≥ p holds from ``Δx*(J) = −2J ln(1 − p)/(κ α*²)``;
- P grows as J falls, so minimising Δx drives J to its lower bound: the optimum is
  ``(Δx*(J_min), J_min)``;
- for a fixed design the largest tolerated scale s of ``α = s·r·sqrt(J/(κΔx))`` is
  ``s* = sqrt(α*² κ Δx/(−2 J ln(1 − p)))``.

Each test compares the optimiser with these closed forms within the sample's own error.
"""

import math

import numpy as np
import pytest

from aerostab.design.optimiser import OptimiserSettings, optimise
from aerostab.design.problem import Evaluation
from aerostab.design.requirement import exact_probability, smoothed_probability, target_probability

KAPPA = 6.0e-4  # [kg m²/(m deg²)]: α = r·sqrt(J/(κΔx)) = 20° at Δx = 0.05 m, J = 0.012 kg m², r = 1
N = 20_000
R = np.random.default_rng(5).rayleigh(1.0, N)
ALPHA_STAR = 20.0
P_STAR = 0.9


def _evaluator(keys):
    """``evaluate(values) -> Evaluation`` of the synthetic ensemble, with its exact Jacobian."""

    def evaluate(values):
        v = dict(zip(keys, values, strict=True))
        dx = v.get("spacecraft.cp_offset_m", 0.05)
        j = v.get("spacecraft.transverse_inertia_kg_m2", 0.012)
        s = v.get("initial.rates.sigma_deg_s", 1.0)
        swing_deg = s * R * np.sqrt(j / (KAPPA * dx))
        tumbling = swing_deg >= 180.0  # turned over: α_max = 180°, no gradient
        alpha = np.deg2rad(np.minimum(swing_deg, 180.0))
        d_alpha = {  # dα/dθ [rad per unit]
            "spacecraft.cp_offset_m": -0.5 * alpha / dx,
            "spacecraft.transverse_inertia_kg_m2": 0.5 * alpha / j,
            "initial.rates.sigma_deg_s": alpha / s,
        }
        jacobian = np.stack([np.where(tumbling, 0.0, -np.sin(alpha) * d_alpha[key]) for key in keys], axis=1)
        return Evaluation(np.asarray(values, float), np.cos(alpha), jacobian, np.zeros(N, bool), 0.0)

    return evaluate


def _closed_form_dx(j, p):
    return -2.0 * j * math.log(1.0 - p) / (KAPPA * ALPHA_STAR**2)


def _relative_error_of_sample(p):
    """1σ relative error of a Δx found from n samples: δP = sqrt(p(1−p)/n), dP/d ln Δx = −(1−p) ln(1−p)."""
    return math.sqrt(p * (1 - p) / N) / (-(1 - p) * math.log(1 - p))


def test_smoothed_probability_tends_to_the_exact_one_and_its_gradient_to_the_density():
    evaluate = _evaluator(("spacecraft.cp_offset_m",))
    e = evaluate([0.05])
    exact = exact_probability(e.cos_alpha_max, e.failed, ALPHA_STAR)[0]
    p_small, gradient, effective = smoothed_probability(e.cos_alpha_max, e.jacobian, e.failed, ALPHA_STAR, 0.05)
    assert abs(p_small - exact) < 2e-3
    assert effective > 50
    # dP/dΔx of the closed form P = 1 − exp(−α*² κ Δx/(2J)), within the kernel estimate's noise
    rate = ALPHA_STAR**2 * KAPPA / (2 * 0.012)
    analytic = rate * math.exp(-rate * 0.05)
    p_wide, gradient_wide, _ = smoothed_probability(e.cos_alpha_max, e.jacobian, e.failed, ALPHA_STAR, 0.5)
    assert gradient_wide[0] == pytest.approx(analytic, rel=0.05)


def test_smoothed_gradient_matches_central_differences_of_the_smoothed_probability():
    keys = ("spacecraft.cp_offset_m", "spacecraft.transverse_inertia_kg_m2")
    evaluate = _evaluator(keys)
    values = np.array([0.05, 0.012])
    e = evaluate(values)
    _, gradient, _ = smoothed_probability(e.cos_alpha_max, e.jacobian, e.failed, ALPHA_STAR, 1.0)
    for j in range(2):
        h = 1e-5 * values[j]
        up, down = values.copy(), values.copy()
        up[j] += h
        down[j] -= h
        p_up = smoothed_probability(evaluate(up).cos_alpha_max, None, e.failed, ALPHA_STAR, 1.0)[0]
        p_down = smoothed_probability(evaluate(down).cos_alpha_max, None, e.failed, ALPHA_STAR, 1.0)[0]
        assert gradient[j] == pytest.approx((p_up - p_down) / (2 * h), rel=1e-6)


def test_minimising_the_margin_finds_the_corner_of_the_closed_form():
    keys = ("spacecraft.cp_offset_m", "spacecraft.transverse_inertia_kg_m2")
    settings = OptimiserSettings(safety_sigmas=0.0, temperature_final_deg=0.2)
    result = optimise(
        _evaluator(keys), keys, [0.005, 0.008], [0.3, 0.03], [0.05, 0.012], [1.0, 0.0], ALPHA_STAR, P_STAR, N, settings
    )
    assert result.status == "converged", result.message
    assert result.held == {"spacecraft.transverse_inertia_kg_m2": "lower"}
    assert result.values[1] == pytest.approx(0.008)
    expected = _closed_form_dx(0.008, P_STAR)
    assert result.values[0] == pytest.approx(expected, rel=3 * _relative_error_of_sample(P_STAR))
    assert result.iterations < 25


def test_the_safety_margin_aims_above_p_star():
    keys = ("spacecraft.cp_offset_m",)
    result = optimise(_evaluator(keys), keys, [0.005], [0.3], [0.05], [1.0], ALPHA_STAR, P_STAR, N)
    assert result.p_target == pytest.approx(target_probability(P_STAR, N, 2.0))
    assert result.p_target > P_STAR
    expected = _closed_form_dx(0.012, result.p_target)
    assert result.values[0] == pytest.approx(expected, rel=3 * _relative_error_of_sample(result.p_target))


def test_the_inverse_problem_finds_the_largest_tolerated_scale():
    keys = ("initial.rates.sigma_deg_s",)
    settings = OptimiserSettings(safety_sigmas=0.0, temperature_final_deg=0.2)
    result = optimise(_evaluator(keys), keys, [0.1], [5.0], [1.0], [-1.0], ALPHA_STAR, P_STAR, N, settings)
    assert result.status == "converged", result.message
    expected = math.sqrt(ALPHA_STAR**2 * KAPPA * 0.05 / (-2 * 0.012 * math.log(1 - P_STAR)))
    # ln s enters like −½ ln Δx: half the relative error of Δx
    assert result.values[0] == pytest.approx(expected, rel=1.5 * _relative_error_of_sample(P_STAR))


def test_an_infeasible_box_is_reported_with_the_best_probability():
    keys = ("spacecraft.cp_offset_m",)
    upper = 0.5 * _closed_form_dx(0.012, P_STAR)  # half the margin the requirement needs
    result = optimise(_evaluator(keys), keys, [0.005], [upper], [0.01], [1.0], ALPHA_STAR, P_STAR, N)
    assert result.status == "infeasible"
    assert result.message.startswith("infeasible: best P = ")
    assert "(upper bound)" in result.message
    assert result.values[0] == pytest.approx(upper)
    best = 1.0 - math.exp(-(ALPHA_STAR**2) * KAPPA * upper / (2 * 0.012))
    assert result.history[-1].p_exact == pytest.approx(best, abs=4 * math.sqrt(best * (1 - best) / N))


def test_a_start_far_outside_the_requirement_recovers_without_gradient():
    """At Δx = 0.005 every realisation swings far beyond α*: no gradient, the step follows the objective."""
    keys = ("spacecraft.cp_offset_m",)
    settings = OptimiserSettings(safety_sigmas=0.0, temperature_final_deg=0.2, iterations=60)
    result = optimise(_evaluator(keys), keys, [0.0001], [0.3], [0.0001], [1.0], ALPHA_STAR, P_STAR, N, settings)
    assert result.status == "converged", result.message
    assert result.history[0].p_smoothed < 0.01
    assert result.values[0] == pytest.approx(_closed_form_dx(0.012, P_STAR), rel=3 * _relative_error_of_sample(P_STAR))
