"""Aerodynamic torque = moment characteristic (1); projected area against the box's shadow;
gravity gradient against its in-plane law and its potential (docs/models.md#torques)."""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial import ConvexHull

import aerostab as A
from aerostab.environment import EnvironmentSample
from aerostab.torques import projected_area_m2, total_torque

rng = np.random.default_rng(11)
Q_PA = 3.0e-4  # dynamic pressure at ~330 km
ORBITAL_RATE = 1.15e-3


def sample(flow_B, radius_B=(0.0, 1.0, 0.0), q=Q_PA, face_signs=None):
    flow_B = jnp.asarray(flow_B, dtype=float)
    return EnvironmentSample(
        dcm_BN=jnp.eye(3),
        flow_direction_B=flow_B,
        radius_unit_B=jnp.asarray(radius_B, dtype=float),
        dynamic_pressure_Pa=jnp.asarray(q),
        density_kg_m3=jnp.asarray(1e-11),
        speed_rel_m_s=jnp.asarray(7700.0),
        orbital_rate_rad_s=jnp.asarray(ORBITAL_RATE),
        position_N=jnp.zeros(3),
        velocity_N=jnp.zeros(3),
        face_signs=jnp.sign(flow_B) if face_signs is None else jnp.asarray(face_signs, dtype=float),
    )


def flow(alpha, phi):
    """ê = (cos α, sin α sin φ, sin α cos φ) (docs/models.md#spacecraft-and-frames)."""
    return np.array([np.cos(alpha), np.sin(alpha) * np.sin(phi), np.sin(alpha) * np.cos(phi)])


def test_aerodynamic_torque_is_moment_1():
    sc = A.spacecraft_from_preset("samsat-qb50")
    dx, c0, S, ks, Jn = 0.055, 2.2, 0.01, 3.0, 0.012
    m0 = -dx * c0 * S * Q_PA / Jn
    torque_fn = A.AerodynamicTorque()
    for alpha, phi in zip(rng.uniform(1e-3, np.pi - 1e-3, 200), rng.uniform(-np.pi, np.pi, 200), strict=True):
        e = flow(alpha, phi)
        M = np.asarray(torque_fn(0.0, None, sample(e), sc))
        # normal to the plane of e_x and ê
        assert abs(M[0]) < 1e-22 and abs(M @ e) < 1e-20
        # about the axis along which a positive rotation increases α: a = ê × e_x / sin α
        increase_alpha = np.cross(e, [1.0, 0.0, 0.0]) / np.sin(alpha)
        expected = (
            m0 * (abs(np.cos(alpha)) + ks * np.sin(alpha) * (abs(np.sin(phi)) + abs(np.cos(phi)))) * np.sin(alpha)
        )
        assert (M @ increase_alpha) / Jn == pytest.approx(expected, rel=1e-13)
        assert M @ increase_alpha < 0  # restoring for Δx > 0
        # the angular acceleration of the body at rest, J⁻¹M, lies along the same axis
        np.testing.assert_allclose(
            np.linalg.solve(np.asarray(sc.inertia_kg_m2), M), expected * increase_alpha, rtol=1e-12, atol=1e-22
        )


def test_aerodynamic_torque_sign_follows_margin():
    """Δx < 0 (CP ahead of the CM) pushes α away from 0; Δx = 0 gives no torque; the torque ∝ Δx."""
    base = A.spacecraft_from_preset("samsat-qb50")
    e = flow(0.4, 0.9)
    increase_alpha = np.cross(e, [1.0, 0.0, 0.0])
    torque = {
        dx: float(
            np.asarray(A.AerodynamicTorque()(0.0, None, sample(e), base.with_values(cp_offset_m=dx))) @ increase_alpha
        )
        for dx in (0.055, 0.0, -0.03)
    }
    assert torque[0.055] < 0 and torque[0.0] == 0 and torque[-0.03] > 0
    assert torque[-0.03] / torque[0.055] == pytest.approx(-0.03 / 0.055, rel=1e-14)


def shadow_area(size, e):
    """Area of the box's projection on the plane normal to ê: 2-D convex hull of its 8 corners."""
    corners = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)]) * size
    u = np.cross(e, [0.0, 0.0, 1.0] if abs(e[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(e, u)
    return ConvexHull(np.stack([corners @ u, corners @ w], axis=1)).volume  # "volume" of a 2-D hull = area


@pytest.mark.parametrize("size", [(0.3, 0.1, 0.1), (0.3, 0.1, 0.2), (0.1, 0.1, 0.1)])
def test_projected_area_is_the_shadow(size):
    sc = A.Spacecraft(size, 2.0, (0.01, 0.02, 0.02), 0.0)
    for alpha, phi in zip(rng.uniform(0, np.pi, 50), rng.uniform(-np.pi, np.pi, 50), strict=True):
        e = flow(alpha, phi)
        area = float(projected_area_m2(sc, jnp.asarray(e)))
        assert area == pytest.approx(shadow_area(np.asarray(size), e), rel=1e-12)
        if size[1] == size[2]:  # docs/models.md#orbit-and-atmosphere: A = S(|cos α| + k_s sin α (|sin φ| + |cos φ|))
            S, ks = size[1] * size[2], size[0] / size[1]
            assert area == pytest.approx(
                S * (abs(np.cos(alpha)) + ks * np.sin(alpha) * (abs(np.sin(phi)) + abs(np.cos(phi)))), rel=1e-13
            )
    # frozen face signs select the branch; with the actual signs they change nothing
    e = jnp.asarray(flow(1.0, 0.3))
    assert float(projected_area_m2(sc, e, jnp.sign(e))) == float(projected_area_m2(sc, e))


def test_gravity_gradient_in_plane_law():
    """Body z on the orbit normal, ê and r̂ in the body x-y plane: M_α = c sin 2α,
    c = 3(J_n − J_x)ω²/(2J_n) > 0 for a long body (J_x < J_n): α = 0 is unstable."""
    sc = A.spacecraft_from_preset("samsat-qb50")
    Jx, Jn = 0.0033, 0.012
    c = 3 * (Jn - Jx) * ORBITAL_RATE**2 / (2 * Jn)
    gg = A.GravityGradientTorque()
    for alpha in rng.uniform(-np.pi, np.pi, 100):
        e = np.array([np.cos(alpha), -np.sin(alpha), 0.0])  # φ = −90°: α measured as the signed tilt β
        for zenith_sign in (1.0, -1.0):
            r_hat = zenith_sign * np.array([np.sin(alpha), np.cos(alpha), 0.0])  # ⟂ ê, in the plane
            M = np.asarray(gg(0.0, None, sample(e, r_hat), sc))
            assert abs(M[0]) < 1e-22 and abs(M[1]) < 1e-22
            # a rotation about +z increases β (ê × e_x / sin β = +z for β > 0)
            assert M[2] / Jn == pytest.approx(c * np.sin(2 * alpha), rel=1e-12, abs=1e-20)
    small = 0.01
    e = np.array([np.cos(small), -np.sin(small), 0.0])
    M = np.asarray(gg(0.0, None, sample(e, [np.sin(small), np.cos(small), 0.0]), sc))
    assert M[2] > 0  # pushes a small tilt further away from the flow


def rotation(axis, angle):
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def test_gravity_gradient_is_minus_gradient_of_its_potential():
    """M = −∂U/∂θ with U = (3/2)ω² r̂_Bᵀ J r̂_B, θ small body rotations (full, asymmetric J)."""
    inertia = np.array([[0.004, 3e-4, -2e-4], [3e-4, 0.011, 5e-4], [-2e-4, 5e-4, 0.013]])
    sc = A.Spacecraft((0.3, 0.1, 0.1), 2.0, inertia, 0.05)
    gg = A.GravityGradientTorque()

    def potential(r_hat):
        return 1.5 * ORBITAL_RATE**2 * r_hat @ inertia @ r_hat

    for r_hat in rng.normal(size=(10, 3)):
        r_hat /= np.linalg.norm(r_hat)
        M = np.asarray(gg(0.0, None, sample([1.0, 0.0, 0.0], r_hat), sc))
        grad = np.empty(3)
        d = 1e-6
        for k in range(3):
            axis = np.zeros(3)
            axis[k] = 1.0
            # rotating the body by δθ about body axis k turns fixed inertial vectors by −δθ in body axes
            plus, minus = (rotation(axis, -sign * d) @ r_hat for sign in (1.0, -1.0))
            grad[k] = (potential(plus) - potential(minus)) / (2 * d)
        np.testing.assert_allclose(M, -grad, rtol=1e-7, atol=1e-9 * np.abs(M).max())


def test_no_torques_sum_to_zero():
    sc = A.spacecraft_from_preset("samsat-qb50")
    np.testing.assert_array_equal(total_torque((), 0.0, None, sample([1.0, 0, 0]), sc), np.zeros(3))
