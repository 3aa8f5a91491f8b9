"""The polynomial sin/cos against numpy's (correctly rounded to within an ulp) libm values."""

import jax
import jax.numpy as jnp
import numpy as np

from aerostab.trig import sin_cos


def test_sin_cos_match_numpy_to_two_ulp_over_many_orbits():
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [
            np.linspace(-20.0, 20.0, 40001),
            rng.uniform(-1.5e6, 1.5e6, 100000),
            np.arange(-64, 65) * (np.pi / 4),  # quadrant boundaries
            [0.0, 1e-300, -1e-12],
        ]
    )
    s, c = (np.asarray(v) for v in jax.jit(sin_cos)(jnp.asarray(x)))
    assert np.max(np.abs(s - np.sin(x))) <= 2.5e-16
    assert np.max(np.abs(c - np.cos(x))) <= 2.5e-16


def test_sin_cos_derivatives_are_cos_and_minus_sin():
    x = jnp.linspace(-7.0, 7.0, 101)
    ds = jax.vmap(jax.grad(lambda v: sin_cos(v)[0]))(x)
    dc = jax.vmap(jax.grad(lambda v: sin_cos(v)[1]))(x)
    np.testing.assert_allclose(np.asarray(ds), np.cos(np.asarray(x)), atol=1e-15)
    np.testing.assert_allclose(np.asarray(dc), -np.sin(np.asarray(x)), atol=1e-15)
