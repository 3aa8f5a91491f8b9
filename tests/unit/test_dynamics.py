"""Right-hand side, initial state, angles and the planar model (docs/models.md#equations-of-motion),
each against a numpy computation written here from the formulas of docs/models.md (rotation matrices via SciPy)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

import aerostab as A
from aerostab.dynamics import rhs
from aerostab.environment import CircularOrbit, Environment

MU, RE, WE = 3.986004418e14, 6371.0e3, 7.292115e-5  # docs/models.md#orbit-and-atmosphere
rng = np.random.default_rng(5)
rhs_jit = jax.jit(rhs)


def C_NB(q):
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


def quaternion_of(C_NB_matrix):
    x, y, z, w = Rotation.from_matrix(C_NB_matrix).as_quat()
    return np.array([w, x, y, z])


def orbit_vectors(orbit, u):
    """(r, v, v_rel, normal) in inertial axes from docs/models.md#orbit-and-atmosphere and the orbit.py
    frame description."""
    i, raan, h = float(orbit.inclination_rad), float(orbit.raan_rad), float(orbit.altitude_m)
    node = np.array([np.cos(raan), np.sin(raan), 0.0])
    normal = np.array([np.sin(i) * np.sin(raan), -np.sin(i) * np.cos(raan), np.cos(i)])
    perp = np.cross(normal, node)
    radius = RE + h
    r = radius * (np.cos(u) * node + np.sin(u) * perp)
    v = np.sqrt(MU / radius) * (-np.sin(u) * node + np.cos(u) * perp)
    v_rel = v - np.cross([0, 0, WE], r) if orbit.corotation else v
    return r, v, v_rel, normal


def dcm_NO(orbit, u):
    r, _, v_rel, _ = orbit_vectors(orbit, u)
    e1, e2 = v_rel / np.linalg.norm(v_rel), r / np.linalg.norm(r)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=1)


def orbital_frame_rate(orbit, u):
    n = np.sqrt(MU / (RE + float(orbit.altitude_m)) ** 3)
    d = 1e-5
    W = (dcm_NO(orbit, u + d) - dcm_NO(orbit, u - d)) / (2 * d) * n @ dcm_NO(orbit, u).T
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def make_model(
    corotation=False, decay=False, torques=(A.AerodynamicTorque(), A.GravityGradientTorque()), spacecraft=None
):
    orbit = CircularOrbit(330e3, np.deg2rad(51.6), 0.4, corotation=corotation, decay=decay)
    sc = A.spacecraft_from_preset("samsat-qb50") if spacecraft is None else spacecraft
    return A.AttitudeModel(sc, Environment(orbit), torques)


@pytest.mark.parametrize("corotation", [False, True])
def test_initial_state_attitude_and_rates(corotation):
    model = make_model(corotation)
    orbit = model.environment.orbit
    for alpha0, plane, u0 in [
        (0.0, 0.0, 0.0),
        (np.deg2rad(15), 0.0, 0.7),
        (np.deg2rad(120), 0.8, 3.0),
        (np.deg2rad(40), -2.0, 5.5),
    ]:
        rates = rng.normal(size=3) * 0.02
        # numpy scalars, not Python floats: initial_state may be jitted, floats would be static
        y0 = np.asarray(
            A.initial_state(
                model,
                np.float64(alpha0),
                rates,
                plane_angle_rad=np.float64(plane),
                argument_of_latitude_rad=np.float64(u0),
            )
        )
        C = C_NB(y0[0:4])
        _, _, v_rel, normal = orbit_vectors(orbit, u0)
        e_B = C.T @ (v_rel / np.linalg.norm(v_rel))
        # the tilt α0 is about body z, so ê = (cos α0, −sin α0, 0): α = α0 and φ = −90°
        np.testing.assert_allclose(e_B, [np.cos(alpha0), -np.sin(alpha0), 0.0], atol=1e-14)
        alpha, phi = A.angle_of_attack_and_spin(model, jnp.asarray(y0))
        assert float(alpha) == pytest.approx(alpha0, abs=1e-7)  # arccos near 0 limits the α0 = 0 case
        if alpha0 > 0:
            assert float(phi) == pytest.approx(-np.pi / 2, abs=1e-12)
        # body z makes the plane angle with −(axis 3 of the orbital frame), the normal of the plane of
        # the flow and the zenith: the orbit normal without co-rotation, ~0.05 rad off it with
        r, _, _, _ = orbit_vectors(orbit, u0)
        flow_normal = np.cross(r, v_rel) / np.linalg.norm(np.cross(r, v_rel))
        assert C[:, 2] @ flow_normal == pytest.approx(np.cos(plane), abs=1e-14)
        if not corotation:
            np.testing.assert_allclose(flow_normal, normal, atol=1e-15)
        # body rates relative to the orbital frame are the requested ones
        np.testing.assert_allclose(y0[4:7] - C.T @ orbital_frame_rate(orbit, u0), rates, atol=1e-13)
        assert y0[7] == 330e3 and y0[8] == pytest.approx(u0)
    y_inertial = np.asarray(A.initial_state(model, 0.3, (0.01, 0.02, 0.03), rates_frame="inertial"))
    np.testing.assert_allclose(y_inertial[4:7], [0.01, 0.02, 0.03])
    with pytest.raises(ValueError, match="rates_frame"):
        A.initial_state(model, 0.3, (0, 0, 0), rates_frame="body")


def random_state(model):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return np.concatenate(
        [q, rng.normal(size=3) * 0.02, [model.environment.orbit.altitude_m], [rng.uniform(0, 2 * np.pi)]]
    )


def test_angle_of_attack_and_spin_convention():
    """An attitude built so that ê = (cos α, sin α sin φ, sin α cos φ) gives back (α, φ)."""
    model = make_model()
    for alpha, phi in zip(rng.uniform(0.01, np.pi - 0.01, 20), rng.uniform(-np.pi, np.pi, 20), strict=True):
        u = rng.uniform(0, 2 * np.pi)
        _, _, v_rel, _ = orbit_vectors(model.environment.orbit, u)
        e = np.array([np.cos(alpha), np.sin(alpha) * np.sin(phi), np.sin(alpha) * np.cos(phi)])
        C_BN, _ = Rotation.align_vectors([e], [v_rel / np.linalg.norm(v_rel)])
        y = np.concatenate([quaternion_of(C_BN.as_matrix().T), np.zeros(3), [330e3, u]])
        a, p = A.angle_of_attack_and_spin(model, jnp.asarray(y))
        assert float(a) == pytest.approx(alpha, abs=1e-12)
        assert float(p) == pytest.approx(phi, abs=1e-10)


def test_rhs_against_numpy_euler_equations():
    """dq/dt, dω/dt = J⁻¹(M − ω × Jω) with M from the formulas of docs/models.md#torques, for a full inertia tensor."""
    inertia = np.array([[0.004, 2e-4, -1e-4], [2e-4, 0.011, 3e-4], [-1e-4, 3e-4, 0.013]])
    sc = A.Spacecraft((0.3, 0.1, 0.1), 2.0, inertia, 0.05)
    for corotation in (False, True):
        model = make_model(corotation, spacecraft=sc)
        orbit = model.environment.orbit
        rho = float(model.environment.atmosphere.density(330e3))
        n = np.sqrt(MU / (RE + 330e3) ** 3)
        for _ in range(10):
            y = random_state(model)
            C = C_NB(y[0:4])
            w = y[4:7]
            r, _, v_rel, _ = orbit_vectors(orbit, y[8])
            e = C.T @ v_rel / np.linalg.norm(v_rel)
            r_hat = C.T @ r / np.linalg.norm(r)
            area = 0.01 * abs(e[0]) + 0.03 * abs(e[1]) + 0.03 * abs(e[2])
            q = 0.5 * rho * (v_rel @ v_rel)
            M = 0.05 * 2.2 * q * area * np.cross([1, 0, 0], e) + 3 * n**2 * np.cross(r_hat, inertia @ r_hat)
            dy = np.asarray(rhs_jit(model, 0.0, jnp.asarray(y)))
            np.testing.assert_allclose(
                dy[4:7], np.linalg.solve(inertia, M - np.cross(w, inertia @ w)), rtol=1e-11, atol=1e-18
            )
            qw, qv = y[0], y[1:4]
            q_dot = 0.5 * np.concatenate([[-qv @ w], qw * w + np.cross(qv, w)])  # ½ q ⊗ (0, ω)
            np.testing.assert_allclose(dy[0:4], q_dot, atol=1e-17)
            assert dy[7] == 0.0
            assert dy[8] == pytest.approx(n, rel=1e-14)


def test_decay_rate_is_ballistic():
    """dH/dt = −σ_x ρ sqrt(μ a), σ_x = c0 A/m, A = S(|cos α| + k_s sin α (|sin φ| + |cos φ|))."""
    for corotation in (False, True):
        model = make_model(corotation, decay=True)
        orbit = model.environment.orbit
        rho = float(model.environment.atmosphere.density(330e3))
        for _ in range(10):
            y = random_state(model)
            r, _, v_rel, _ = orbit_vectors(orbit, y[8])
            e = C_NB(y[0:4]).T @ v_rel / np.linalg.norm(v_rel)
            alpha, phi = np.arccos(e[0]), np.arctan2(e[1], e[2])
            area = 0.01 * (abs(np.cos(alpha)) + 3.0 * np.sin(alpha) * (abs(np.sin(phi)) + abs(np.cos(phi))))
            expected = -2.2 * area / 2.0 * rho * np.sqrt(MU * (RE + 330e3))
            assert float(rhs_jit(model, 0.0, jnp.asarray(y))[7]) == pytest.approx(expected, rel=1e-12)
    # order of magnitude at 330 km: a 3U sinks ~0.5 km/day nose first (σ_x = 0.011 m²/kg), up to
    # ~2.5 km/day broadside
    assert 0.4 < -expected * 86400 / 1e3 < 2.6


def test_environment_altitude_is_the_orbits_without_decay_and_the_states_with_it():
    """Without decay H ≡ H0: y[7] is carried, the environment is the orbit's (the density of a
    state 20 km lower is not used); with decay the state's altitude sets the density (×ρ ratio)."""
    for decay in (False, True):
        model = make_model(False, decay=decay)
        local = np.random.default_rng(42)  # not the module's generator: the other tests keep their states
        q = local.normal(size=4)
        y = np.concatenate([q / np.linalg.norm(q), local.normal(size=3) * 0.02, [330e3], [local.uniform(0, 6.28)]])
        lower = y.copy()
        lower[7] -= 20e3
        f, f_lower = (np.asarray(rhs_jit(model, 0.0, jnp.asarray(v))) for v in (y, lower))
        if not decay:
            np.testing.assert_array_equal(f, f_lower)
        else:
            ratio = float(model.environment.atmosphere.density(310e3) / model.environment.atmosphere.density(330e3))
            assert f_lower[7] / f[7] == pytest.approx(ratio * np.sqrt((RE + 310e3) / (RE + 330e3)), rel=1e-9)


def test_rhs_torques_see_the_rotation_of_a_non_unit_quaternion():
    """The attitude that a quaternion q represents is that of q/|q|: the torques (hence dω/dt) must not
    depend on |q|. RK4's stage states have |q| = 1 + O((ωh)²); with the raw quaternion the flow
    direction gets an O(1 − |q|²) inertial-frame component, so a planar motion sees spurious
    ê_z ≠ 0 at the stages, whose |ê_z| kinks make plain RK4 second order (tests/reference)."""
    model = make_model()
    y = random_state(model)
    scaled = y.copy()
    scaled[0:4] *= 1.0 + 1e-3
    expected = np.asarray(rhs_jit(model, 0.0, jnp.asarray(y)))[4:7]
    # a component near zero would make a pure rtol compare round-off with round-off: scale the
    # tolerance by the largest component (the raw quaternion would be off by about 1e-3 of it)
    np.testing.assert_allclose(
        np.asarray(rhs_jit(model, 0.0, jnp.asarray(scaled)))[4:7],
        expected,
        rtol=1e-10,
        atol=1e-10 * np.max(np.abs(expected)),
    )


def planar_reference(a, c, alpha0, rate0, t_eval):
    sol = solve_ivp(
        lambda t, s: [s[1], a * np.sin(s[0]) + c * np.sin(2 * s[0])],
        (0, t_eval[-1]),
        [alpha0, rate0],
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        t_eval=t_eval,
    )
    return sol.y


def alpha_max_formula_10(a, c, alpha0, rate0):
    """(10), and its c → 0 limit, from docs/models.md#analytic-laws (written here, not taken from aerostab.analytic)."""
    if c == 0:
        return np.arccos(np.cos(alpha0) - rate0**2 / (2 * abs(a)))
    k = a / (2 * c)
    return np.arccos(-k - np.sqrt(k**2 + (a / c) * np.cos(alpha0) + np.cos(alpha0) ** 2 + rate0**2 / (2 * c)))


@pytest.mark.parametrize("a, c, rate0_deg_s", [(-3.4e-5, 1.7e-6, 0.4), (-3.4e-5, 0.0, 0.4), (-8e-6, 3e-6, 0.15)])
def test_simulate_planar_against_scipy_and_energy_integral(a, c, rate0_deg_s):
    alpha0, rate0 = np.deg2rad(15.0), np.deg2rad(rate0_deg_s)
    t, alpha, rate = (np.asarray(v) for v in A.simulate_planar(a, c, alpha0, rate0, 2000.0, 0.1))
    assert t[-1] == pytest.approx(2000.0)
    reference = planar_reference(a, c, alpha0, rate0, t)
    np.testing.assert_allclose(alpha, reference[0], atol=1e-11)
    np.testing.assert_allclose(rate, reference[1], atol=1e-13)
    energy = 0.5 * rate**2 + a * np.cos(alpha) + c * np.cos(alpha) ** 2  # (9)
    assert np.max(np.abs(energy - energy[0])) < 1e-12 * abs(a)
    # α_max: the grid maximum is within ½|α̈|(h/2)² of (10)
    assert 0.5 < np.max(alpha) < 2.0
    assert np.max(alpha) == pytest.approx(alpha_max_formula_10(a, c, alpha0, rate0), abs=1e-7)


@pytest.mark.parametrize("corotation", [False, True])
def test_flow_direction_rate_against_a_finite_difference_of_the_motion(corotation):
    """dê/dt from the kinematics equals a second-order difference of ê along the integrated
    torque-free motion (points at 0, τ and 2τ; truncation ≈ τ²|ω|³/3 ≈ 2e-9 here)."""
    from aerostab.dynamics import flow_direction_and_rate_B, flow_direction_B

    orbit = CircularOrbit(330e3, np.deg2rad(51.6), 0.4, corotation=corotation)
    model = A.AttitudeModel(A.spacecraft_from_preset("samsat-qb50"), Environment(orbit), ())
    y0 = A.initial_state(model, np.float64(0.3), np.deg2rad(np.array([1.0, -2.0, 3.0])))
    tau = 0.005
    y1 = A.simulate(model, y0, tau, A.Integrator(1e-3)).final_state
    y2 = A.simulate(model, y0, 2 * tau, A.Integrator(1e-3)).final_state
    e0, e_dot0 = flow_direction_and_rate_B(model, y0)
    estimate = (-3.0 * e0 + 4.0 * flow_direction_B(model, y1) - flow_direction_B(model, y2)) / (2.0 * tau)
    np.testing.assert_allclose(np.asarray(e_dot0), np.asarray(estimate), rtol=0, atol=1e-8)
    assert float(jnp.linalg.norm(e_dot0)) > 1e-3  # the rate is not trivially small
