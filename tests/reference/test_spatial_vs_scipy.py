"""Spatial motion with all torques (aerodynamic + gravity gradient) over one orbit against SciPy
DOP853 on an independent numpy model (see ``independent_reference.py``).

The reference integrates segment by segment between face crossings (event location), with a
smooth right-hand side on each: plain DOP853 across the kinks of |ê_i| only reaches ~1.5e-6°
at rtol = 1e-11 (measured), which is worse than the engine at h = 0.5 s. Measured at h = 0.5 s,
one orbit (5400 s): max |Δα| = 4.3e-8° (co-rotation off) and 4.5e-8° (on), body rates to 6e-10
relative, α_max to 5e-10° and 1.3e-9°; the reference's own error (rtol 1e-12 vs 1e-13) is
≤ 2e-9°. The step study (slow test) gives 1.2e-5°, 7.5e-7°, 4.3e-8°, 2.3e-9° at h = 2, 1,
0.5, 0.25 s (orders 3.9-4.2).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from independent_reference import SpatialReference, state_from_engine
from scipy.optimize import minimize_scalar

import aerostab as A
from aerostab.environment import CircularOrbit, Environment

simulate = eqx.filter_jit(A.simulate)

ALTITUDE_M = 330e3
INCLINATION_RAD = np.deg2rad(51.6)
RAAN_RAD = 0.4
HORIZON_S = 5400.0
STEP_S = 0.5
ALPHA_TOLERANCE_DEG = 2e-7  # ~4x the measured max |Δα| at h = 0.5 s
ALPHA_MAX_TOLERANCE_DEG = 2e-8  # measured 5e-10° (no co-rotation) and 1.3e-9° (co-rotation)
GRID_S = np.arange(0.0, HORIZON_S + 1e-9, 10.0)


def build(corotation):
    spacecraft = A.spacecraft_from_preset("samsat-qb50")
    orbit = CircularOrbit(ALTITUDE_M, INCLINATION_RAD, RAAN_RAD, corotation=corotation)
    model = A.AttitudeModel(spacecraft, Environment(orbit), (A.AerodynamicTorque(), A.GravityGradientTorque()))
    # α0 = 15° in a plane turned 0.5 rad from the orbit plane, tip-off rates relative to the
    # orbital frame: the motion is fully spatial (roll, precession, ~70 face crossings per orbit)
    y0 = A.initial_state(
        model, np.deg2rad(15.0), np.deg2rad([0.3, 0.6, -0.5]), plane_angle_rad=0.5, argument_of_latitude_rad=0.7
    )
    reference = SpatialReference(
        size_m=(0.3, 0.1, 0.1),
        inertia=np.diag([0.0033, 0.012, 0.012]),
        cp_offset_m=0.055,
        drag_coefficient=2.2,
        altitude_m=ALTITUDE_M,
        inclination_rad=INCLINATION_RAD,
        raan_rad=RAAN_RAD,
        corotation=corotation,
    )
    return model, y0, reference


def engine_alpha(model, states):
    return np.asarray(jax.vmap(lambda y: A.angle_of_attack_and_spin(model, y)[0])(jnp.asarray(states)))


_cache = {}


def solved(corotation, step_s=STEP_S):
    key = (corotation, step_s)
    if key not in _cache:
        model, y0, reference = build(corotation)
        if corotation not in _cache:
            _cache[corotation] = reference.solve_piecewise(state_from_engine(y0), HORIZON_S, rtol=1e-12, atol=1e-14)
        result = simulate(model, y0, HORIZON_S, A.Integrator(step_s=step_s), keep_history=True)
        states = A.interpolate_history(result.history_t_s, result.history_state, result.history_rate, GRID_S)
        _cache[key] = (model, reference, _cache[corotation], result, states)
    return _cache[key]


@pytest.mark.parametrize("corotation", [False, True], ids=["no-corotation", "corotation"])
def test_angle_of_attack_matches_dop853(corotation):
    model, reference, solution, result, states = solved(corotation)
    assert not bool(result.failed) and float(result.final_time_s) == pytest.approx(HORIZON_S, abs=1e-9)
    assert int(result.crossings) > 20 and int(result.unlocated_crossings) == 0
    x_ref = solution(GRID_S)
    alpha_ref = reference.alpha(x_ref)
    assert np.ptp(np.rad2deg(alpha_ref)) > 30  # a real oscillation, not a quiet equilibrium
    alpha_error_deg = np.rad2deg(np.max(np.abs(engine_alpha(model, states) - alpha_ref)))
    assert alpha_error_deg < ALPHA_TOLERANCE_DEG
    rate_error = np.max(np.abs(states[:, 4:7] - x_ref[:, 9:12]))
    assert rate_error < 5e-9 * np.max(np.abs(x_ref[:, 9:12]))  # measured 7.5e-10 relative (8e-12 rad/s)
    np.testing.assert_allclose(states[:, 8], x_ref[:, 12], rtol=1e-12)


def _reference_alpha_max(reference, solution):
    """Maximum of α over the reference's dense output [rad] and its time [s]."""
    fine = np.arange(0.0, HORIZON_S, 1.0)
    t_peak = fine[np.argmax(reference.alpha(solution(fine)))]
    best = minimize_scalar(
        lambda t: -reference.alpha(solution(t))[0],
        bounds=(t_peak - 1.0, t_peak + 1.0),
        method="bounded",
        options={"xatol": 1e-6},
    )
    return -best.fun, best.x


@pytest.mark.parametrize("corotation", [False, True], ids=["no-corotation", "corotation"])
def test_alpha_max_matches_dop853(corotation):
    """The engine's α_max (cubic Hermite on every step) = the maximum of the reference's dense output."""
    model, reference, solution, result, _ = solved(corotation)
    alpha_max_rad, alpha_max_time_s = _reference_alpha_max(reference, solution)
    assert np.rad2deg(abs(float(result.alpha_max_rad) - alpha_max_rad)) < ALPHA_MAX_TOLERANCE_DEG
    assert float(result.alpha_max_time_s) == pytest.approx(alpha_max_time_s, abs=0.05)


@pytest.mark.slow
def test_spatial_fourth_order():
    """Step study on the spatial case (co-rotation off): max |Δα| falls as h⁴."""
    errors = []
    for step in (2.0, 1.0, 0.5, 0.25):
        model, reference, solution, _, states = solved(False, step)
        errors.append(np.max(np.abs(engine_alpha(model, states) - reference.alpha(solution(GRID_S)))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.5) & (orders < 4.5)), orders


def test_stepping_until_the_horizon_needs_no_step_budget():
    """``Integrator(until_horizon=True)`` (the Monte Carlo's stepping) against the same DOP853 reference.

    With a budget of only 5 extra scan iterations the fixed-length scan cannot land on the ~70
    crossings (it reports them as unlocated, and its α_max error grows by orders of magnitude);
    the while-loop stepping lands on all of them and is as accurate as the fully budgeted scan.
    """
    model, reference, solution, result, _ = solved(False)
    short = simulate(model, result.history_state[0], HORIZON_S, A.Integrator(step_s=STEP_S, extra_steps=5))
    until = simulate(model, result.history_state[0], HORIZON_S, A.Integrator(step_s=STEP_S, until_horizon=True))
    assert int(short.unlocated_crossings) > 20
    assert int(until.unlocated_crossings) == 0 and int(until.crossings) == int(result.crossings)
    assert not bool(until.failed) and float(until.final_time_s) == pytest.approx(HORIZON_S, abs=1e-9)
    np.testing.assert_allclose(np.asarray(until.final_state), np.asarray(result.final_state), rtol=0, atol=1e-13)
    assert abs(float(until.alpha_max_rad) - float(result.alpha_max_rad)) < 1e-13
    with pytest.raises(ValueError, match="keep_history"):
        A.simulate(model, result.history_state[0], 10.0, A.Integrator(until_horizon=True), keep_history=True)


# corotation's case is slow (21 s cold): corotation against DOP853 stays in CI (test_angle_of_attack_matches_dop853)
@pytest.mark.parametrize(
    "corotation", [False, pytest.param(True, marks=pytest.mark.slow)], ids=["no-corotation", "corotation"]
)
def test_tsit5_alpha_max_and_fifth_order(corotation):
    """Tsitouras 5(4) landing on crossings (the Monte Carlo's method) against the same DOP853 reference.

    Measured body-rate errors at the end of the orbit for h = 12, 6, 3 s: 8.7e-9, 2.8e-10, 8.1e-12
    rad/s without co-rotation (orders 4.98, 5.09: the second-order crossing prediction keeps the
    kinks below the tableau's error); with co-rotation 9.0e-10, 9.0e-11, 3.8e-12 (orders 3.3, 4.6:
    a face that only grazes zero — the crossing count changes from 88 to 86 with h — is located
    or not depending on the step). α_max (quintic Hermite) at h = 8 s: 7.9e-8° and 1.3e-7°.
    """
    model, reference, solution, result, _ = solved(corotation)
    y0 = result.history_state[0]
    final_reference = solution(np.array([HORIZON_S]))[0]
    errors = []
    for step in (12.0, 6.0, 3.0):
        run = simulate(model, y0, HORIZON_S, A.Integrator(step_s=step, method="tsit5", until_horizon=True))
        assert not bool(run.failed) and int(run.unlocated_crossings) == 0
        errors.append(np.max(np.abs(np.asarray(run.final_state)[4:7] - final_reference[9:12])))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    if corotation:
        assert errors[-1] < 2e-11 and np.all(orders > 3.0), (errors, orders)
    else:
        assert np.all((orders > 4.7) & (orders < 5.4)), (errors, orders)

    run = simulate(model, y0, HORIZON_S, A.Integrator(step_s=8.0, method="tsit5", until_horizon=True))
    assert np.rad2deg(abs(float(run.alpha_max_rad) - _reference_alpha_max(reference, solution)[0])) < 1e-6


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="method"):
        A.Integrator(method="euler")
