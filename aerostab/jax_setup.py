"""How every aerostab process sets JAX up before its first JAX operation: 64-bit floats, the CPU backend's
settings and the persistent compilation cache (the CLI and the workers of ``--cluster`` alike, so that
their programs give the same bits). Importing this module imports no JAX."""

import os

#: Environment variable naming the persistent compilation cache's directory ("" turns it off).
CACHE_ENV = "AEROSTAB_JAX_CACHE_DIR"


def configure_jax(cpu_devices: int | None = None) -> None:
    """64-bit floats, the CPU backend's settings and the persistent compilation cache (before any array exists).

    The CPU settings (:func:`aerostab.compilation.configure_cpu_backend`): XLA's multi-output
    fusion, and one CPU device per core (or ``cpu_devices``: a worker of a local cluster takes its
    share of the cores), over which the Monte Carlo ensemble shards its chunks. The CLI calls it once
    the study has passed its checks; the workers of ``--cluster`` call it too, before their first JAX
    operation (:mod:`aerostab.cluster`).
    """
    import jax

    from aerostab.compilation import configure_cpu_backend
    from aerostab.precision import enable_x64

    enable_x64()
    configure_cpu_backend(cpu_devices)
    if jax.config.jax_compilation_cache_dir is not None:
        return
    cache_dir = os.environ.get(CACHE_ENV, os.path.join(os.path.expanduser("~"), ".cache", "aerostab", "jax"))
    if cache_dir:
        jax.config.update("jax_compilation_cache_dir", cache_dir)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
