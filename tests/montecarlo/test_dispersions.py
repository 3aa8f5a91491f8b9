"""Tip-off laws against scipy.stats, and the reproducibility of realisation keys: realisation i
depends only on (seed, stream, i) (docs/models.md#monte-carlo-conventions)."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from aerostab.montecarlo import (
    STREAMS,
    AngleDispersion,
    FixedRates,
    MagnitudeRates,
    NormalRates,
    RayleighRates,
    TipOff,
    UniformRates,
    realisation_key,
    sample_batch,
)

N = 20_000
SEED = 20240
DEG = math.pi / 180.0
#: fixed seeds make the tests deterministic; 1e-3 leaves room for the usual p-value spread
P_MIN = 1e-3

_sample_batch = eqx.filter_jit(sample_batch)


def _draw(rates, angle=None, n=N, seed=SEED, stream="tip_off"):
    tip_off = TipOff(rates, angle if angle is not None else AngleDispersion(0.0))
    alpha0, plane, omega = _sample_batch(tip_off, jnp.asarray(seed), jnp.arange(n), stream)
    return np.asarray(alpha0), np.asarray(plane), np.asarray(omega)


def test_normal_rates_per_axis_sigma_is_three_sigma_over_three():
    three_sigma = np.array([0.5, 1.5, 2.5]) * DEG
    _, _, omega = _draw(NormalRates(three_sigma))
    assert omega.shape == (N, 3) and omega.dtype == np.float64
    sigma = three_sigma / 3.0
    for axis in range(3):
        assert stats.kstest(omega[:, axis], "norm", args=(0.0, sigma[axis])).pvalue > P_MIN
        # mean within 4 standard errors, standard deviation within 4 of its standard errors
        assert abs(omega[:, axis].mean()) < 4.0 * sigma[axis] / math.sqrt(N)
        assert abs(omega[:, axis].std() / sigma[axis] - 1.0) < 4.0 / math.sqrt(2.0 * N)
    # independent components
    correlation = np.corrcoef(omega.T)
    assert np.max(np.abs(correlation - np.eye(3))) < 4.0 / math.sqrt(N)


def test_rayleigh_rates_magnitude_direction_and_roll():
    sigma, roll = 0.05 * DEG, 0.3 * DEG
    _, _, omega = _draw(RayleighRates(sigma, roll))
    np.testing.assert_array_equal(omega[:, 0], roll)
    magnitude = np.hypot(omega[:, 1], omega[:, 2])
    direction = np.mod(np.arctan2(omega[:, 2], omega[:, 1]), 2.0 * math.pi)
    assert stats.kstest(magnitude, stats.rayleigh(scale=sigma).cdf).pvalue > P_MIN
    assert stats.kstest(direction, stats.uniform(0.0, 2.0 * math.pi).cdf).pvalue > P_MIN
    assert abs(magnitude.mean() / (sigma * math.sqrt(math.pi / 2.0)) - 1.0) < 0.02
    # the same law as independent N(0, sigma^2) transverse components
    for axis in (1, 2):
        assert stats.kstest(omega[:, axis], "norm", args=(0.0, sigma)).pvalue > P_MIN
    # magnitude and direction independent
    assert abs(stats.spearmanr(magnitude, direction).statistic) < 4.0 / math.sqrt(N)


def test_uniform_rates_magnitude_direction_and_roll():
    rate_max = 1.0 * DEG
    _, _, omega = _draw(UniformRates(rate_max))
    np.testing.assert_array_equal(omega[:, 0], 0.0)
    magnitude = np.hypot(omega[:, 1], omega[:, 2])
    direction = np.mod(np.arctan2(omega[:, 2], omega[:, 1]), 2.0 * math.pi)
    assert magnitude.max() <= rate_max * (1.0 + 1e-12)
    assert stats.kstest(magnitude, stats.uniform(0.0, rate_max).cdf).pvalue > P_MIN
    assert stats.kstest(direction, stats.uniform(0.0, 2.0 * math.pi).cdf).pvalue > P_MIN
    assert abs(stats.spearmanr(magnitude, direction).statistic) < 4.0 / math.sqrt(N)


def test_fixed_rates_and_angles():
    rates = np.array([0.0, 0.1, -0.2]) * DEG
    alpha0, plane, omega = _draw(FixedRates(rates, frame="inertial"), AngleDispersion(0.3, "fixed", 0.7), n=50)
    np.testing.assert_array_equal(omega, np.broadcast_to(rates, (50, 3)))
    np.testing.assert_array_equal(alpha0, 0.3)
    np.testing.assert_array_equal(plane, 0.7)
    assert TipOff(FixedRates(rates, frame="inertial"), AngleDispersion(0.3)).frame == "inertial"


def test_magnitude_rates_random_direction_is_isotropic():
    """The random direction of the tumbling law is uniform on the unit sphere, |ω0| the magnitude."""
    magnitude = 30.0 * DEG
    _, _, omega = _draw(MagnitudeRates(jnp.asarray(magnitude), jnp.asarray([0.0, 0.0, 1.0]), random=True))
    assert omega.shape == (N, 3) and omega.dtype == np.float64
    np.testing.assert_allclose(np.linalg.norm(omega, axis=1), magnitude, rtol=1e-13)
    u = omega / magnitude
    # uniform on the sphere: E u = 0 (Var u_i = 1/3), E u uᵀ = I/3 (Var u_i² = 1/5 − 1/9 = 4/45,
    # Var u_i u_j = E u_i² u_j² = 1/15); each within 4 standard errors of N draws
    assert np.max(np.abs(u.mean(axis=0))) < 4.0 * math.sqrt(1.0 / 3.0 / N)
    second = u.T @ u / N
    diagonal, off_diagonal = np.diag(second), second[~np.eye(3, dtype=bool)]
    assert np.max(np.abs(diagonal - 1.0 / 3.0)) < 4.0 * math.sqrt(4.0 / 45.0 / N)
    assert np.max(np.abs(off_diagonal)) < 4.0 * math.sqrt(1.0 / 15.0 / N)
    # Archimedes: each component is uniform on [−1, 1]; the azimuth about it is uniform on [0, 2π)
    for axis in range(3):
        assert stats.kstest(u[:, axis], stats.uniform(-1.0, 2.0).cdf).pvalue > P_MIN
    azimuth = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2.0 * math.pi)
    assert stats.kstest(azimuth, stats.uniform(0.0, 2.0 * math.pi).cdf).pvalue > P_MIN


def test_magnitude_rates_fixed_axis_is_the_normalised_axis():
    magnitude, axis = 12.0 * DEG, np.array([1.0, -2.0, 2.0])  # |axis| = 3
    law = MagnitudeRates(jnp.asarray(magnitude), jnp.asarray(axis), frame="inertial")
    _, _, omega = _draw(law, n=50)
    expected = magnitude * np.array([1.0, -2.0, 2.0]) / 3.0
    np.testing.assert_allclose(omega, np.broadcast_to(expected, (50, 3)), rtol=1e-15, atol=1e-18)
    assert np.all(omega == omega[0])  # the key is not used
    assert TipOff(law, AngleDispersion(0.0)).frame == "inertial"


def test_magnitude_rates_reject_a_zero_axis_and_a_bad_magnitude():
    with pytest.raises(ValueError, match="not all zero"):  # the direction would be 0/0 = NaN
        MagnitudeRates(jnp.asarray(0.1), jnp.zeros(3))
    with pytest.raises(ValueError, match="non-negative"):
        MagnitudeRates(jnp.asarray(-0.1), jnp.asarray([1.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="3 finite values"):
        MagnitudeRates(jnp.asarray(0.1), jnp.asarray([1.0, np.nan, 0.0]))
    MagnitudeRates(jnp.asarray(0.1), jnp.zeros(3), random=True)  # the axis is not used


def test_random_plane_is_uniform_and_independent_of_the_rates():
    three_sigma = np.array([0.5, 2.5, 2.5]) * DEG
    alpha0, plane, omega = _draw(NormalRates(three_sigma), AngleDispersion(15.0 * DEG, "random"))
    np.testing.assert_array_equal(alpha0, 15.0 * DEG)
    assert plane.min() >= 0.0 and plane.max() < 2.0 * math.pi
    assert stats.kstest(plane, stats.uniform(0.0, 2.0 * math.pi).cdf).pvalue > P_MIN
    for axis in range(3):
        assert abs(np.corrcoef(plane, omega[:, axis])[0, 1]) < 4.0 / math.sqrt(N)
    # the rates drawn for a key do not depend on whether the plane is random
    _, _, omega_fixed_plane = _draw(NormalRates(three_sigma), AngleDispersion(15.0 * DEG, "fixed"))
    np.testing.assert_array_equal(omega, omega_fixed_plane)


def test_realisation_is_the_same_whatever_the_chunk():
    tip_off = TipOff(RayleighRates(0.05 * DEG, 0.1 * DEG), AngleDispersion(0.2, "random"))
    seed = jnp.asarray(7)
    indices = np.arange(1000)
    whole = _sample_batch(tip_off, seed, jnp.asarray(indices))
    chunks = [_sample_batch(tip_off, seed, jnp.asarray(chunk)) for chunk in np.array_split(indices, range(7, 1000, 7))]
    for field, whole_field in enumerate(whole):
        np.testing.assert_array_equal(np.concatenate([np.asarray(c[field]) for c in chunks]), np.asarray(whole_field))
    alone = _sample_batch(tip_off, seed, jnp.asarray([537]))
    # replayed by hand and eagerly (no jit, no vmap)
    by_hand = tip_off.sample(realisation_key(7, "tip_off", 537))
    for field in range(3):
        np.testing.assert_array_equal(np.asarray(alone[field])[0], np.asarray(whole[field])[537])
        np.testing.assert_array_equal(np.asarray(by_hand[field]), np.asarray(whole[field])[537])


def test_key_is_fold_in_of_stream_then_index():
    expected = jax.random.fold_in(jax.random.fold_in(jax.random.key(3), STREAMS["sensor_noise"]), 12)
    np.testing.assert_array_equal(
        jax.random.key_data(realisation_key(3, "sensor_noise", 12)), jax.random.key_data(expected)
    )
    with pytest.raises(ValueError, match="unknown random stream"):
        realisation_key(3, "tipoff", 0)


def test_streams_and_seeds_are_independent():
    law = NormalRates(np.array([1.0, 1.0, 1.0]))
    _, _, tip_off = _draw(law, n=5000, stream="tip_off")
    _, _, noise = _draw(law, n=5000, stream="sensor_noise")
    _, _, other_seed = _draw(law, n=5000, seed=SEED + 1)
    bound = 4.0 / math.sqrt(5000)
    for axis in range(3):
        assert abs(np.corrcoef(tip_off[:, axis], noise[:, axis])[0, 1]) < bound
        assert abs(np.corrcoef(tip_off[:, axis], other_seed[:, axis])[0, 1]) < bound
    # neighbouring realisations are independent too
    assert abs(np.corrcoef(tip_off[:-1, 1], tip_off[1:, 1])[0, 1]) < bound


def test_invalid_laws_are_rejected():
    with pytest.raises(ValueError, match="shape"):
        NormalRates(np.ones(2))
    with pytest.raises(ValueError, match="non-negative"):
        NormalRates(np.array([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="frame"):
        RayleighRates(0.1, frame="body")
    with pytest.raises(ValueError, match="non-negative"):
        UniformRates(-1.0)
    with pytest.raises(ValueError, match="plane"):
        AngleDispersion(0.1, "sometimes")
    with pytest.raises(ValueError, match=r"\[0, pi\]"):
        AngleDispersion(4.0)


def test_laws_can_be_built_from_traced_values():
    def magnitude_mean(sigma):
        law = RayleighRates(sigma)
        omega = jax.vmap(law.sample)(jax.random.split(jax.random.key(0), 256))
        return jnp.mean(jnp.hypot(omega[:, 1], omega[:, 2]))

    # draws are reparametrised (r = sigma * standard draw): the sample mean is linear in sigma
    value, derivative = jax.value_and_grad(jax.jit(magnitude_mean))(0.2)
    np.testing.assert_allclose(derivative, value / 0.2, rtol=1e-12)
