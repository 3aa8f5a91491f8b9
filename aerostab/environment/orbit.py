"""Circular orbit (optionally slowly decaying), flow relative to the atmosphere, and the
environment sample shared by all torques in one right-hand-side call (SPEC §2, §3).

Frames:

- ``N``: inertial, Earth-centred; z along the Earth's rotation axis.
- orbit: node ``n̂ = (cos Ω, sin Ω, 0)``, normal ``ĥ = (sin i sin Ω, −sin i cos Ω, cos i)``,
  ``p̂ = ĥ × n̂``; radius ``r̂(u) = cos u n̂ + sin u p̂`` at argument of latitude ``u``.
- ``O`` (orbital / "trajectory" frame, SPEC §3): axis 1 along the velocity relative to the
  atmosphere, axis 2 along the radius (zenith), axis 3 = axis 1 × axis 2.

Circular-orbit relations (SPEC §2): ``V = sqrt(μ/(R_E+H))``, ``ω_orb = sqrt(μ/(R_E+H)³)``,
``q = ρ V_rel²/2``. With co-rotation on, ``V_rel = V − ω_E × r`` (still normal to r).
Slow decay: ``dH/dt = da/dt = −σ_x ρ sqrt(μ a)``, ``σ_x = c0 A / m`` with the
attitude-dependent projected area A (computed in :mod:`aerostab.dynamics`).
"""

import equinox as eqx
import jax
import jax.numpy as jnp

from aerostab import components
from aerostab.constants import EARTH_MU_M3_S2, EARTH_RADIUS_M, EARTH_ROTATION_RATE_RAD_S
from aerostab.environment.atmosphere import AbstractAtmosphere, load_table_atmosphere
from aerostab.trig import sin_cos


class CircularOrbit(eqx.Module):
    """A circular orbit of initial altitude ``altitude_m`` [m] (SPEC §2).

    ``decay`` and ``corotation`` are static switches: they select equations, not values.
    The atmosphere co-rotates with the Earth by default (SPEC §3); the paper's analytic laws
    ignore that rotation, so comparisons with them pass ``corotation=False``.
    """

    altitude_m: jnp.ndarray
    inclination_rad: jnp.ndarray
    raan_rad: jnp.ndarray
    mu_m3_s2: jnp.ndarray
    earth_radius_m: jnp.ndarray
    earth_rotation_rate_rad_s: jnp.ndarray
    decay: bool = eqx.field(static=True)
    corotation: bool = eqx.field(static=True)

    def __init__(
        self,
        altitude_m,
        inclination_rad=0.0,
        raan_rad=0.0,
        *,
        decay=False,
        corotation=True,
        mu_m3_s2=EARTH_MU_M3_S2,
        earth_radius_m=EARTH_RADIUS_M,
        earth_rotation_rate_rad_s=EARTH_ROTATION_RATE_RAD_S,
    ):
        self.altitude_m = jnp.asarray(altitude_m, dtype=float)
        self.inclination_rad = jnp.asarray(inclination_rad, dtype=float)
        self.raan_rad = jnp.asarray(raan_rad, dtype=float)
        self.mu_m3_s2 = jnp.asarray(mu_m3_s2, dtype=float)
        self.earth_radius_m = jnp.asarray(earth_radius_m, dtype=float)
        self.earth_rotation_rate_rad_s = jnp.asarray(earth_rotation_rate_rad_s, dtype=float)
        self.decay = bool(decay)
        self.corotation = bool(corotation)

    def orbital_rate(self, altitude_m):
        """ω_orb(H) = sqrt(μ/(R_E+H)³) [rad/s]."""
        return jnp.sqrt(self.mu_m3_s2 / (self.earth_radius_m + altitude_m) ** 3)

    def speed(self, altitude_m):
        """V(H) = sqrt(μ/(R_E+H)) [m/s]."""
        return jnp.sqrt(self.mu_m3_s2 / (self.earth_radius_m + altitude_m))

    def plane_axes_N(self):
        """(n̂, p̂, ĥ): node, in-plane 90° ahead of the node, orbit normal; inertial components."""
        ci, si = jnp.cos(self.inclination_rad), jnp.sin(self.inclination_rad)
        cO, sO = jnp.cos(self.raan_rad), jnp.sin(self.raan_rad)
        node = jnp.stack([cO, sO, 0.0 * cO])
        normal = jnp.stack([si * sO, -si * cO, ci])
        return node, jnp.cross(normal, node), normal

    def position_velocity_components_N(self, altitude_m, argument_of_latitude_rad):
        """``(r̂, R, v̂, V)``: unit radius and unit velocity as component tuples, radius [m], speed [m/s]."""
        node, perp, _ = self.plane_axes_N()
        su, cu = sin_cos(argument_of_latitude_rad)
        r_hat = tuple(cu * node[i] + su * perp[i] for i in range(3))
        v_hat = tuple(cu * perp[i] - su * node[i] for i in range(3))
        return r_hat, self.earth_radius_m + altitude_m, v_hat, self.speed(altitude_m)

    def position_velocity_N(self, altitude_m, argument_of_latitude_rad):
        """Inertial position [m] and velocity [m/s] on the circular orbit."""
        r_hat, radius, v_hat, speed = self.position_velocity_components_N(altitude_m, argument_of_latitude_rad)
        return components.stack(components.scale(radius, r_hat)), components.stack(components.scale(speed, v_hat))

    def relative_velocity_components_N(self, r_hat, radius_m, v_hat, speed_m_s):
        """Velocity relative to the atmosphere [m/s] as components: ``V v̂ − ω_E ẑ × R r̂`` if co-rotating."""
        velocity = components.scale(speed_m_s, v_hat)
        if not self.corotation:
            return velocity
        spin = self.earth_rotation_rate_rad_s * radius_m
        return (velocity[0] + spin * r_hat[1], velocity[1] - spin * r_hat[0], velocity[2])

    def relative_velocity_N(self, position_N, velocity_N):
        """Velocity relative to the atmosphere [m/s]: ``v − ω_E ẑ × r`` if co-rotating, else v."""
        if not self.corotation:
            return velocity_N
        omega_earth_N = jnp.stack([0.0, 0.0, self.earth_rotation_rate_rad_s])
        return velocity_N - jnp.cross(omega_earth_N, position_N)

    def flow_direction_components_N(self, altitude_m, argument_of_latitude_rad):
        """``(ê_N, V_rel, r̂_N)``: unit flow direction and unit radius (components), relative speed [m/s]."""
        return self.flow_direction_from_components_N(
            *self.position_velocity_components_N(altitude_m, argument_of_latitude_rad)
        )

    def flow_direction_from_components_N(self, r_hat, radius_m, v_hat, speed_m_s):
        """:meth:`flow_direction_components_N` from the output of :meth:`position_velocity_components_N`."""
        if not self.corotation:
            return v_hat, speed_m_s, r_hat
        v_rel = self.relative_velocity_components_N(r_hat, radius_m, v_hat, speed_m_s)
        speed_rel = jnp.sqrt(components.dot(v_rel, v_rel))
        return components.scale(1.0 / speed_rel, v_rel), speed_rel, r_hat

    def dcm_NO(self, altitude_m, argument_of_latitude_rad):
        """Columns: orbital-frame axes (flow, zenith, e1 × e2) in inertial components."""
        r_N, v_N = self.position_velocity_N(altitude_m, argument_of_latitude_rad)
        e1 = self.relative_velocity_N(r_N, v_N)
        e1 = e1 / jnp.linalg.norm(e1)
        e2 = r_N / jnp.linalg.norm(r_N)
        return jnp.stack([e1, e2, jnp.cross(e1, e2)], axis=1)

    def orbital_frame_rate_N(self, altitude_m, argument_of_latitude_rad):
        """Angular velocity of the orbital frame O relative to N [rad/s], inertial components.

        Exact for any switch setting: ``[ω×] = (dC_NO/dt) C_NOᵀ`` with ``du/dt = ω_orb``.
        """
        dcm, ddcm_du = jax.jvp(
            lambda u: self.dcm_NO(altitude_m, u), (argument_of_latitude_rad,), (jnp.ones_like(altitude_m),)
        )
        skew = (ddcm_du * self.orbital_rate(altitude_m)) @ dcm.T
        return jnp.stack([skew[2, 1], skew[0, 2], skew[1, 0]])


class Environment(eqx.Module):
    """Everything outside the spacecraft: orbit and atmosphere (later: geomagnetic field)."""

    orbit: CircularOrbit
    atmosphere: AbstractAtmosphere

    def __init__(self, orbit: CircularOrbit, atmosphere: AbstractAtmosphere | None = None):
        self.orbit = orbit
        self.atmosphere = load_table_atmosphere("gost4401-81") if atmosphere is None else atmosphere


class EnvironmentSample(eqx.Module):
    """The environment at one instant, in the frames the torques need (SPEC §4 idiom 2).

    Attributes:
        dcm_BN: inertial → body rotation, ``v_B = dcm_BN @ v_N``.
        flow_direction_B: unit velocity of the spacecraft relative to the atmosphere, body
            axes — the ``ê = (cos α, sin α sin φ, sin α cos φ)`` of SPEC §3.
        radius_unit_B: unit radius vector (zenith), body axes.
        dynamic_pressure_Pa: ``q = ρ V_rel²/2``.
        face_signs: the signs used for ``|ê_i|`` in projected areas: ``sign(ê)``, or the
            signs frozen by the integrator over a step (see :mod:`aerostab.simulate`).
        density_kg_m3, speed_rel_m_s, orbital_rate_rad_s, position_N, velocity_N.
    """

    dcm_BN: jnp.ndarray
    flow_direction_B: jnp.ndarray
    radius_unit_B: jnp.ndarray
    dynamic_pressure_Pa: jnp.ndarray
    density_kg_m3: jnp.ndarray
    speed_rel_m_s: jnp.ndarray
    orbital_rate_rad_s: jnp.ndarray
    position_N: jnp.ndarray
    velocity_N: jnp.ndarray
    face_signs: jnp.ndarray


def sample_environment(
    environment: Environment, dcm_BN, altitude_m, argument_of_latitude_rad, face_signs=None
) -> EnvironmentSample:
    """Evaluate the environment once for a right-hand-side call (``dcm_BN`` a (3, 3) array)."""
    return sample_environment_components(
        environment, components.matrix_rows(dcm_BN), altitude_m, argument_of_latitude_rad, face_signs
    )


def sample_environment_components(
    environment: Environment, dcm_BN_rows, altitude_m, argument_of_latitude_rad, face_signs=None
) -> EnvironmentSample:
    """:func:`sample_environment` with the rotation given by rows (the form the RHS computes it in)."""
    orbit = environment.orbit
    r_hat, radius, v_hat, speed = orbit.position_velocity_components_N(altitude_m, argument_of_latitude_rad)
    flow_N, speed_rel, r_hat_N = orbit.flow_direction_from_components_N(r_hat, radius, v_hat, speed)
    density = environment.atmosphere.density(altitude_m)
    flow_B = components.matvec(dcm_BN_rows, flow_N)
    flow_direction_B = components.stack(flow_B)
    return EnvironmentSample(
        dcm_BN=jnp.stack([components.stack(row) for row in dcm_BN_rows]),
        flow_direction_B=flow_direction_B,
        radius_unit_B=components.stack(components.matvec(dcm_BN_rows, r_hat_N)),
        dynamic_pressure_Pa=0.5 * density * speed_rel**2,
        density_kg_m3=density,
        speed_rel_m_s=speed_rel,
        orbital_rate_rad_s=orbit.orbital_rate(altitude_m),
        position_N=components.stack(components.scale(radius, r_hat)),
        velocity_N=components.stack(components.scale(speed, v_hat)),
        face_signs=components.stack(tuple(jnp.sign(e) for e in flow_B)) if face_signs is None else face_signs,
    )
