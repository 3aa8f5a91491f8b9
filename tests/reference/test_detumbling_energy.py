"""Energy bookkeeping of the B-dot loop and of hysteresis rods against an independent numpy/SciPy model.

Torque-free apart from the magnetic torque, Euler's equation gives ``dT/dt = ω·M``; for a dipole
``M·ω = (m × B)·ω = m·(B × ω)``. The reference here is written from docs/models.md with numpy:
the tilted dipole ``B = (μ0/4π)(3 r̂(m_E·r̂) − m_E)/r³`` in the Earth-fixed frame turned by
``θ_G0 + ω_E t``, the circular orbit, Euler's equations and the quaternion kinematics, integrated
by SciPy's DOP853 (rtol 1e-11) with the power ``m·(B × ω)`` as an extra state; the B-dot dipole is
recomputed from the magnetometer samples (with the coils' decaying residual) by ``numpy.polyfit``.

From each recorded cycle start the reference integrates one cycle with the engine's recorded
dipole and checks (i) the engine's ΔT over the cycle equals the reference ∫ m·(B × ω) dt,
(ii) the recorded dipole equals the reference B-dot dipole, (iii) the mean ΔT per cycle is
negative for a correct cyclogram and positive for the paper's wrong one, with the sign of each
cycle's ΔT equal to the sign of the reference power integral.
"""

import math

import jax
import numpy as np
import pytest
from scipy.integrate import simpson, solve_ivp
from scipy.spatial.transform import Rotation

import aerostab as A
from aerostab.control import BdotController, Cyclogram, Magnetometer
from aerostab.detumbling import simulate_detumbling
from aerostab.environment import CircularOrbit, Environment, TiltedDipole
from aerostab.torques import HysteresisRod, HysteresisRods, HysteresisTorque

SPACECRAFT = A.spacecraft_from_preset("samsat-qb50")
J = np.asarray(SPACECRAFT.inertia_kg_m2)
J_INV = np.linalg.inv(J)
ORBIT = CircularOrbit(400e3, math.radians(51.6), 0.3)
DIPOLE = TiltedDipole.from_igrf(2025.0)
MU, RE = 3.986004418e14, 6371.0e3  # docs/models.md#orbit-and-atmosphere
RADIUS = RE + float(ORBIT.altitude_m)
ORBITAL_RATE = math.sqrt(MU / RADIUS**3)
GAIN = 1e4  # A·m²·s/T: saturates (0.1 A·m² per axis) at these rates
DIPOLE_LIMIT = 0.5 * 0.2  # S_c · I_max (BdotController defaults)


# ---------------------------------------------------------------------------------------------
# the independent model (numpy)


def c_bn(q):
    """Inertial → body DCM of the scalar-first unit quaternion q_BN (written out)."""
    w, x, y, z = q / np.linalg.norm(q)
    c_nb = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return c_nb.T


def test_dcm_convention_is_scipys():
    q = np.array([0.3, -0.5, 0.6, 0.2])
    q /= np.linalg.norm(q)
    np.testing.assert_allclose(c_bn(q), Rotation.from_quat([*q[1:], q[0]]).as_matrix().T, atol=1e-15)


def position_N(u):
    i, raan = float(ORBIT.inclination_rad), float(ORBIT.raan_rad)
    node = np.array([np.cos(raan), np.sin(raan), 0.0])
    normal = np.array([np.sin(i) * np.sin(raan), -np.sin(i) * np.cos(raan), np.cos(i)])
    return RADIUS * (np.cos(u) * node + np.sin(u) * np.cross(normal, node))


def field_N(t, r_N):
    """Tilted dipole in the Earth-fixed frame turned by θ = θ_G0 + ω_E t, inertial components."""
    theta = float(DIPOLE.gmst_at_epoch_rad) + float(DIPOLE.earth_rotation_rate_rad_s) * t
    c, s = np.cos(theta), np.sin(theta)
    r3 = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    r_E = r3 @ r_N
    m_E = np.asarray(DIPOLE.moment_E_Am2)
    r = np.linalg.norm(r_E)
    r_hat = r_E / r
    return r3.T @ (1e-7 * (3.0 * r_hat * (m_E @ r_hat) - m_E) / r**3)


def field_B(t, state, u_ref, t_ref):
    u = u_ref + ORBITAL_RATE * (t - t_ref)
    return c_bn(state[:4]) @ field_N(t, position_N(u))


def reference_rhs(t, s, dipole, u_ref, t_ref):
    """(q, ω, W) with dW/dt = m·(B × ω) = M·ω, M = m × B, for a dipole m held in body axes."""
    q, omega = s[:4] / np.linalg.norm(s[:4]), s[4:7]
    b = field_B(t, q, u_ref, t_ref)
    m = np.asarray(dipole, dtype=float)
    torque = np.cross(m, b)
    omega_dot = J_INV @ (torque - np.cross(omega, J @ omega))
    w, v = q[0], q[1:]
    q_dot = 0.5 * np.concatenate([[-v @ omega], w * omega + np.cross(v, omega)])
    return np.concatenate([q_dot, omega_dot, [m @ np.cross(b, omega)]])


def integrate(t0, t1, s0, dipole, u_ref, t_ref, dense=False):
    return solve_ivp(
        reference_rhs,
        (t0, t1),
        s0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-14,
        args=(dipole, u_ref, t_ref),
        dense_output=dense,
    )


def reference_cycle(state, t_start, cyclogram, previous_dipole, recorded_dipole):
    """One cycle from the engine's recorded state: (B-dot dipole recomputed, ∫ m·(B×ω) dt, end state)."""
    dm, dc, dctr, dd = (
        float(x) for x in (cyclogram.dt_measure_s, cyclogram.dt_compute_s, cyclogram.dt_control_s, cyclogram.dt_delay_s)
    )
    u_ref = state[8]
    s = np.concatenate([state[:7], [0.0]])
    measure = integrate(t_start, t_start + dm, s, np.zeros(3), u_ref, t_start, dense=True)
    tau = dm * np.arange(cyclogram.n_samples) / (cyclogram.n_samples - 1)
    sensor = Magnetometer()
    residual = float(sensor.coil_coupling_T_per_A_m2) * np.exp(-(tau + dd) / float(sensor.coil_decay_time_s))
    readings = (
        np.array([field_B(t_start + ti, measure.sol(t_start + ti), u_ref, t_start) for ti in tau])
        + residual[:, None] * previous_dipole
    )
    a2, a1, _ = np.polyfit(tau, readings, 2)
    dipole = np.clip(-GAIN * (a1 + 2.0 * a2 * tau[-1]), -DIPOLE_LIMIT, DIPOLE_LIMIT)
    s = integrate(t_start + dm, t_start + dm + dc, measure.y[:, -1], np.zeros(3), u_ref, t_start).y[:, -1]
    s = integrate(t_start + dm + dc, t_start + dm + dc + dctr, s, recorded_dipole, u_ref, t_start).y[:, -1]
    s = integrate(t_start + dm + dc + dctr, t_start + dm + dc + dctr + dd, s, np.zeros(3), u_ref, t_start).y[:, -1]
    return dipole, s[7], s[:7]


# ---------------------------------------------------------------------------------------------
# B-dot cycles


def engine_cycles(rate_deg_s, cyclogram, n_cycles):
    model = A.AttitudeModel(SPACECRAFT, Environment(ORBIT, magnetic_field=DIPOLE), ())
    axis = np.array([0.3, 0.8, 0.52]) / np.linalg.norm([0.3, 0.8, 0.52])
    y0 = A.initial_state(
        model, math.radians(40.0), math.radians(rate_deg_s) * axis, rates_frame="inertial", plane_angle_rad=0.7
    )
    horizon = n_cycles * float(cyclogram.period_s)
    run = jax.jit(
        lambda y: simulate_detumbling(
            model, y, horizon, cyclogram=cyclogram, controller=BdotController(GAIN), record_states=True
        )
    )
    return run(y0)


CASES = {
    "correct-30": (30.0, Cyclogram(0.2, 0.05, 0.5, 0.25), 24),
    "wrong-40": (40.0, Cyclogram(3.0, 0.1, 5.0, 0.25), 6),
    "wrong-50": (50.0, Cyclogram(3.0, 0.1, 5.0, 0.25), 6),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bdot_energy_bookkeeping_against_reference(case):
    rate, cyclogram, n_cycles = CASES[case]
    result = engine_cycles(rate, cyclogram, n_cycles)
    states, times = np.asarray(result.states), np.asarray(result.time_s)
    energy, dipoles = np.asarray(result.kinetic_energy_J), np.asarray(result.dipole_A_m2)
    assert states.shape == (n_cycles + 1, 9)
    np.testing.assert_allclose(energy, 0.5 * np.einsum("ni,ij,nj->n", states[:, 4:7], J, states[:, 4:7]), rtol=1e-13)
    delta_energy = np.diff(energy)
    power_integrals, previous = [], np.zeros(3)
    for j in range(n_cycles):
        dipole, work, end = reference_cycle(states[j], times[j], cyclogram, previous, dipoles[j])
        previous = dipoles[j]
        # (ii) the measurement pipeline: samples, coil residual, LSQ derivative, −kḂ, saturation
        np.testing.assert_allclose(dipoles[j], dipole, rtol=1e-6, atol=1e-9 * DIPOLE_LIMIT)
        # the engine's end state agrees with the reference's
        np.testing.assert_allclose(states[j + 1, 4:7], end[4:7], rtol=0, atol=1e-9)
        power_integrals.append(work)
    power_integrals = np.array(power_integrals)
    scale = np.max(np.abs(power_integrals))
    print(case, "ΔT per cycle [J]:", delta_energy, "reference ∫P:", power_integrals)
    # (i) ΔT over each cycle equals ∫ m·(B×ω) dt
    np.testing.assert_allclose(delta_energy, power_integrals, rtol=0, atol=1e-6 * scale)
    # (iii) on average energy leaves with the correct cyclogram and enters with the wrong one
    if case.startswith("correct"):
        assert np.mean(delta_energy) < 0.0
    else:
        assert np.mean(delta_energy) > 0.0
    significant = np.abs(power_integrals) > 1e-3 * scale
    np.testing.assert_array_equal(np.sign(delta_energy[significant]), np.sign(power_integrals[significant]))


# ---------------------------------------------------------------------------------------------
# hysteresis rods


def test_hysteresis_rods_alone_damp_and_lose_the_work_of_their_torque():
    """Rods alone from 0.5 °/s: |ω| falls, and ΔT equals ∫ M_rod·ω dt with M_rod from a numpy
    parallelogram-rod model (the paper's, with tanh saturation and the tanh sign) on the recorded states."""
    rod = HysteresisRod([0.0, 1.0, 0.0])
    rods = HysteresisRods.along_axes(rod, [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], rods_per_axis=2)
    model = A.AttitudeModel(SPACECRAFT, Environment(ORBIT, magnetic_field=DIPOLE), (HysteresisTorque(rods),))
    axis = np.array([0.2, 0.7, -0.68]) / np.linalg.norm([0.2, 0.7, -0.68])
    y0 = A.initial_state(model, math.radians(20.0), math.radians(0.5) * axis, rates_frame="inertial")
    cyclogram = Cyclogram(0.02, 0.01, 0.2, 0.25)  # passive: sets the record interval (0.48 s) and the steps
    horizon = 1500.0
    result = jax.jit(lambda y: simulate_detumbling(model, y, horizon, cyclogram=cyclogram, record_states=True))(y0)
    states, times = np.asarray(result.states), np.asarray(result.time_s)
    energy, rate = np.asarray(result.kinetic_energy_J), np.asarray(result.rate_deg_s)
    np.testing.assert_array_equal(np.asarray(result.dipole_A_m2), 0.0)

    mu0, eps = rod.vacuum_permeability_N_A2, rod.sign_smoothing_T_s
    slope = float(rod.relative_permeability) * float(rod.remanence_T) / float(rod.coercive_force_A_m)
    bs, hc, volume = float(rod.saturation_T), float(rod.coercive_force_A_m), float(rod.volume_m3)
    u0, h = states[0, 8], 1e-3

    def field_N_along_orbit(t):
        return field_N(t, position_N(u0 + ORBITAL_RATE * t))

    power = np.empty(len(times))
    for j, (t, s) in enumerate(zip(times, states, strict=True)):
        c, omega = c_bn(s[:4]), s[4:7]
        b = c @ field_N_along_orbit(t)
        b_dot = c @ (field_N_along_orbit(t + h) - field_N_along_orbit(t - h)) / (2 * h) - np.cross(omega, b)
        m = np.zeros(3)
        for n in (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])):  # two rods on each axis
            b_lin = slope * ((b @ n) / mu0 - hc * np.tanh((b_dot @ n) / eps))
            m += 2 * volume * bs * np.tanh(b_lin / bs) / mu0 * n
        power[j] = np.cross(m, b) @ omega
    work = simpson(power, x=times)
    lost = energy[0] - energy[-1]
    print(
        f"rods: T0 = {energy[0]:.4e} J, lost {lost:.6e} J, −∫M·ω = {-work:.6e} J (relative difference "
        f"{abs(lost + work) / lost:.1e}), rate {rate[0]:.3f} → {rate[-1]:.3f} °/s"
    )
    assert lost > 0.2 * energy[0]
    assert rate[-1] < 0.9 * rate[0]
    assert lost == pytest.approx(-work, rel=2e-5)  # measured 1.7e-6 (Simpson on the 0.48 s records)
