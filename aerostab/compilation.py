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
"""

import equinox as eqx
import jax

#: XLA debug options per backend (``jax.jit(..., compiler_options=...)``).
COMPILER_OPTIONS = {"cpu": {"xla_cpu_prefer_vector_width": 512}}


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
