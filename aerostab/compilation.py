"""XLA options for aerostab's compiled integration loops, chosen per backend at the first call.

On the CPU, XLA asks LLVM for 256-bit vectors by default, so an AVX-512 core runs the loops
of a ``vmap``ped integrator four lanes at a time instead of eight. ``xla_cpu_prefer_vector_width
= 512`` lets it use the full registers: measured on the Monte Carlo benchmark problem (RK4 that
lands on face crossings, h = 3.5 s, ``run_ensemble`` of 16384 realisations, a 2-core AVX-512
Xeon VM, quiet) 1105 → 1590 realisation-orbits/s wall, 847 → 1290 per CPU-second. Lanes that
fill whole registers give the same bits at either width (no fast-math: LLVM does not reassociate
or contract floating-point operations when it vectorises); lanes in a loop's scalar tail do not,
hence :func:`aerostab.montecarlo.ensemble.whole_vector_lanes`. On CPUs without AVX-512
LLVM falls back to the widest vectors they have. Other backends get no options.

Two more settings exist only process-wide, before JAX's backends start, so
:func:`configure_cpu_backend` sets them (the CLI, the benchmarks and the test set-up call it;
importing aerostab does not):

- **Multi-output fusion** (``--xla_backend_extra_options=xla_cpu_use_multi_output_fusion`` in
  ``XLA_FLAGS``; off by default in XLA's CPU pipeline, and not settable per compilation). Without
  it XLA's loop fusion copies every shared producer into each consumer: the three components of
  dω/dt each recomputed the direction cosines, the flow direction and the torques (the ensemble's
  chunk held 6925 fused operations; with it 3279). The same operations, grouped into other
  loops: where LLVM contracts a multiply and an add into one FMA depends on that grouping, so
  results move by round-off (the final state by up to 2e-14 over 600 s of the benchmark case),
  and every lane of one compiled program still gives the same bits. Measured on the Monte Carlo
  benchmark problem (16384 realisations over a third of an orbit, one XLA thread): 1948 → 2764
  realisation-orbits/s at h = 3.5 s, 5321 → 6573/s at h = 12 s.
- **One CPU device per core** (``jax_num_cpu_devices``). On one CPU device XLA splits the larger
  loops over a thread pool, which on a 2-core VM kept 1.2–1.7 cores busy; with a device per
  core the ensemble shards each chunk's lanes over the devices, one loop per device
  (:mod:`aerostab.montecarlo.ensemble`). Same problem, default threads, multi-output fusion on:
  one device 2587 and 6880/s at h = 3.5 and 12 s, two devices 6723 and 17320/s.
"""

import os
import warnings

import equinox as eqx
import jax

#: XLA debug options per backend (``jax.jit(..., compiler_options=...)``).
COMPILER_OPTIONS = {"cpu": {"xla_cpu_prefer_vector_width": 512}}


#: XLA_FLAGS entry that turns on XLA's multi-output fusion on the CPU (see the module notes).
MULTI_OUTPUT_FUSION_FLAG = "--xla_backend_extra_options=xla_cpu_use_multi_output_fusion"


def _backends_started() -> bool:
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except (ImportError, AttributeError):  # JAX moved it: then jax.config.update below raises if too late
        return False


def usable_cores() -> int:
    """CPU cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def configure_cpu_backend(cpu_devices: int | None = None) -> int | None:
    """Multi-output fusion and ``cpu_devices`` CPU devices (default: :func:`usable_cores`).

    Must run before the first JAX operation of the process (XLA reads ``XLA_FLAGS`` and JAX
    creates its CPU devices when the backends start). What the caller chose is kept: an
    ``XLA_FLAGS`` that already sets ``xla_backend_extra_options`` or
    ``xla_force_host_platform_device_count``, a ``JAX_NUM_CPU_DEVICES`` variable or an earlier
    ``jax_num_cpu_devices`` update. Other backends (a GPU) are unaffected; the CPU devices then
    only exist beside them.

    Returns:
        the number of CPU devices asked for, or ``None`` when nothing could be changed (the
        backends had started: a :class:`RuntimeWarning` says so where a setting is missing) or
        the caller had already chosen the device count.
    """
    if cpu_devices is not None and int(cpu_devices) < 1:
        raise ValueError(f"cpu_devices must be at least 1, got {cpu_devices}")
    flags = os.environ.get("XLA_FLAGS", "")
    add_flag = "xla_backend_extra_options" not in flags
    chosen = bool(
        "xla_force_host_platform_device_count" in flags
        or os.environ.get("JAX_NUM_CPU_DEVICES")
        or jax.config.jax_num_cpu_devices not in (None, -1)
    )
    if _backends_started():
        if add_flag or not chosen:
            warnings.warn(
                "configure_cpu_backend: JAX's backends have already started, so XLA's multi-output fusion "
                "and the CPU device count stay as they are; call it before the first JAX operation",
                RuntimeWarning,
                stacklevel=2,
            )
        return None
    if add_flag:
        os.environ["XLA_FLAGS"] = f"{flags} {MULTI_OUTPUT_FUSION_FLAG}".strip()
    if chosen:
        return None
    count = usable_cores() if cpu_devices is None else int(cpu_devices)
    jax.config.update("jax_num_cpu_devices", count)
    return count


def compiler_options(backend: str | None = None) -> dict | None:
    """The options of :data:`COMPILER_OPTIONS` for ``backend`` (default: JAX's default backend)."""
    return COMPILER_OPTIONS.get(backend or jax.default_backend())


class filter_jit:  # noqa: N801 (a decorator, named like eqx.filter_jit)
    """``eqx.filter_jit(fun)`` compiled with :func:`compiler_options` of the default backend.

    The backend is looked up at the first call, not at import (importing aerostab must not
    initialise JAX's backends); attributes such as ``lower`` are those of the jitted function.
    """

    def __init__(self, fun):
        self._fun = fun
        self._jitted = {}
        self.__wrapped__ = fun
        self.__doc__ = fun.__doc__
        self.__name__ = getattr(fun, "__name__", "jitted")

    def _for_backend(self):
        backend = jax.default_backend()
        if backend not in self._jitted:
            options = compiler_options(backend)
            self._jitted[backend] = eqx.filter_jit(self._fun, **({"compiler_options": options} if options else {}))
        return self._jitted[backend]

    def __call__(self, *args, **kwargs):
        return self._for_backend()(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._for_backend(), name)
