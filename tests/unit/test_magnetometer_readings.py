"""The magnetometer read through B-dot cycles (aerostab.magnetometer_readings) against the closed loop and the sensor.

- the cycle-by-cycle loop, sampled continuously, holds the dipoles of :func:`simulate_detumbling` (the same noise
  key) and passes its states at the cycle starts (an independent integration: RK4 phase by phase with the
  field per stage, against the loop's sample-aligned steps);
- the true Ḃ_B along the motion (C_BN Ḃ_N − ω × B_B) against central differences of B_B at 100 Hz;
- every reading is the sensor model applied to the true field plus the coils' field (κ m while on, its
  exponential decay after): on the LSB grid, within a few σ of it;
- the error against the delay: draw 0 at the loop's own delay is the loop's estimate of the last cycle.
"""

import jax.numpy as jnp
import numpy as np
import pytest

from aerostab.control import CONTROL, DELAY, MEASURE, BdotController, Cyclogram, Magnetometer
from aerostab.detumbling import simulate_detumbling
from aerostab.dynamics import AttitudeModel, initial_state
from aerostab.environment import CircularOrbit, Environment, ExponentialAtmosphere
from aerostab.environment.geomagnetic import magnetic_field_from_name
from aerostab.magnetometer_readings import bdot_error_against_delay, readings_through_cycles
from aerostab.montecarlo.dispersions import realisation_key
from aerostab.spacecraft import Spacecraft
from aerostab.torques import GravityGradientTorque

CYCLES = 3


@pytest.fixture(scope="module")
def loop():
    orbit = CircularOrbit(400e3, np.deg2rad(51.6), 0.0)
    environment = Environment(
        orbit, ExponentialAtmosphere(3e-12, 400e3, 60e3), magnetic_field=magnetic_field_from_name("dipole", 2026.0)
    )
    spacecraft = Spacecraft((0.3, 0.1, 0.1), 2.0, (0.0033, 0.012, 0.012), 0.055)
    model = AttitudeModel(spacecraft, environment, (GravityGradientTorque(),))
    y0 = initial_state(model, 0.0, jnp.deg2rad(jnp.array([0.0, 5.0, 30.0])), rates_frame="inertial")
    cyclogram = Cyclogram(0.3, 0.05, 0.2, 0.25)
    magnetometer, controller = Magnetometer(), BdotController(2.0e4)
    key = realisation_key(3, "sensor_noise", 0)
    readings = readings_through_cycles(
        model, y0, cyclogram=cyclogram, magnetometer=magnetometer, controller=controller, key=key, n_cycles=CYCLES
    )
    return dict(
        model=model,
        y0=y0,
        cyclogram=cyclogram,
        magnetometer=magnetometer,
        controller=controller,
        key=key,
        readings=readings,
    )


def test_the_dipoles_and_states_are_those_of_the_closed_loop(loop):
    readings = loop["readings"]
    result = simulate_detumbling(
        loop["model"],
        loop["y0"],
        CYCLES * float(loop["cyclogram"].period_s),
        cyclogram=loop["cyclogram"],
        magnetometer=loop["magnetometer"],
        controller=loop["controller"],
        key=loop["key"],
        record_states=True,
        n_cycles=CYCLES,
    )
    np.testing.assert_allclose(readings.dipole_A_m2, np.asarray(result.dipole_A_m2)[:CYCLES], rtol=1e-8, atol=1e-12)
    assert np.any(np.abs(readings.dipole_A_m2) == 0.1)  # some axis saturated: the test sees the clip
    np.testing.assert_allclose(readings.cycle_start_states, np.asarray(result.states), rtol=0, atol=1e-10)


def test_true_bdot_is_the_derivative_of_the_true_field(loop):
    readings = loop["readings"]
    t, field, rate = readings.time_s, readings.field_B, readings.field_rate_B
    h = np.diff(t)
    # central differences where three consecutive samples are 0.01 s apart within one phase
    same = (readings.phase[:-2] == readings.phase[2:]) & np.isclose(h[:-1], 0.01) & np.isclose(h[1:], 0.01)
    central = (field[2:] - field[:-2]) / (t[2:] - t[:-2])[:, None]
    scale = np.max(np.abs(rate))
    assert np.count_nonzero(same) > 100
    np.testing.assert_allclose(central[same], rate[1:-1][same], rtol=0, atol=2e-4 * scale)


def test_readings_are_the_sensor_on_field_plus_coils(loop):
    readings, cyclogram = loop["readings"], loop["cyclogram"]
    q, sigma, kappa = 150e-9, 1500e-9, 1.6e-3
    lsb = readings.reading_B / q
    np.testing.assert_allclose(lsb, np.round(lsb), atol=1e-6)
    noise = readings.reading_B - readings.field_B - readings.coil_field_B
    assert np.max(np.abs(noise)) < 6 * sigma and 0.8 * sigma < np.std(noise) < 1.2 * sigma
    tau = readings.time_s - readings.cycle_index * float(cyclogram.period_s)
    for k in range(CYCLES):
        on = (readings.cycle_index == k) & (readings.phase == CONTROL)
        np.testing.assert_allclose(readings.coil_field_B[on], kappa * readings.dipole_A_m2[k] + 0 * tau[on, None])
        after = (readings.cycle_index == k) & (readings.phase == DELAY)
        decay = np.exp(-(tau[after] - float(cyclogram.control_end_in_cycle_s)) / 0.035)
        np.testing.assert_allclose(readings.coil_field_B[after], kappa * decay[:, None] * readings.dipole_A_m2[k])
        measured = (readings.cycle_index == k) & (readings.phase == MEASURE)
        previous = readings.dipole_A_m2[k - 1] if k else np.zeros(3)
        decay = np.exp(-(tau[measured] + 0.25) / 0.035)
        np.testing.assert_allclose(readings.coil_field_B[measured], kappa * decay[:, None] * previous, atol=1e-30)
        assert np.count_nonzero(measured) == cyclogram.n_samples


def test_draw_zero_at_the_loops_delay_is_the_loops_estimate(loop):
    readings = loop["readings"]
    errors = bdot_error_against_delay(
        readings,
        cyclogram=loop["cyclogram"],
        magnetometer=loop["magnetometer"],
        controller=loop["controller"],
        keys=jnp.stack([loop["key"], loop["key"]]),
        delays_s=np.array([0.0, 0.25]),
    )
    np.testing.assert_allclose(
        errors.mean_error_T_s[1] + errors.field_rate_B, readings.bdot_estimate_T_s[-1], rtol=1e-10, atol=1e-15
    )
    assert not np.allclose(errors.mean_error_T_s[0], errors.mean_error_T_s[1])
    np.testing.assert_allclose(
        errors.noise_free_error_T_s - errors.truncation_error_T_s, errors.closed_form_bias_T_s, rtol=1e-6, atol=1e-13
    )
