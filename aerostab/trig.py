"""``sin`` and ``cos`` of float64 arrays as plain polynomial arithmetic (vectorisable, fusable).

Why: on the CPU backend, XLA lowers float64 ``sin``/``cos`` to calls that are neither
vectorised nor fused; with the orbit position evaluated at every Runge-Kutta stage they took
about two thirds of the right-hand side's time (measured in ``benchmarks/montecarlo.py``).
Here the argument is reduced by Cody–Waite with a three-part π/2 (the fdlibm constants,
exact products for ``|k| < 2**20``, i.e. ``|x| ≲ 1.6e6`` rad ≈ 2.6·10⁵ orbits) to
``r ∈ [−π/4, π/4]``, and the Taylor polynomials of degree 15 (sin) and 16 (cos) are summed by
Horner's rule; truncation is below 5e-17 on that interval, so the result is within 1–2 ulp
of the correctly rounded value (checked against numpy in ``tests/unit/test_trig.py``).
The functions are ordinary JAX expressions: they differentiate, vmap and run on any device.
"""

import math

import jax.numpy as jnp

_TWO_OVER_PI = 0.63661977236758134308
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of π/2
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_3 = 2.02226624871116645580e-21  # the rest

_SIN = [(-1.0) ** k / math.factorial(2 * k + 1) for k in range(8)]  # r, r³, …, r¹⁵
_COS = [(-1.0) ** k / math.factorial(2 * k) for k in range(9)]  # 1, r², …, r¹⁶


def _horner(coefficients, x):
    total = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        total = c + x * total
    return total


def sin_cos(x):
    """``(sin x, cos x)`` for float arrays, |x| ≤ 1.6e6 rad, to 1–2 ulp."""
    k = jnp.round(x * _TWO_OVER_PI)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    r2 = r * r
    s = r * _horner(_SIN, r2)
    c = _horner(_COS, r2)
    quadrant = k - 4.0 * jnp.floor(0.25 * k)  # k mod 4 ∈ {0, 1, 2, 3}
    sin = jnp.where(quadrant == 0.0, s, jnp.where(quadrant == 1.0, c, jnp.where(quadrant == 2.0, -s, -c)))
    cos = jnp.where(quadrant == 0.0, c, jnp.where(quadrant == 1.0, -s, jnp.where(quadrant == 2.0, -c, s)))
    return sin, cos
