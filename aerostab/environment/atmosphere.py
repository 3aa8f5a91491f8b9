"""Atmosphere density models ρ(H) (``docs/models.md#orbit-and-atmosphere``).

``gost4401-81`` (default) and ``us1976`` are tables shipped in ``aerostab/data`` and
interpolated log-linearly, ``ρ(H) = exp(interp(H, H_i, ln ρ_i))``. Altitudes outside a
table are *not* extrapolated: the study layer rejects them before a run, and inside a
compiled run (a decaying orbit leaving the table) the density is NaN, so that the
realisation is counted as failed instead of silently continuing.
"""

import abc

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from aerostab.environment.names import EXPONENTIAL_ALTITUDE_RANGE_M, read_atmosphere_table


class AbstractAtmosphere(eqx.Module):
    """An atmosphere: ``density(altitude_m) -> kg/m³``, with its valid altitude range."""

    @abc.abstractmethod
    def density(self, altitude_m):
        """Mass density [kg/m³] at geometric altitude ``altitude_m`` [m]."""

    @property
    @abc.abstractmethod
    def altitude_range_m(self) -> tuple[float, float]:
        """Closed interval of altitudes [m] where the model is defined."""


class TabulatedAtmosphere(AbstractAtmosphere):
    """Log-linear interpolation in a density table.

    On a uniform altitude grid (the shipped tables: 1 km) the interval is found by index
    arithmetic instead of a binary search, which matters in the right-hand side under ``vmap``.
    """

    altitude_m: jnp.ndarray
    log_density: jnp.ndarray
    name: str = eqx.field(static=True)
    source: str = eqx.field(static=True)
    uniform_step_m: float | None = eqx.field(static=True, default=None)

    def density(self, altitude_m):
        inside = (altitude_m >= self.altitude_m[0]) & (altitude_m <= self.altitude_m[-1])
        if self.uniform_step_m is None:
            log_rho = jnp.interp(altitude_m, self.altitude_m, self.log_density)
        else:
            position = (altitude_m - self.altitude_m[0]) / self.uniform_step_m
            index = jnp.clip(jnp.floor(position), 0, self.altitude_m.shape[0] - 2).astype(int)
            fraction = position - index
            log_rho = self.log_density[index] + fraction * (self.log_density[index + 1] - self.log_density[index])
        return jnp.where(inside, jnp.exp(log_rho), jnp.nan)

    @property
    def altitude_range_m(self):
        return float(self.altitude_m[0]), float(self.altitude_m[-1])


class ExponentialAtmosphere(AbstractAtmosphere):
    """``ρ = ρ0·exp(−(H − H0)/H_s)`` , defined on ``[min_altitude_m, max_altitude_m]``."""

    rho0_kg_m3: jnp.ndarray
    h0_m: jnp.ndarray
    scale_height_m: jnp.ndarray
    min_altitude_m: float = eqx.field(static=True, default=EXPONENTIAL_ALTITUDE_RANGE_M[0])
    max_altitude_m: float = eqx.field(static=True, default=EXPONENTIAL_ALTITUDE_RANGE_M[1])

    def __check_init__(self):
        if np.any(np.asarray(self.rho0_kg_m3) <= 0) or np.any(np.asarray(self.scale_height_m) <= 0):
            raise ValueError("exponential atmosphere: rho0_kg_m3 and scale_height_m must be positive")

    def density(self, altitude_m):
        inside = (altitude_m >= self.min_altitude_m) & (altitude_m <= self.max_altitude_m)
        rho = self.rho0_kg_m3 * jnp.exp(-(altitude_m - self.h0_m) / self.scale_height_m)
        return jnp.where(inside, rho, jnp.nan)

    @property
    def altitude_range_m(self):
        return self.min_altitude_m, self.max_altitude_m


def load_table_atmosphere(name: str = "gost4401-81") -> TabulatedAtmosphere:
    """The tabulated atmosphere ``name`` (one of :data:`ATMOSPHERE_TABLES`)."""
    altitude_m, log_density, source = read_atmosphere_table(name)
    steps = np.diff(altitude_m)
    uniform = float(steps[0]) if np.allclose(steps, steps[0], rtol=0, atol=1e-9 * steps[0]) else None
    return TabulatedAtmosphere(
        jnp.asarray(altitude_m), jnp.asarray(log_density), name=name, source=source, uniform_step_m=uniform
    )
