"""Magnetometer model (docs/models.md#magnetic-control): range clipping, 150 nT quantisation, 1500 nT noise, bias, keys,
coil pollution and its decay, gradients of the straight-through quantiser."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerostab.control import Magnetometer

RANGE_T = 4800e-6
LSB_T = 150e-9
SIGMA_T = 1500e-9
EARTH_FIELD_B = np.array([22e-6, -31e-6, 9.5e-6])
SATURATED_DIPOLE_A_M2 = np.array([0.1, -0.1, 0.1])  # BdotController's default limit on every axis


def readings(sensor, key, field, count, coil_field=None):
    keys = jax.random.split(key, count)
    return np.asarray(jax.jit(jax.vmap(lambda k: sensor.measure(k, field, coil_field)))(keys))


def test_paper_defaults():
    sensor = Magnetometer()
    assert float(sensor.range_T) == RANGE_T
    assert float(sensor.resolution_T) == LSB_T
    assert float(sensor.noise_std_T) == SIGMA_T
    assert sensor.sample_interval_s == 0.01
    np.testing.assert_array_equal(np.asarray(sensor.bias_T), np.zeros(3))


def test_clipping_at_range():
    sensor = Magnetometer()
    field = np.array([6000e-6, -7000e-6, 4700e-6])
    reading = np.asarray(sensor.measure(jax.random.key(0), field))
    np.testing.assert_allclose(reading[:2], [RANGE_T, -RANGE_T], rtol=1e-15)
    assert abs(reading[2] - 4700e-6) < 6 * SIGMA_T
    huge = readings(sensor, jax.random.key(1), np.array([1.0, -1.0, 0.0]), 200)
    assert np.all(np.abs(huge) <= RANGE_T * (1 + 1e-15))


def test_quantisation_step():
    sensor = Magnetometer()
    values = readings(sensor, jax.random.key(2), EARTH_FIELD_B, 500)
    in_lsb = values / LSB_T
    np.testing.assert_allclose(in_lsb, np.round(in_lsb), atol=1e-6)
    # noiseless sweep over 3 LSB in 1 nT steps: a staircase of 150 nT steps, rounding to nearest
    quiet = Magnetometer(noise_std_T=0.0)
    sweep = 20e-6 + np.arange(0.0, 450e-9, 1e-9)
    out = np.asarray(jax.vmap(lambda b: quiet.measure(jax.random.key(0), jnp.array([b, 0.0, 0.0]))[0])(sweep))
    steps = np.diff(out)
    np.testing.assert_allclose(steps[np.abs(steps) > 1e-12], LSB_T, rtol=1e-9)
    assert np.max(np.abs(out - sweep)) <= 0.5 * LSB_T * (1 + 1e-9)
    # without quantisation the reading is the field itself
    exact = Magnetometer(noise_std_T=0.0, quantisation="none")
    np.testing.assert_allclose(np.asarray(exact.measure(jax.random.key(0), EARTH_FIELD_B)), EARTH_FIELD_B, rtol=1e-15)


def test_noise_statistics():
    sensor = Magnetometer()
    draws = 20000
    values = readings(sensor, jax.random.fold_in(jax.random.key(3), 0), EARTH_FIELD_B, draws)
    # Gaussian noise then rounding: variance σ² + q²/12 (q ≪ σ)
    expected_std = np.sqrt(SIGMA_T**2 + LSB_T**2 / 12.0)
    np.testing.assert_allclose(values.std(axis=0), expected_std, rtol=4.0 / np.sqrt(2 * draws))
    np.testing.assert_allclose(values.mean(axis=0), EARTH_FIELD_B, atol=4.0 * expected_std / np.sqrt(draws))
    correlation = np.corrcoef(values.T)
    assert np.max(np.abs(correlation - np.eye(3))) < 4.0 / np.sqrt(draws)


def test_bias_shifts_readings():
    bias = np.array([3e-6, -1.5e-6, 0.45e-6])
    sensor = Magnetometer(bias_T=bias)
    plain = Magnetometer()
    key = jax.random.key(4)
    difference = np.asarray(sensor.measure(key, EARTH_FIELD_B)) - np.asarray(plain.measure(key, EARTH_FIELD_B))
    np.testing.assert_allclose(difference, bias, atol=LSB_T)


def test_reproducible_keys():
    sensor = Magnetometer()
    stream = jax.random.fold_in(jax.random.key(5), 2)
    first = np.asarray(sensor.measure(jax.random.fold_in(stream, 7), EARTH_FIELD_B))
    again = np.asarray(sensor.measure(jax.random.fold_in(stream, 7), EARTH_FIELD_B))
    other = np.asarray(sensor.measure(jax.random.fold_in(stream, 8), EARTH_FIELD_B))
    np.testing.assert_array_equal(first, again)
    assert np.all(first != other)
    # inside jit/vmap the same key gives the same reading as eagerly
    batched = readings(sensor, stream, EARTH_FIELD_B, 4)
    np.testing.assert_array_equal(batched[2], np.asarray(sensor.measure(jax.random.split(stream, 4)[2], EARTH_FIELD_B)))


def test_coils_on_swamp_the_reading():
    sensor = Magnetometer()
    key = jax.random.key(6)
    clean = np.asarray(sensor.measure(key, EARTH_FIELD_B))
    # coils on: κ m = 1.6e-3 T/(A m²) × 0.1 A m² = 160 μT per axis, several times the Earth's field
    on = np.asarray(sensor.measure_with_coils(key, EARTH_FIELD_B, SATURATED_DIPOLE_A_M2, -0.1))
    np.testing.assert_allclose(on - clean, 1.6e-3 * SATURATED_DIPOLE_A_M2, atol=LSB_T)
    assert np.all(np.abs(on - EARTH_FIELD_B) > 100 * SIGMA_T)
    assert bool(sensor.is_corrupted(-0.1, SATURATED_DIPOLE_A_M2))
    assert not bool(sensor.is_corrupted(-0.1, np.zeros(3)))


def test_coil_field_decay_needs_quarter_second():
    sensor = Magnetometer()
    times = np.array([-0.5, 0.0, 0.05, 0.1, 0.2, 0.24, 0.25, 0.3, 1.0])
    residual = np.asarray(jax.vmap(lambda t: sensor.coil_field_residual(t, SATURATED_DIPOLE_A_M2))(times))
    independent = 1.6e-3 * np.exp(-np.maximum(times, 0.0) / 0.035)[:, None] * SATURATED_DIPOLE_A_M2
    np.testing.assert_allclose(residual, independent, rtol=1e-13)
    corrupted = np.asarray(jax.vmap(lambda t: sensor.is_corrupted(t, SATURATED_DIPOLE_A_M2))(times))
    np.testing.assert_array_equal(corrupted, [True, True, True, True, True, True, False, False, False])
    # the minimum delay of the paper is where the saturated dipole's residual drops below one LSB
    crossing = 0.035 * np.log(1.6e-4 / LSB_T)
    assert 0.2 < crossing < 0.25
    assert np.max(np.abs(residual[6])) < LSB_T < np.max(np.abs(residual[5]))


def test_straight_through_gradient():
    field = jnp.asarray(EARTH_FIELD_B)
    key = jax.random.key(8)
    jacobian = np.asarray(jax.jacobian(lambda b: Magnetometer().measure(key, b))(field))
    np.testing.assert_allclose(jacobian, np.eye(3), atol=1e-15)
    rounded = np.asarray(jax.jacobian(lambda b: Magnetometer(quantisation="round").measure(key, b))(field))
    np.testing.assert_array_equal(rounded, np.zeros((3, 3)))
    outside = np.asarray(jax.jacobian(lambda b: Magnetometer().measure(key, b))(jnp.array([1e-2, 0.0, 0.0])))
    np.testing.assert_allclose(outside, np.diag([0.0, 1.0, 1.0]), atol=1e-15)
    # the straight-through value equals plain rounding
    np.testing.assert_array_equal(
        np.asarray(Magnetometer().measure(key, field)),
        np.asarray(Magnetometer(quantisation="round").measure(key, field)),
    )
    ideal = Magnetometer(bias_T=[1e-6, 0.0, 0.0]).ideal()
    assert ideal.quantisation == "none" and float(ideal.noise_std_T) == 0.0
    np.testing.assert_allclose(np.asarray(ideal.measure(key, field)), EARTH_FIELD_B, rtol=1e-15)


def test_validation():
    with pytest.raises(ValueError, match="quantisation"):
        Magnetometer(quantisation="floor")
    with pytest.raises(ValueError, match="noise_std_T"):
        Magnetometer(noise_std_T=-1e-9)
    with pytest.raises(ValueError, match="resolution_T"):
        Magnetometer(resolution_T=0.0)
    with pytest.raises(ValueError, match="bias_T"):
        Magnetometer(bias_T=[0.0, 0.0])
    with pytest.raises(ValueError, match="sample_interval_s"):
        Magnetometer(sample_interval_s=0.0)


def test_one_draw_per_cycle_gives_the_stated_noise_and_independent_samples():
    """The detumbling loop draws a cycle's noise at once, ``normal(fold_in(key, k), (n, 3))``, and reads with
    :meth:`Magnetometer.measure_drawn`: the readings scatter by σ_B (quantised by 150 nT, which adds
    q²/12 to the variance) and consecutive samples are uncorrelated; one row gives what ``measure``
    gives for the same draw."""
    sensor = Magnetometer()
    draws = jax.random.normal(jax.random.fold_in(jax.random.key(11), 3), (20000, 3))
    readings = np.asarray(jax.vmap(lambda nu: sensor.measure_drawn(nu, EARTH_FIELD_B))(draws))
    error = readings - np.asarray(EARTH_FIELD_B)
    expected = np.sqrt(SIGMA_T**2 + LSB_T**2 / 12.0)
    assert np.std(error, axis=0) == pytest.approx(np.full(3, expected), rel=0.03)  # 3 σ of the estimate: 1.5 %
    assert np.all(np.abs([np.corrcoef(error[:-1, i], error[1:, i])[0, 1] for i in range(3)]) < 0.03)
    key = jax.random.key(12)
    one = sensor.measure_drawn(jax.random.normal(key, (3,)), EARTH_FIELD_B)
    np.testing.assert_array_equal(np.asarray(one), np.asarray(sensor.measure(key, EARTH_FIELD_B)))
