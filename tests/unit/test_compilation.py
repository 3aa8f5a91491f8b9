"""aerostab.compilation: backend-specific XLA options that must not change a single bit."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import aerostab as A
from aerostab import compilation
from aerostab.simulate import Integrator, simulate


def test_options_are_backend_specific():
    assert compilation.compiler_options("cpu") == {"xla_cpu_prefer_vector_width": 512}
    assert compilation.compiler_options("gpu") is None
    assert compilation.compiler_options() == compilation.COMPILER_OPTIONS.get(jax.default_backend())


def _model():
    sc = A.spacecraft_from_preset("samsat-qb50")
    env = A.Environment(A.CircularOrbit(330e3, np.radians(51.6), corotation=False))
    return A.AttitudeModel(sc, env, (A.AerodynamicTorque(), A.GravityGradientTorque()))


def test_wide_vectors_give_the_same_bits_as_xla_defaults():
    # 16 lanes: whole vector registers at either width (a lane in a loop's scalar tail rounds
    # differently, which is why the ensemble pads its lanes, montecarlo.ensemble.LANE_MULTIPLE)
    model = _model()
    rates = jax.random.normal(jax.random.key(3), (16, 3)) * np.radians(1.5)
    y0 = jax.vmap(lambda w: A.initial_state(model, np.radians(15.0), w))(rates)

    def run(y):
        result = simulate(model, y, 600.0, Integrator(3.5, until_horizon=True))
        return result.final_state, result.alpha_max_rad

    tuned = compilation.filter_jit(jax.vmap(run))(y0)
    plain = eqx.filter_jit(jax.vmap(run))(y0)
    for a, b in zip(tuned, plain, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert np.all(np.isfinite(np.asarray(tuned[1])))


def test_wrapper_exposes_the_jitted_function():
    doubled = compilation.filter_jit(lambda x: 2.0 * x)
    assert float(doubled(jnp.asarray(1.5))) == 3.0
    text = doubled.lower(jnp.asarray(1.5)).as_text()
    assert "multiply" in text
