"""Forward-mode design gradients through the ensemble's while_loop against central differences.

The full spatial model (aerodynamic + gravity-gradient torques, Rayleigh tip-off in a random
direction, α0 = 10°) over 1200 s. Every design variable kind is differentiated at once: Δx, J_n
(J_y = J_z), J_x, the altitude H (density, speed and orbital rate of the table atmosphere) and the
tip-off scale σ (inside the draw: common random numbers).

1. ``∂ cos α_max/∂θ`` per realisation against central differences of the same realisations
   (relative step 1e-6, where the discrepancy of a smooth realisation is round-off, about 1e-8;
   a realisation whose step structure changes inside ±h (a face crossing appearing) jumps by the
   discretisation error, so the test asks for agreement in 95 % of them and bounds the rest).
2. The gradient of the smoothed requirement P_τ against central differences of P_τ itself on the
   same realisations (P_τ is smooth in θ: every α_i is).
3. The study kind in mode sensitivities (the same model and realisations, so the same compiled
   program): its reported ∂P/∂θ against its own central-difference column, and their signs.
"""

import copy

import numpy as np
import pytest

import aerostab
from aerostab.design.problem import DesignProblem
from aerostab.design.requirement import smoothed_probability
from aerostab.study.build import build_integrator, build_model, build_tip_off
from aerostab.study.loader import load_study

KEYS = (
    "spacecraft.cp_offset_m",
    "spacecraft.transverse_inertia_kg_m2",
    "spacecraft.inertia_x_kg_m2",
    "orbit.altitude_km",
    "initial.rates.sigma_deg_s",
)
VALUES = np.array([0.055, 0.012, 0.0033, 365.5, 0.3])  # 365.5 km: between nodes of the 1 km density table
STUDY = {
    "name": "gradients",
    "kind": "design_optimisation",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 365.5, "inclination_deg": 51.6},
    "environment": {"atmosphere": "gost4401-81", "corotation": False, "torques": ["aerodynamic", "gravity_gradient"]},
    "initial": {"alpha0_deg": 10.0, "plane_angle_deg": 30.0, "rates": {"law": "rayleigh", "sigma_deg_s": 0.3}},
    "simulation": {"step_s": 10.0},
    "design": {
        "mode": "sensitivities",
        "variables": {key: {"min": 0.5 * v, "max": 1.5 * v} for key, v in zip(KEYS, VALUES, strict=True)},
        "requirement": {"alpha_star_deg": 30.0, "p_star": 0.9, "horizon_s": 1200.0},
    },
}


@pytest.fixture(scope="module")
def problem():
    study = load_study(STUDY).cases[0].study
    return DesignProblem(
        build_model(study), build_tip_off(study.initial), KEYS, 7, 256, 1200.0, build_integrator(study.simulation)
    )


@pytest.fixture(scope="module")
def at_values(problem):
    return problem.evaluate(VALUES)


def _central(problem, j, h):
    up, down = VALUES.copy(), VALUES.copy()
    up[j] += h
    down[j] -= h
    return problem.evaluate(up, jacobian=False), problem.evaluate(down, jacobian=False)


@pytest.mark.parametrize("j", range(len(KEYS)), ids=KEYS)
def test_forward_mode_jacobian_matches_central_differences(problem, at_values, j):
    h = 1e-6 * VALUES[j]
    up, down = _central(problem, j, h)
    fd = (up.cos_alpha_max - down.cos_alpha_max) / (2 * h)
    ad = at_values.jacobian[:, j]
    scale = np.max(np.abs(fd))
    assert scale > 0
    error = np.abs(ad - fd) / scale
    assert np.quantile(error, 0.95) < 1e-5
    assert np.max(error) < 0.2  # a realisation that changes its step structure inside ±h


def test_smoothed_requirement_gradient_matches_central_differences(problem, at_values):
    temperature = 2.0
    args = (at_values.failed, 30.0, temperature)
    _, gradient, effective = smoothed_probability(at_values.cos_alpha_max, at_values.jacobian, *args)
    assert effective > 10  # realisations near α*: a gradient worth checking
    for j in range(len(KEYS)):
        h = 1e-4 * VALUES[j]
        up, down = _central(problem, j, h)
        p_up = smoothed_probability(up.cos_alpha_max, None, *args)[0]
        p_down = smoothed_probability(down.cos_alpha_max, None, *args)[0]
        assert gradient[j] == pytest.approx((p_up - p_down) / (2 * h), rel=2e-3, abs=1e-6 / VALUES[j]), KEYS[j]


def test_sensitivities_mode_reports_gradients_with_their_central_differences(tmp_path):
    study = copy.deepcopy(STUDY)
    study["design"]["optimiser"] = {"realisations": 256, "seed": 7}
    study["design"]["verification"] = {"realisations": 256, "seed": 8}
    run = aerostab.run_study(study, out=tmp_path / "out")
    case = run.summary["cases"][0]
    assert case["status"] == "sensitivities"
    assert case["iterations"] == 0
    variables = case["sensitivities"]["variables"]
    assert variables["spacecraft.cp_offset_m"]["dP_per_unit"] > 0  # more margin, more probability
    assert variables["spacecraft.transverse_inertia_kg_m2"]["dP_per_unit"] < 0
    assert variables["orbit.altitude_km"]["dP_per_unit"] < 0  # thinner air, less restoring torque
    assert variables["initial.rates.sigma_deg_s"]["dP_per_unit"] < 0
    for key, entry in variables.items():
        assert entry["dP_per_unit"] == pytest.approx(entry["fd_dP_per_unit"], rel=1e-3, abs=1e-6 / entry["value"]), key
        assert entry["elasticity"] == pytest.approx(entry["value"] * entry["dP_per_unit"])
