"""Test set-up: the CPU backend as the CLI configures it (one device here), 64-bit floats first
thing (aerostab needs float64 everywhere), a persistent JIT cache for speed."""

import os

import jax

from aerostab.compilation import configure_cpu_backend

# XLA's multi-output fusion, as `aerostab run` compiles (one CPU device: the multi-device path
# is tested in subprocesses, tests/montecarlo/test_ensemble.py)
configure_cpu_backend(cpu_devices=1)
jax.config.update("jax_enable_x64", True)
_default_cache = os.path.join(os.path.expanduser("~"), ".cache", "aerostab", "jax-tests")
_cache = os.environ.get("AEROSTAB_TEST_JAX_CACHE", _default_cache)
jax.config.update("jax_compilation_cache_dir", _cache)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
