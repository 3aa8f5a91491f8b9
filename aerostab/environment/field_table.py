r"""The geomagnetic field along a circular orbit, tabulated once and interpolated
(``docs/models.md#magnetic-control``): what every realisation of a detumbling study shares.

On a circular orbit that does not decay, every realisation passes the same positions at the same
times, ``r_N(t) = R r̂(u0 + ω_orb t)``, so ``B_N(t, r_N(t))`` is one function of time for the
whole study. :func:`field_table_along_orbit` evaluates the field model (IGRF to degree 13, or the
tilted dipole) and its rate along the orbit at nodes ``t_k = k h``; :class:`FieldTable` is the
piecewise cubic Hermite interpolant of those values and rates (uniform in space, like
:class:`aerostab.environment.orbit.FieldTaylorExpansion`). ``B_N`` varies on the orbital time
scale, at about ``2 ω_orb`` (≈ 2.3e-3 rad/s at 400 km) for a dipole, so the interpolation error
is about ``(2 ω_orb h)⁴/384`` of |B| (7e-10 at h = 10 s); IGRF's higher harmonics vary faster:
measured against IGRF-14 itself along a 400 km, 51.6° orbit, 2.5e-9 of |B| and 3e-7 of |dB/dt| at
h = 10 s, falling as h⁴ and h³ (``tests/unit/test_field_table.py`` bounds both).

Why: a cubic in time costs a few multiplications per Runge–Kutta stage, where the Taylor expansion
renewed every control cycle evaluated IGRF (two nested JVPs of a degree-13 synthesis) once per
cycle and per realisation: that was most of the B-dot loop's cost (``benchmarks/detumbling.py``).
The table is built outside the realisations' ``vmap`` (its inputs are the environment's, not the
state's), i.e. once per study.

Valid only for an orbit without decay whose realisations all start at the argument of latitude
``u0`` the table was built for (the detumbling runner checks both and otherwise keeps the Taylor
expansion).
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp

from aerostab import components
from aerostab.environment.geomagnetic import AbstractMagneticField
from aerostab.environment.orbit import Environment, magnetic_field_and_rate_components_N
from aerostab.trig import sin_cos

#: Default node spacing [s]: interpolation error 2.5e-9 of |B| for IGRF at 400 km (module notes).
DEFAULT_FIELD_TABLE_STEP_S = 10.0


class FieldTable(AbstractMagneticField):
    """``B_N(t)`` [T] by cubic Hermite interpolation of tabulated values and rates, uniform in space.

    Attributes:
        step_s: node spacing h [s] (static); node k is at ``t = k h``.
        b_N: (n, 3) field at the nodes [T]; b_rate_N: (n, 3) its time derivative along the orbit [T/s].
        gmst_at_epoch_rad, earth_rotation_rate_rad_s, epoch_year: those of the tabulated model.

    Beyond the last node the last interval's cubic is extrapolated (the builder adds a node past
    the horizon, so that a run never needs it).
    """

    b_N: jnp.ndarray
    b_rate_N: jnp.ndarray
    gmst_at_epoch_rad: jnp.ndarray
    earth_rotation_rate_rad_s: jnp.ndarray
    epoch_year: jnp.ndarray
    step_s: float = eqx.field(static=True)

    def components_N_of_time(self, t_s):
        """``B_N(t)`` [T] as a component tuple (its JVP in ``t`` is the interpolant's rate)."""
        h = self.step_s
        position = jnp.asarray(t_s, dtype=float) / h
        k = jnp.clip(jnp.floor(position), 0, self.b_N.shape[0] - 2).astype(int)
        s = position - k
        s2 = s * s
        s3 = s2 * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        b0, b1 = self.b_N[k], self.b_N[k + 1]
        r0, r1 = self.b_rate_N[k], self.b_rate_N[k + 1]
        return tuple(h00 * b0[i] + h * h10 * r0[i] + h01 * b1[i] + h * h11 * r1[i] for i in range(3))

    def components_N(self, t_s, r_N):
        zero = 0.0 * r_N[0]
        return tuple(b + zero for b in self.components_N_of_time(t_s))

    def field_components_E(self, t_s, r_E):
        # B_E = R3(θ) B_N (for callers that ask for Earth-fixed components)
        b_x, b_y, b_z = self.components_N_of_time(t_s)
        sin_t, cos_t = sin_cos(self.earth_rotation_angle_rad(t_s))
        zero = 0.0 * r_E[0]
        return (cos_t * b_x + sin_t * b_y + zero, cos_t * b_y - sin_t * b_x + zero, b_z + zero)


def field_table_along_orbit(
    environment: Environment, t_end_s: float, step_s: float = DEFAULT_FIELD_TABLE_STEP_S, u0_rad: float = 0.0
) -> FieldTable:
    """:class:`FieldTable` of ``environment.magnetic_field`` along its circular orbit from argument of
    latitude ``u0_rad`` at t = 0, with nodes every ``step_s`` up to past ``t_end_s`` [s].

    The rate at a node is ``dB_N/dt = ∂B_N/∂t + (∇B_N) v_N`` (one JVP,
    :func:`aerostab.environment.orbit.magnetic_field_and_rate_components_N`), all nodes in one
    vectorised evaluation.
    """
    field, orbit = environment.magnetic_field, environment.orbit
    if field is None:
        raise ValueError("field_table_along_orbit: the environment has no magnetic field")
    if orbit.decay:
        raise ValueError("field_table_along_orbit: a decaying orbit's positions differ by realisation")
    if not (math.isfinite(t_end_s) and t_end_s > 0 and math.isfinite(step_s) and step_s > 0):
        raise ValueError(f"field_table_along_orbit: t_end_s and step_s must be positive, got {t_end_s}, {step_s}")
    n_nodes = math.ceil(t_end_s / step_s - 1e-9) + 2  # one node past the horizon
    # evaluated on a padded count of nodes, so that horizons of one size class share a compiled program
    padded = _NODE_BLOCK * math.ceil(n_nodes / _NODE_BLOCK)
    times = jnp.arange(padded, dtype=float) * step_s
    b_N, b_rate_N = _field_and_rate_along_orbit(environment, times, jnp.asarray(u0_rad, dtype=float))
    return FieldTable(
        b_N[:n_nodes],
        b_rate_N[:n_nodes],
        field.gmst_at_epoch_rad,
        field.earth_rotation_rate_rad_s,
        field.epoch_year,
        step_s=float(step_s),
    )


#: Nodes are evaluated in multiples of this many (one compiled program per multiple).
_NODE_BLOCK = 2048


@eqx.filter_jit
def _field_and_rate_along_orbit(environment: Environment, times, u0_rad):
    """``(B_N, dB_N/dt)`` (n, 3) along the circular orbit at ``times`` from argument of latitude ``u0_rad``."""
    field, orbit = environment.magnetic_field, environment.orbit
    altitude = orbit.altitude_m
    rate = orbit.orbital_rate(altitude)

    def at(t):
        r_hat, radius, v_hat, speed = orbit.position_velocity_components_N(altitude, u0_rad + rate * t)
        position, velocity = components.scale(radius, r_hat), components.scale(speed, v_hat)
        b, b_rate = magnetic_field_and_rate_components_N(field, t, position, velocity)
        return jnp.stack(b), jnp.stack(b_rate)

    return jax.vmap(at)(times)
