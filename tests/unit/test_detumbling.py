"""The B-dot closed loop (docs/models.md#magnetic-control): field wiring, hybrid stepping, step-size
study, vmap, gradients, metrics — each against something independent (numpy/SciPy, conservation
laws, finite differences).

The energy bookkeeping against an independent SciPy integration is in
``tests/reference/test_detumbling_energy.py``.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import aerostab as A
from aerostab.control import BdotController, Cyclogram, damping_time_s, spun_up
from aerostab.detumbling import DetumblingSteps, simulate_detumbling
from aerostab.dynamics import environment_at
from aerostab.environment import IGRF, CircularOrbit, Environment, TiltedDipole
from aerostab.environment.orbit import field_taylor_expansion
from aerostab.montecarlo.dispersions import realisation_key

SPACECRAFT = A.spacecraft_from_preset("samsat-qb50")
ORBIT = CircularOrbit(400e3, math.radians(51.6), 0.3)
DIPOLE = TiltedDipole.from_igrf(2025.0)
MU, RE = 3.986004418e14, 6371.0e3


def make_model(torques=(), field=DIPOLE, orbit=ORBIT):
    return A.AttitudeModel(SPACECRAFT, Environment(orbit, magnetic_field=field), torques)


def tumbling_state(model, rate_deg_s, direction=(0.3, 0.8, 0.52), alpha0_deg=40.0):
    axis = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return A.initial_state(
        model, math.radians(alpha0_deg), math.radians(rate_deg_s) * axis, rates_frame="inertial", plane_angle_rad=0.7
    )


def C_BN(q):
    """Inertial → body DCM of the scalar-first q_BN (SciPy, independent of aerostab.rotations)."""
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix().T


def position_N(orbit, u):
    i, raan, radius = float(orbit.inclination_rad), float(orbit.raan_rad), RE + float(orbit.altitude_m)
    node = np.array([np.cos(raan), np.sin(raan), 0.0])
    normal = np.array([np.sin(i) * np.sin(raan), -np.sin(i) * np.cos(raan), np.cos(i)])
    return radius * (np.cos(u) * node + np.sin(u) * np.cross(normal, node))


# ---------------------------------------------------------------------------------------------
# field wiring


def _rotating_states(q0, omega_B, u0, times):
    """States along the kinematic motion q(t) = q0 ⊗ exp(ω t/2) (constant body rates), u = u0 + ω_orb t."""
    rate = np.linalg.norm(omega_B)
    axis = omega_B / rate
    orbital_rate = np.sqrt(MU / (RE + float(ORBIT.altitude_m)) ** 3)
    states = []
    for t in times:
        turn = Rotation.from_rotvec(axis * rate * t)
        q = (Rotation.from_quat([q0[1], q0[2], q0[3], q0[0]]) * turn).as_quat()
        q = np.array([q[3], q[0], q[1], q[2]])
        states.append(np.concatenate([q, omega_B, [float(ORBIT.altitude_m), u0 + orbital_rate * t]]))
    return np.array(states)


@pytest.mark.parametrize("field", [DIPOLE, IGRF(2025.5)], ids=["dipole", "igrf"])
def test_field_wiring(field):
    """field_B = C_BN·B_N(t, r_N) (SciPy DCM, the field called directly), and field_rate_B equals the
    central difference of B_B along the motion (orbital motion, Earth rotation, body rotation)."""
    model = make_model(field=field)
    rng = np.random.default_rng(11)
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    u = rng.uniform(0, 2 * np.pi, 5)
    random_states = np.concatenate([q, rng.normal(size=(5, 3)) * 0.5, np.full((5, 1), ORBIT.altitude_m), u[:, None]], 1)
    random_times = rng.uniform(0.0, 20000.0, 5)
    q0 = np.array([0.8, 0.1, -0.3, 0.5]) / np.linalg.norm([0.8, 0.1, -0.3, 0.5])
    omega = np.array([0.2, -0.4, 0.3])  # 31 °/s
    t0, h = 1234.5, 1e-3
    fd_times = np.array([t0 - h, t0, t0 + h])
    states = np.concatenate([random_states, _rotating_states(q0, omega, 0.9, fd_times - t0)])
    times = np.concatenate([random_times, fd_times])
    env = jax.jit(jax.vmap(lambda y, t: environment_at(model, y, t=t)[1]))(jnp.asarray(states), jnp.asarray(times))
    field_B, field_rate_B = np.asarray(env.field_B), np.asarray(env.field_rate_B)
    positions = jnp.asarray([position_N(ORBIT, x) for x in states[:, 8]])
    field_N = np.asarray(jax.jit(jax.vmap(field))(jnp.asarray(times), positions))
    for i in range(len(times)):
        np.testing.assert_allclose(field_B[i], C_BN(states[i, :4]) @ field_N[i], rtol=1e-12, atol=1e-18)
        assert 1.5e-5 < np.linalg.norm(field_B[i]) < 6e-5  # LEO field strength, a sanity bound
    fd = (field_B[7] - field_B[5]) / (2 * h)
    rate = field_rate_B[6]
    # central-difference error ~ |ω|² h²/6 relative (≈ 5e-8); the rate is ~ |ω| |B| ≈ 1.5e-5 T/s
    np.testing.assert_allclose(rate, fd, rtol=0, atol=2e-7 * np.linalg.norm(rate))
    # the body-rotation term B × ω dominates; the rest (orbit, Earth) is ~2 ω_orb |B|
    assert np.linalg.norm(rate - np.cross(field_B[6], omega)) < 0.02 * np.linalg.norm(rate)


def test_field_taylor_expansion_along_the_orbit():
    """The per-cycle expansion of the integrator (FieldTaylorExpansion) against the field evaluated
    along the orbit at ±0.5 s and ±1 s: the residual is the cubic term, ~(2ω_orb τ)³/6 of |B|."""
    environment = make_model().environment
    rate = math.sqrt(MU / (RE + float(ORBIT.altitude_m)) ** 3)
    t0, u0 = 3000.0, 1.1
    expansion = jax.jit(lambda t, u: field_taylor_expansion(environment, t, ORBIT.altitude_m, u))(t0, u0)
    taus = np.array([-1.0, -0.5, 0.5, 1.0])
    exact = np.array([np.asarray(DIPOLE(t0 + tau, jnp.asarray(position_N(ORBIT, u0 + rate * tau)))) for tau in taus])
    held = np.array([np.asarray(expansion(t0 + tau, jnp.zeros(3))) for tau in taus])
    scale = np.linalg.norm(exact[0])
    residual = np.max(np.abs(held - exact), axis=1) / scale
    print("expansion residuals (relative):", residual)
    assert np.all(residual < 1e-8) and residual[3] > 4.0 * residual[2]  # cubic: ×8 per doubling of τ
    at_t0 = np.asarray(DIPOLE(t0, jnp.asarray(position_N(ORBIT, u0))))
    np.testing.assert_allclose(np.asarray(expansion(t0, jnp.zeros(3))), at_t0, rtol=1e-13)


def test_no_field_gives_zeros_and_field_needs_time():
    no_field = A.AttitudeModel(SPACECRAFT, Environment(ORBIT), ())
    y = tumbling_state(no_field, 10.0)
    env = jax.jit(lambda y: environment_at(no_field, y)[1])(y)
    np.testing.assert_array_equal(np.asarray(env.field_B), 0.0)
    np.testing.assert_array_equal(np.asarray(env.field_rate_B), 0.0)
    with pytest.raises(ValueError, match="needs the time"):
        jax.eval_shape(lambda y: environment_at(make_model(), y), y)
    with pytest.raises(ValueError, match="need a geomagnetic field"):
        A.AttitudeModel(SPACECRAFT, Environment(ORBIT), (A.ResidualDipoleTorque([0.0, 0.0, 1e-3]),))
    # angles do not need the field (or the time)
    alpha, _ = jax.jit(lambda y: A.angle_of_attack_and_spin(make_model(), y))(y)
    assert float(alpha) == pytest.approx(math.radians(40.0), abs=0.1)


# ---------------------------------------------------------------------------------------------
# hybrid stepping

CYCLOGRAM_30 = Cyclogram(0.2, 0.05, 0.5, 0.25)


def _angular_momentum_N(model, states):
    J = np.asarray(model.spacecraft.inertia_kg_m2)
    return np.array([C_BN(s[:4]).T @ (J @ s[4:7]) for s in states])


def test_torque_free_conserves_energy_and_momentum():
    """No torques, field off, 90 °/s for 60 s with the default steps: T and |H| drift by
    5.4e-12 per second (RK4's truncation error, linear in time: 9e-8 over three orbits, against a
    B-dot energy change of ~1e-4 of T per cycle); records every cycle start, dipoles zero."""
    no_field = A.AttitudeModel(SPACECRAFT, Environment(ORBIT), ())
    y0 = tumbling_state(no_field, 90.0)
    result = jax.jit(lambda y: simulate_detumbling(no_field, y, 60.0, cyclogram=CYCLOGRAM_30, record_states=True))(y0)
    energy = np.asarray(result.kinetic_energy_J)
    momentum = np.linalg.norm(_angular_momentum_N(no_field, np.asarray(result.states)), axis=1)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-9
    assert np.max(np.abs(momentum / momentum[0] - 1.0)) < 1e-9
    np.testing.assert_allclose(np.asarray(result.time_s)[[0, 1, -1]], [0.0, 1.0, 60.0], rtol=1e-13)
    assert result.time_s.shape == (61,) and result.omega_B_rad_s.shape == (61, 3)
    np.testing.assert_array_equal(np.asarray(result.dipole_A_m2), 0.0)
    np.testing.assert_allclose(np.asarray(result.rate_deg_s), np.degrees(np.linalg.norm(result.omega_B_rad_s, axis=1)))
    np.testing.assert_allclose(np.asarray(result.final_state), np.asarray(result.states[-1]))


STUDY_CONTROLLER = BdotController(2e4)  # saturated at 90 °/s: |m_i| = 0.1 A·m²


def test_step_size_study_fourth_order():
    """Final state after 20 cycles at 90 °/s (aerodynamics stepped across its face kinks, gravity
    gradient, B-dot saturated): the change between step counts (1, 1, 3, 3)·s for s = 1, 2, 4 falls
    ×16 per doubling. Measured (simulate_detumbling's docstring): 1.34e-6 then 8.3e-8 (order 4.0)."""
    model = make_model((A.AerodynamicTorque(), A.GravityGradientTorque()))
    y0 = tumbling_state(model, 90.0)
    cyclogram = Cyclogram(0.1, 0.05, 0.3, 0.25)
    finals = {}
    for scale in (1, 2, 4):
        steps = DetumblingSteps(measure=scale, compute=scale, control=3 * scale, delay=3 * scale)
        run = jax.jit(
            lambda y, steps=steps: simulate_detumbling(
                model, y, 14.0, cyclogram=cyclogram, controller=STUDY_CONTROLLER, steps=steps, record_every_cycles=20
            )
        )
        finals[scale] = np.asarray(run(y0).final_state)
    coarse = np.max(np.abs(finals[1] - finals[2])[:7])
    fine = np.max(np.abs(finals[2] - finals[4])[:7])
    print(f"step study: differences {coarse:.3e}, {fine:.3e}, order {math.log2(coarse / fine):.2f}")
    assert 3.7 < math.log2(coarse / fine) < 4.3
    assert coarse < 2e-6  # the error of the coarsest counts (quaternion, ω [rad/s])


# ---------------------------------------------------------------------------------------------
# vmap and keys


def _noise_run(cyclogram, key):
    model = make_model((A.GravityGradientTorque(),))
    return simulate_detumbling(
        model, tumbling_state(model, 30.0), 5.0, cyclogram=cyclogram, controller=BdotController(1e4), key=key
    )


@pytest.mark.slow  # 11 s cold; the Monte Carlo kinds' tests run vmapped lanes against their own realisations
def test_vmap_over_keys_equals_separate_runs():
    """4 realisations with their sensor-noise keys, vmapped, equal 4 separate runs; the cyclogram is a
    jit argument (its leaves traced, its nominal lengths fix the structure)."""
    keys = jnp.stack([realisation_key(7, "sensor_noise", i) for i in range(4)])
    batched = eqx.filter_jit(jax.vmap(_noise_run, in_axes=(None, 0)))(CYCLOGRAM_30, keys)
    single = eqx.filter_jit(_noise_run)
    for i in range(4):
        alone = single(CYCLOGRAM_30, keys[i])
        np.testing.assert_allclose(np.asarray(batched.final_state[i]), np.asarray(alone.final_state), rtol=1e-13)
        np.testing.assert_allclose(np.asarray(batched.dipole_A_m2[i]), np.asarray(alone.dipole_A_m2), rtol=1e-12)
    # the noise matters: different keys give different dipoles (σ_B = 1.5 μT on ~30 μT readings)
    dipoles = np.asarray(batched.dipole_A_m2)
    assert min(np.max(np.abs(dipoles[0] - dipoles[i])) for i in (1, 2, 3)) > 1e-3
    assert batched.time_s.shape == (4, 6) and batched.omega_B_rad_s.shape == (4, 6, 3)
    np.testing.assert_allclose(np.asarray(batched.time_s[0]), np.arange(6.0), rtol=1e-14)


# ---------------------------------------------------------------------------------------------
# gradients


GRADIENT_STEPS = DetumblingSteps(measure=1, compute=1, control=6, delay=3)


def _final_energy(gain, dt_control_s):
    model = make_model((A.GravityGradientTorque(),))
    y0 = tumbling_state(model, 30.0)
    cyclogram = Cyclogram(0.2, 0.05, dt_control_s, 0.25, n_samples=21)  # built under jit: n given
    controller = BdotController(gain, saturation="tanh")
    run = simulate_detumbling(
        model, y0, 100.0, cyclogram=cyclogram, controller=controller, steps=GRADIENT_STEPS, n_cycles=6
    )
    return run.kinetic_energy_J[-1]


# 28 s cold: slow. Reverse mode through the loop; forward mode through it against central differences,
# which the cyclogram synthesis uses, stays in CI (tests/unit/test_cyclogram_synthesis.py)
@pytest.mark.slow
def test_gradient_of_final_energy_matches_central_differences():
    """d T_final / d(gain, Δctr) by reverse mode against central differences (noise off, 6 cycles
    at 30 °/s, tanh saturation), with a step study: the discrepancy falls as δ² with the relative
    step δ until round-off; the best over δ ∈ {1e-2, 1e-3, 1e-4} is below 1e-6 (relative).
    Measured: gain 1.8e-6, 1.8e-8, 5.8e-9; Δctr 5.4e-6, 6.0e-8, 2.7e-9."""
    point = (3000.0, 0.5)
    value_and_grad = jax.jit(jax.value_and_grad(_final_energy, argnums=(0, 1)))
    _, grads = value_and_grad(*point)
    for index in (0, 1):
        ad = float(grads[index])
        errors = []
        for delta in (1e-2, 1e-3, 1e-4):
            h = delta * point[index]
            plus, minus = list(point), list(point)
            plus[index] += h
            minus[index] -= h
            fd = (float(value_and_grad(*plus)[0]) - float(value_and_grad(*minus)[0])) / (2 * h)
            errors.append(abs(fd - ad) / abs(ad))
        print(f"parameter {index}: AD {ad:.6e}, FD relative errors {errors}")
        assert errors[1] < 0.05 * errors[0]  # ≈ δ²: ×100 per decade
        assert min(errors) < 1e-6


# ---------------------------------------------------------------------------------------------
# metrics and argument checks


def test_damping_time_and_spin_up_metrics():
    time = np.arange(6.0) * 10.0
    rates = np.array(
        [
            [5.0, 3.0, 0.5, 2.0, 0.4, 0.3],  # dips below, comes back, settles at t = 40
            [0.5, 0.4, 0.3, 0.2, 0.1, 0.1],  # below from the start
            [5.0, 4.0, 3.0, 2.0, 1.5, 1.2],  # never below 1
            [5.0, 6.0, 7.0, 0.5, 0.4, 0.3],  # settles at 30 after a transient spin-up
        ]
    )
    np.testing.assert_array_equal(damping_time_s(time, rates, 1.0), [40.0, 0.0, np.nan, 30.0])
    np.testing.assert_array_equal(
        damping_time_s(time, rates, np.array([1.0, 0.15, 1.1, 1.0])), [40.0, 40.0, np.nan, 30.0]
    )
    assert np.isnan(damping_time_s(time, np.array([5.0, 0.1, 0.1, 0.1, 0.1, np.nan]), 1.0))
    np.testing.assert_array_equal(spun_up(rates), [False, False, False, False])
    np.testing.assert_array_equal(spun_up(rates, use_running_max=True), [False, False, False, True])
    assert bool(spun_up(np.array([1.0, 1.06]))) and not bool(spun_up(np.array([1.0, 1.04])))
    assert not bool(spun_up(np.array([1.0, 1.06]), absolute_margin_deg_s=0.1))


def test_argument_checks():
    model = make_model()
    y0 = jnp.asarray(np.array([1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 400e3, 0.0]))
    no_field = A.AttitudeModel(SPACECRAFT, Environment(ORBIT), ())
    with pytest.raises(ValueError, match="needs a geomagnetic field"):
        simulate_detumbling(no_field, y0, 1.0, cyclogram=CYCLOGRAM_30, controller=BdotController(1e4))

    def final_time(dt_control_s, **kwargs):
        cyclogram = Cyclogram(0.2, 0.05, dt_control_s, 0.25, n_samples=21)
        return simulate_detumbling(model, y0, 1.0, cyclogram=cyclogram, **kwargs).time_s[-1]

    with pytest.raises(ValueError, match="n_cycles"):
        jax.eval_shape(jax.grad(final_time), 0.5)
    with pytest.raises(ValueError, match="explicitly"):
        jax.eval_shape(jax.grad(lambda d: final_time(d, n_cycles=2)), 0.5)
    with pytest.raises(ValueError, match="positive integer"):
        DetumblingSteps(control=0)
    with pytest.raises(ValueError, match="positive integer"):
        simulate_detumbling(model, y0, 1.0, cyclogram=CYCLOGRAM_30, record_every_cycles=0)
    assert DetumblingSteps().counts(CYCLOGRAM_30) == (1, 1, 10, 5)
    assert DetumblingSteps(control=4).counts(Cyclogram(3.0, 0.1, 5.0)) == (1, 2, 4, 5)
