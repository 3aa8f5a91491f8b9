"""The averaged aerodynamic torque (2) against moment_averaged, against the φ-average of the box torque (1)
by quadrature, its direction, its frozen-sign kink and its registration (docs/models.md#torques)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import aerostab as A
from aerostab.analytic.moment import moment_averaged
from aerostab.dynamics import environment_at
from aerostab.environment import CircularOrbit, Environment
from aerostab.torques import TORQUES, AveragedAerodynamicTorque

rng = np.random.default_rng(15)
SPACECRAFT = A.spacecraft_from_preset("samsat-218d")  # J_y = J_z = J_n = 0.025 kg·m², Δx = 0.05 m, k_s = 3
ENVIRONMENT = Environment(CircularOrbit(270e3, np.deg2rad(51.6), 0.0, corotation=False))
#: q_BN = 1, ω = 0, H = 270 km, u = 0: only its dynamic pressure is used, the flow is set per test
_, ENV = environment_at(A.AttitudeModel(SPACECRAFT, ENVIRONMENT, ()), jnp.array([1.0, 0, 0, 0, 0, 0, 0, 270e3, 0]))
Q_PA = float(ENV.dynamic_pressure_Pa)
M0 = -0.05 * 2.2 * 0.01 * Q_PA / 0.025  # −Δx c0 S q / J_n [1/s²], by hand from the preset's numbers
J_N = 0.025


def sample(e, face_signs=None):
    e = jnp.asarray(e, dtype=float)
    signs = jnp.sign(e) if face_signs is None else jnp.asarray(face_signs, dtype=float)
    return eqx.tree_at(lambda s: (s.flow_direction_B, s.face_signs), ENV, (e, signs))


def flow(alpha, phi):
    """ê = (cos α, sin α sin φ, sin α cos φ) (docs/models.md#spacecraft-and-frames)."""
    return np.array([np.cos(alpha), np.sin(alpha) * np.sin(phi), np.sin(alpha) * np.cos(phi)])


def increase_alpha(alpha, phi):
    """Unit axis about which a positive rotation increases α: (ê × e_x)/sin α."""
    return np.cross(flow(alpha, phi), [1.0, 0.0, 0.0]) / np.sin(alpha)


def torque(torque_fn, alpha, phi, spacecraft=SPACECRAFT):
    return np.asarray(torque_fn(0.0, None, sample(flow(alpha, phi)), spacecraft))


def test_magnitude_is_moment_averaged_2():
    averaged = AveragedAerodynamicTorque()
    for alpha, phi in zip(rng.uniform(1e-3, np.pi - 1e-3, 100), rng.uniform(-np.pi, np.pi, 100), strict=True):
        M = torque(averaged, alpha, phi)
        expected = float(moment_averaged(alpha, M0, 3.0))
        assert np.linalg.norm(M) / J_N == pytest.approx(abs(expected), rel=1e-12)
        assert M @ increase_alpha(alpha, phi) / J_N == pytest.approx(expected, rel=1e-12)


def test_equals_the_phi_average_of_the_box_torque():
    """Gauss–Legendre over each quarter of [0, 2π) (|sin φ| + |cos φ| is smooth between its kinks at kπ/2):
    4 × 32 = 128 nodes, exact to rounding for the trigonometric integrand."""
    nodes, weights = np.polynomial.legendre.leggauss(32)
    quarter = 0.5 * np.pi
    phis = np.concatenate([k * quarter + 0.5 * quarter * (nodes + 1.0) for k in range(4)])
    phi_weights = np.tile(0.5 * quarter * weights, 4) / (2.0 * np.pi)
    box, averaged = A.AerodynamicTorque(), AveragedAerodynamicTorque()
    for alpha in np.deg2rad([5.0, 30.0, 60.0, 89.0, 91.0, 120.0, 170.0]):
        box_mean = sum(
            w * torque(box, alpha, p) @ increase_alpha(alpha, p) for p, w in zip(phis, phi_weights, strict=True)
        )
        for phi in (0.0, 0.7, -2.0):  # (2) does not depend on φ
            assert torque(averaged, alpha, phi) @ increase_alpha(alpha, phi) == pytest.approx(box_mean, rel=1e-12)


def test_restoring_and_no_roll_component():
    averaged = AveragedAerodynamicTorque()
    for alpha, phi in zip(rng.uniform(1e-3, np.pi - 1e-3, 50), rng.uniform(-np.pi, np.pi, 50), strict=True):
        M = torque(averaged, alpha, phi)
        assert M[0] == 0.0 and abs(M @ flow(alpha, phi)) < 1e-14 * np.linalg.norm(M)
        assert M @ increase_alpha(alpha, phi) < 0.0  # Δx > 0: turns α back to 0
        forward = torque(averaged, alpha, phi, SPACECRAFT.with_values(cp_offset_m=-0.02))
        assert forward @ increase_alpha(alpha, phi) > 0.0  # CP ahead of the CM: turns α away from 0


def test_frozen_sign_continues_the_cos_branch_across_90_deg():
    """Over a step frozen with face_signs[0] = +1 the torque is the α < 90° branch, also just past 90°."""
    averaged = AveragedAerodynamicTorque()
    alpha, phi = np.deg2rad(90.5), 0.3
    e = flow(alpha, phi)
    frozen = np.asarray(averaged(0.0, None, sample(e, face_signs=(1.0, 1.0, 1.0)), SPACECRAFT))
    continued = M0 * (np.cos(alpha) + 3.0 * (4.0 / np.pi) * np.sin(alpha)) * np.sin(alpha)
    assert frozen @ increase_alpha(alpha, phi) / J_N == pytest.approx(continued, rel=1e-12)


def test_gradient_is_finite_nose_first():
    """At α = 0 the sin α term (|(ê_y, ê_z)|) has no kink in the torque: ∂M/∂ê = J_n m0 ∂(ê × e_x)/∂ê, finite."""
    jacobian = jax.jacfwd(lambda e: AveragedAerodynamicTorque()(0.0, None, sample(e), SPACECRAFT))(
        jnp.array([1.0, 0, 0])
    )
    expected = J_N * M0 * np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    np.testing.assert_allclose(np.asarray(jacobian), expected, rtol=1e-12, atol=0.0)


def test_registered_by_name_and_lands_on_face_crossings():
    assert TORQUES["aerodynamic_averaged"] is AveragedAerodynamicTorque
    model = A.AttitudeModel(SPACECRAFT, ENVIRONMENT, (AveragedAerodynamicTorque(), A.GravityGradientTorque()))
    assert not ENVIRONMENT.orbit.decay and model.has_face_kinks  # the kink of |cos α| at α = 90°
