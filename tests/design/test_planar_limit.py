"""The optimiser's Δx in the exact planar limit equals the closed form within its Monte Carlo error.

Planar limit: the tip-off is a pitch rate only (``ω_z ~ N(0, σ²)`` relative to the orbital frame,
``ω_x = ω_y = 0``), α0 = 0 in the orbit plane, the aerodynamic torque only, a circular orbit
(fixed density), the atmosphere at rest. The motion stays in the orbit plane with the flow in
the body x–y plane. The body turns at ω_z about the orbit normal and the flow direction turns with
the orbital frame at the constant ω_orb, so ``α̇ = ω_z − ω_orb`` and ``α̈ = ω̇_z = M_z/J_z``: no orbit
rate enters the dynamics of α. Moment (1) at φ = 90° (|sin φ| + |cos φ| = 1) is exact:

    α̈ = m0 (|cos α| + k_s sin α) sin α,   m0 = −Δx c0 S q/J_z   (S = b², k_s = l/b).

Energy integral: ``½α̇² − ∫_0^α M dα = ½α̇0²``, so the first turning point α_max satisfies
``½α̇0² = W(α_max)`` with ``W(A) = −∫_0^A M dα = −m0 [G(A) + k_s S(A)]``,
``G(A) = sin²A/2`` (A ≤ 90°), ``S(A) = A/2 − sin 2A/4``. W grows on [0, π], hence
``α_max < α* ⇔ |α̇0| < sqrt(2W(α*))``; the motion is periodic, so the maximum over any horizon
beyond the first swing is the same. With |α̇0| half-normal(σ):

    P(α_max < α*) = erf(sqrt(W(α*))/σ).

W is linear in Δx, ``W(α*) = Δx·w1`` with ``w1 = c0 S q/J_z · [G(α*) + k_s S(α*)]``, so the
requirement ``P ≥ p*`` holds from

    Δx* = σ² erfinv(p*)² / w1,

and ``dP/d ln Δx = (x/√π) e^(−x²)``, ``x = erfinv(p*)``: an error δP of the Monte Carlo estimate is
an error ``δP/(dP/d ln Δx)`` of ln Δx. The optimiser runs with ``safety_sigmas = 0`` (it aims at p*
itself); its Δx must be within 3 such standard errors of Δx*, and the verification's P̂ at it
within 3 binomial standard errors of the closed form there.
"""

import math

import numpy as np
import pytest
from scipy.special import erf, erfinv

import aerostab
from aerostab.study.build import circular_flow

ALPHA_STAR_DEG = 20.0
P_STAR = 0.9
SIGMA_DEG_S = 0.05
N_OPTIMISER = 10_000
N_VERIFICATION = 10_000

STUDY = {
    "name": "planar-limit",
    "kind": "design_optimisation",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 380, "inclination_deg": 51.6, "decay": False},
    "environment": {"atmosphere": "gost4401-81", "corotation": False, "torques": ["aerodynamic"]},
    "initial": {
        "alpha0_deg": 0.0,
        "plane_angle_deg": 0.0,
        "rates": {"law": "normal", "frame": "orbital", "three_sigma_deg_s": {"x": 0, "y": 0, "z": 3 * SIGMA_DEG_S}},
    },
    "simulation": {"step_s": 10.0, "method": "rk4"},
    "design": {
        "variables": {"spacecraft.cp_offset_m": {"min": 0.005, "max": 0.14}},
        "requirement": {"alpha_star_deg": ALPHA_STAR_DEG, "p_star": P_STAR, "horizon_s": 1200.0},
        "objective": {"minimise": "spacecraft.cp_offset_m"},
        "optimiser": {"realisations": N_OPTIMISER, "seed": 1, "safety_sigmas": 0.0},
        "verification": {"realisations": N_VERIFICATION, "seed": 2},
    },
}


def _w1() -> float:
    """W(α*)/Δx [1/(s² m)] of the planar energy integral (module docstring)."""
    l, b, j_z, c0 = 0.3, 0.1, 0.012, 2.2  # SamSat-QB50
    q = float(circular_flow("gost4401-81", [380.0])["dynamic_pressure_Pa"][0])
    a = math.radians(ALPHA_STAR_DEG)
    g = math.sin(a) ** 2 / 2.0
    s = a / 2.0 - math.sin(2.0 * a) / 4.0
    return c0 * b * b * q / j_z * (g + (l / b) * s)


def _closed_form_probability(dx: float) -> float:
    return float(erf(math.sqrt(dx * _w1()) / math.radians(SIGMA_DEG_S)))


@pytest.fixture(scope="module")
def planar_run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("planar") / "out")


def test_optimal_margin_equals_the_closed_form(planar_run):
    case = planar_run.summary["cases"][0]
    assert case["status"] == "converged", case["message"]
    x = float(erfinv(P_STAR))
    expected = math.radians(SIGMA_DEG_S) ** 2 * x * x / _w1()
    slope = x / math.sqrt(math.pi) * math.exp(-x * x)  # dP/d ln Δx
    relative_error = math.sqrt(P_STAR * (1 - P_STAR) / N_OPTIMISER) / slope
    found = case["optimum"]["spacecraft.cp_offset_m"]
    assert found == pytest.approx(expected, rel=3 * relative_error)


def test_verification_matches_the_closed_form_at_the_optimum(planar_run):
    case = planar_run.summary["cases"][0]
    dx = case["optimum"]["spacecraft.cp_offset_m"]
    p = _closed_form_probability(dx)
    verification = case["verification"]
    assert verification["realisations"] == N_VERIFICATION
    assert verification["probability"] == pytest.approx(p, abs=3 * math.sqrt(p * (1 - p) / N_VERIFICATION))
    # the tightness design (5 % less margin) is below p* in the closed form too
    tight = case["tightness"]["values"]["spacecraft.cp_offset_m"]
    assert tight == pytest.approx(0.95 * dx)
    assert _closed_form_probability(tight) < P_STAR


def test_the_verification_uses_its_own_realisations_and_the_exact_indicator(planar_run):
    """An independent plain ensemble at the optimum, the verification seed, α_max < α* counted."""
    case = planar_run.summary["cases"][0]
    study = planar_run.study.cases[0].study
    from aerostab.design.verification import designed_model
    from aerostab.montecarlo import run_ensemble
    from aerostab.study.build import build_integrator, build_model, build_tip_off

    keys = ("spacecraft.cp_offset_m",)
    model, tip_off = designed_model(build_model(study), build_tip_off(study.initial), keys, [case["optimum"][keys[0]]])
    integrator = build_integrator(study.simulation)
    own = run_ensemble(model, tip_off, 2, N_VERIFICATION, 1200.0, integrator, progress=False)
    other = run_ensemble(model, tip_off, 1, N_VERIFICATION, 1200.0, integrator, progress=False)
    exact = float(np.mean(np.rad2deg(own.alpha_max_rad) < ALPHA_STAR_DEG))
    assert case["verification"]["seed"] == 2 != study.design.optimiser.seed
    assert case["verification"]["probability"] == exact
    # the optimiser's realisations are other draws: not one tip-off rate in common
    assert not np.intersect1d(own.initial_rates_rad_s[:, 2], other.initial_rates_rad_s[:, 2]).size
