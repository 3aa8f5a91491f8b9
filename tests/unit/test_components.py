"""The component-form vector algebra (aerostab.components) against numpy's array operations."""

import jax.numpy as jnp
import numpy as np

from aerostab import components as C


def test_vector_algebra_matches_numpy():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 3))
    m = rng.normal(size=(3, 3)) + 3.0 * np.eye(3)
    split = lambda v: C.split(jnp.asarray(v))  # noqa: E731
    np.testing.assert_allclose(C.stack(C.cross(split(a), split(b))), np.cross(a, b), rtol=1e-15)
    assert float(C.dot(split(a), split(b))) == np.dot(a, b)
    rows = C.matrix_rows(jnp.asarray(m))
    np.testing.assert_allclose(C.stack(C.matvec(rows, split(a))), m @ a, rtol=1e-14)
    np.testing.assert_allclose(C.stack(C.matvec_transposed(rows, split(a))), m.T @ a, rtol=1e-14)
    np.testing.assert_allclose(np.array([C.stack(r) for r in C.transpose(rows)]), m.T)
    np.testing.assert_allclose(np.array([C.stack(r) for r in C.inverse_rows(rows)]), np.linalg.inv(m), rtol=1e-13)
    np.testing.assert_allclose(C.stack(C.normalise(split(a))), a / np.linalg.norm(a), rtol=1e-15)
    np.testing.assert_allclose(C.stack(C.axpy(0.5, split(a), split(b))), 0.5 * a + b, rtol=1e-15)
