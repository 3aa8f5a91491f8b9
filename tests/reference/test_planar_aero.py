"""Planar limit of the spatial model (docs/models.md#equations-of-motion): α_max against the energy integral of moment
(1), and the order of the crossing-locating integrator against that exact reference.

Set-up: body z on the orbit normal (``initial_state`` with plane angle 0), a pitch rate only
(about body z, relative to the orbital frame), aerodynamic torque alone, no co-rotation, no
decay. The orbital frame turns uniformly about the orbit normal, body z stays on it and
``ω × Jω = 0``, so the signed tilt β of body x from the flow obeys ``β̈ = M_α`` exactly, with
``ê = (cos β, −sin β, 0)``: φ = ±90°, ``|sin φ| + |cos φ| = 1``. M_α is odd in β, so the
turning points on both sides have the same |β| and the energy integral

    α̇²/2 − ∫_{α0}^{α} M_α(α') dα' = α̇0²/2

gives α_max (scipy quadrature + root finding), whatever the sign of the initial rate.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from independent_reference import EARTH_RADIUS_M, MU_M3_S2, gost_density
from scipy.integrate import quad
from scipy.optimize import brentq

import aerostab as A
from aerostab.environment import CircularOrbit, Environment

ALTITUDE_M = 330e3
HORIZON_S = 2500.0  # beyond the first turning point of every case (and ~2 small-swing periods)
#: (α0 [deg], pitch rate relative to the orbital frame [deg/s]); α_max from 40° to 126°
CASES = [(15.0, 0.3), (15.0, 0.5), (30.0, 0.6), (5.0, 0.8), (15.0, 0.9), (10.0, 0.95), (20.0, -0.5)]
STEPS_S = (4.0, 2.0, 1.0)


def moment_1(alpha, m0, side_ratio):
    """Moment characteristic (1) with |sin φ| + |cos φ| = 1 [1/s²]."""
    return m0 * (abs(np.cos(alpha)) + side_ratio * np.sin(alpha)) * np.sin(alpha)


def energy_integral_alpha_max(alpha0, rate, m0, side_ratio):
    """Root of α̇0²/2 + ∫_{α0}^{α} M_α = 0 on (α0, π); the kink of |cos α| is split out."""

    def work(alpha):
        points = [np.pi / 2] if alpha0 < np.pi / 2 < alpha else None
        value, _ = quad(
            moment_1, alpha0, alpha, args=(m0, side_ratio), points=points, epsabs=1e-16, epsrel=1e-14, limit=200
        )
        return value

    return brentq(lambda alpha: 0.5 * rate**2 + work(alpha), alpha0, np.pi, xtol=1e-15, rtol=4 * np.finfo(float).eps)


@pytest.fixture(scope="module")
def setup():
    spacecraft = A.spacecraft_from_preset("samsat-qb50")
    orbit = CircularOrbit(ALTITUDE_M, np.deg2rad(51.6), 0.4, corotation=False)
    model = A.AttitudeModel(
        spacecraft, Environment(orbit, A.load_table_atmosphere("gost4401-81")), (A.AerodynamicTorque(),)
    )
    y0 = jnp.stack(
        [
            A.initial_state(model, np.deg2rad(a0), (0.0, 0.0, np.deg2rad(rate)), argument_of_latitude_rad=0.3)
            for a0, rate in CASES
        ]
    )
    # the reference, from the formulas of docs/models.md only: m0 = −Δx c0 S q / J_n, q = ρ V²/2, V = sqrt(μ/(R_E+H))
    speed = np.sqrt(MU_M3_S2 / (EARTH_RADIUS_M + ALTITUDE_M))
    q = 0.5 * gost_density(ALTITUDE_M) * speed**2
    m0 = -0.055 * 2.2 * (0.1 * 0.1) * q / 0.012
    reference = np.array([energy_integral_alpha_max(np.deg2rad(a0), np.deg2rad(abs(r)), m0, 3.0) for a0, r in CASES])
    return model, y0, reference


_runs = {}


def run(model, y0, step_s, locate):
    """α_max etc. for all cases at one step (one compiled, vmapped function per setting)."""
    key = (step_s, locate)
    if key not in _runs:
        integrator = A.Integrator(step_s=step_s, locate_face_crossings=locate)
        _runs[key] = jax.jit(jax.vmap(lambda y: A.simulate(model, y, HORIZON_S, integrator)))(y0)
    return _runs[key]


def test_alpha_max_matches_energy_integral(setup):
    """α_max of the spatial engine = energy integral of (1) (measured: ≤ 1.1e-8° at h = 1 s)."""
    model, y0, reference = setup
    result = run(model, y0, 1.0, True)
    assert np.rad2deg(reference).min() < 45 and np.rad2deg(reference).max() > 120
    assert not np.any(result.failed)
    np.testing.assert_allclose(np.asarray(result.final_time_s), HORIZON_S, rtol=0, atol=1e-9)
    error_deg = np.rad2deg(np.abs(np.asarray(result.alpha_max_rad) - reference))
    assert error_deg.max() < 1e-6, error_deg
    # the integrator did land on the face crossings (β = 0 and, for the large swings, α = 90°)
    assert np.all(np.asarray(result.crossings) > 0)
    assert np.all(np.asarray(result.unlocated_crossings) == 0)


def test_crossing_location_restores_fourth_order(setup):
    """α_max error vs the exact reference: ~h⁴ when steps land on face crossings, ~h² without.

    Measured (max over the cases, h = 4, 2, 1 s): landing 2.8e-6°, 1.6e-7°, 1.1e-8° (orders 4.2,
    3.9); plain RK4 7.5e-3°, 1.6e-3°, 4.5e-4° (least-squares order 2.0). The kink of |cos α| at
    α = 90° (C⁰ in the right-hand side) is what a plain step cannot cross accurately.
    """
    model, y0, reference = setup
    errors = {}
    for locate in (True, False):
        errors[locate] = np.array(
            [np.abs(np.asarray(run(model, y0, h, locate).alpha_max_rad) - reference).max() for h in STEPS_S]
        )
    located, plain = errors[True], errors[False]
    located_orders = np.log2(located[:-1] / located[1:])
    plain_order = np.polyfit(np.log(STEPS_S), np.log(plain), 1)[0]
    assert np.all((located_orders > 3.5) & (located_orders < 4.5)), located_orders
    assert 1.5 < plain_order < 3.0, plain_order
    assert np.all(plain > 100 * located)
    assert np.all(np.asarray(run(model, y0, STEPS_S[0], False).crossings) == 0)
