"""Magnetic torque m × B (docs/models.md#torques) against numpy's cross product; the residual dipole."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aerostab.torques.magnetic import ResidualDipole, dipole_torque

rng = np.random.default_rng(3)


def test_dipole_torque_is_numpy_cross_and_orthogonal_to_field():
    dipoles, fields = rng.normal(size=(100, 3)) * 0.05, rng.normal(size=(100, 3)) * 3e-5
    for m, b in zip(dipoles, fields, strict=True):
        torque = np.asarray(dipole_torque(jnp.asarray(m), jnp.asarray(b)))
        np.testing.assert_allclose(torque, np.cross(m, b), rtol=1e-14, atol=1e-22)
        assert abs(torque @ b) <= 1e-15 * np.linalg.norm(m) * np.linalg.norm(b) ** 2
        assert abs(torque @ m) <= 1e-15 * np.linalg.norm(m) ** 2 * np.linalg.norm(b)
    # stacked (3, n) vectors, as in aerostab.components
    stacked = np.asarray(dipole_torque(jnp.asarray(dipoles.T), jnp.asarray(fields.T)))
    np.testing.assert_allclose(stacked.T, np.cross(dipoles, fields), rtol=1e-14, atol=1e-22)


def test_residual_dipole():
    dipole = ResidualDipole([1e-3, -2e-3, 5e-3])
    field = jnp.array([2e-5, 1e-5, -3e-5])
    np.testing.assert_allclose(dipole.dipole_B(field, None), [1e-3, -2e-3, 5e-3])
    np.testing.assert_allclose(dipole.torque_B(field, None), np.cross([1e-3, -2e-3, 5e-3], field), rtol=1e-14)
    # differentiable in the dipole, vmappable over fields
    grad = jax.grad(lambda d: dipole_torque(d, field)[0])(dipole.dipole_A_m2)
    np.testing.assert_allclose(grad, [0.0, field[2], -field[1]])
    batched = jax.vmap(lambda b: dipole.torque_B(b, None))(jnp.asarray(rng.normal(size=(8, 3))))
    assert batched.shape == (8, 3)
    with pytest.raises(ValueError, match="shape"):
        ResidualDipole([1.0, 2.0])
