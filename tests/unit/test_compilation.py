"""aerostab.compilation: backend-specific XLA options that must not change a single bit, and the
process-wide CPU settings of :func:`aerostab.compilation.configure_cpu_backend`."""

import json
import os
import subprocess
import sys
import textwrap

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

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


def _multi_output_fusions(fun, *args) -> int:
    """Fused computations of the compiled ``fun`` that return a tuple (multi-output fusions)."""
    text = jax.jit(fun).lower(*args).compile().as_text()
    return sum(line.startswith("%fused_computation") and ") -> (" in line for line in text.splitlines())


def _shared_producer(x):
    a = x * x * x + x  # used by both outputs: one loop with MOF, recomputed in two without
    return a * 2.0, a * 3.0 + x


def test_this_process_compiles_with_multi_output_fusion():
    # tests/conftest.py configures the CPU backend as the CLI does
    assert compilation.MULTI_OUTPUT_FUSION_FLAG in os.environ.get("XLA_FLAGS", "")
    assert _multi_output_fusions(_shared_producer, jnp.ones(64)) >= 1


def _fresh_process(code: str, **env_changes) -> dict:
    """Run ``code`` (which prints one JSON line) in a new interpreter with the environment changed."""
    env = {key: value for key, value in os.environ.items() if key not in ("XLA_FLAGS", "JAX_NUM_CPU_DEVICES")}
    env.update(env_changes)
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


_CONFIGURE = """
import json, os
from aerostab import compilation
returned = compilation.configure_cpu_backend({argument})
import jax, jax.numpy as jnp
def shared(x):
    a = x * x * x + x
    return a * 2.0, a * 3.0 + x
text = jax.jit(shared).lower(jnp.ones(64)).compile().as_text()
print(json.dumps(dict(
    returned=returned,
    devices=len(jax.devices("cpu")),
    cores=compilation.usable_cores(),
    flags=os.environ.get("XLA_FLAGS", ""),
    multi_output=sum(line.startswith("%fused_computation") and ") -> (" in line for line in text.splitlines()),
)))
"""


def test_configure_cpu_backend_makes_a_device_per_core_and_turns_on_multi_output_fusion():
    out = _fresh_process(_CONFIGURE.format(argument=""))
    assert out["returned"] == out["cores"] == out["devices"]
    assert compilation.MULTI_OUTPUT_FUSION_FLAG in out["flags"]
    assert out["multi_output"] >= 1
    # the reference: XLA's defaults fuse no two outputs into one loop
    unconfigured = _CONFIGURE.replace("compilation.configure_cpu_backend({argument})", "None")
    plain = _fresh_process(unconfigured)
    assert plain["multi_output"] == 0 and plain["devices"] == 1


def test_configure_cpu_backend_keeps_what_the_caller_chose():
    out = _fresh_process(_CONFIGURE.format(argument="3"), JAX_NUM_CPU_DEVICES="1")
    assert out["returned"] is None and out["devices"] == 1
    assert out["multi_output"] >= 1  # the fusion flag is still added
    own = "--xla_backend_extra_options=xla_cpu_optimize_for_size --xla_force_host_platform_device_count=2"
    out = _fresh_process(_CONFIGURE.format(argument=""), XLA_FLAGS=own)
    assert out["returned"] is None and out["devices"] == 2
    assert out["flags"] == own and out["multi_output"] == 0
    out = _fresh_process(_CONFIGURE.format(argument="3"))
    assert out["returned"] == 3 and out["devices"] == 3


def test_configure_cpu_backend_changes_nothing_once_the_backends_started():
    jax.devices()  # started in this process
    flags = os.environ.get("XLA_FLAGS")
    assert compilation.configure_cpu_backend(4) is None
    assert os.environ.get("XLA_FLAGS") == flags
    assert len(jax.devices("cpu")) == 1


def test_configure_cpu_backend_called_too_late_warns_and_changes_nothing():
    code = """
    import json, os, warnings
    import jax, jax.numpy as jnp
    from aerostab import compilation
    jnp.ones(3).block_until_ready()  # the backends start here
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        returned = compilation.configure_cpu_backend()
    print(json.dumps(dict(returned=returned, devices=len(jax.devices("cpu")),
                          flags=os.environ.get("XLA_FLAGS", ""), warnings=[str(w.message) for w in caught])))
    """
    out = _fresh_process(code)
    assert out["returned"] is None and out["devices"] == 1 and out["flags"] == ""
    assert len(out["warnings"]) == 1 and "before the first JAX operation" in out["warnings"][0]


def test_configure_cpu_backend_rejects_a_device_count_below_one():
    code = """
    import json
    from aerostab import compilation
    try:
        compilation.configure_cpu_backend(0)
    except ValueError as error:
        print(json.dumps(dict(error=str(error))))
    """
    assert "cpu_devices must be at least 1" in _fresh_process(code)["error"]
    with pytest.raises(ValueError, match="at least 1"):  # also once the backends have started
        compilation.configure_cpu_backend(0)
