"""Circular orbit (optionally slowly decaying), flow relative to the atmosphere, and the
environment sample shared by all torques in one right-hand-side call
(``docs/models.md#orbit-and-atmosphere``, ``docs/models.md#spacecraft-and-frames``).

Frames:

- ``N``: inertial, Earth-centred; z along the Earth's rotation axis.
- orbit: node ``n̂ = (cos Ω, sin Ω, 0)``, normal ``ĥ = (sin i sin Ω, −sin i cos Ω, cos i)``,
  ``p̂ = ĥ × n̂``; radius ``r̂(u) = cos u n̂ + sin u p̂`` at argument of latitude ``u``.
- ``O`` (orbital / "trajectory" frame): axis 1 along the velocity relative to the
  atmosphere, axis 2 along the radius (zenith), axis 3 = axis 1 × axis 2.

Circular-orbit relations: ``V = sqrt(μ/(R_E+H))``, ``ω_orb = sqrt(μ/(R_E+H)³)``,
``q = ρ V_rel²/2``. With co-rotation on, ``V_rel = V − ω_E × r`` (still normal to r).
Slow decay: ``dH/dt = da/dt = −σ_x ρ sqrt(μ a)``, ``σ_x = c0 A / m`` with the
attitude-dependent projected area A (computed in :mod:`aerostab.dynamics`).

Geomagnetic field (optional): ``B_N(t, r_N)`` of an
:class:`aerostab.environment.geomagnetic.AbstractMagneticField`, with ``t`` the simulation
time (= time since the field's epoch: the field turns with the Earth). The sample carries it
in body axes, ``B_B = C_BN B_N``, and its rate as the body sees it,

    ``dB_B/dt = C_BN (dB_N/dt) − ω_B × B_B``,   ``dB_N/dt = ∂B_N/∂t + (∇B_N) v_N``,

the first term being the Earth's rotation (and IGRF's secular variation), the second the
orbital motion along the inertial velocity ``v_N``; both come from one forward-mode JVP of the
field model with tangent ``(1, v_N)``. (The radial velocity of a decaying orbit, ~1e-3 m/s
against 7.7 km/s, is left out.) :class:`FieldTaylorExpansion` replaces a field model by its
quadratic expansion in time along the orbit (the detumbling integrator evaluates IGRF once per
control cycle through it).
"""

import equinox as eqx
import jax
import jax.numpy as jnp

from aerostab import components
from aerostab.constants import EARTH_MU_M3_S2, EARTH_RADIUS_M, EARTH_ROTATION_RATE_RAD_S
from aerostab.environment.atmosphere import AbstractAtmosphere, load_table_atmosphere
from aerostab.environment.geomagnetic import AbstractMagneticField
from aerostab.trig import sin_cos


class CircularOrbit(eqx.Module):
    """A circular orbit of initial altitude ``altitude_m`` [m].

    ``decay`` and ``corotation`` are static switches: they select equations, not values.
    The atmosphere co-rotates with the Earth by default; the paper's analytic laws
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
    """Everything outside the spacecraft: orbit, atmosphere and (optionally) the geomagnetic field.

    Attributes:
        orbit: the :class:`CircularOrbit`.
        atmosphere: density model (default GOST 4401-81).
        magnetic_field: an :class:`aerostab.environment.geomagnetic.AbstractMagneticField`
            (:class:`~aerostab.environment.geomagnetic.TiltedDipole`,
            :class:`~aerostab.environment.geomagnetic.IGRF`; see ``magnetic_field_from_name``), or
            ``None``: no field, and ``field_B = field_rate_B = 0`` in every sample at no cost.
    """

    orbit: CircularOrbit
    atmosphere: AbstractAtmosphere
    magnetic_field: AbstractMagneticField | None

    def __init__(
        self,
        orbit: CircularOrbit,
        atmosphere: AbstractAtmosphere | None = None,
        magnetic_field: AbstractMagneticField | None = None,
    ):
        self.orbit = orbit
        self.atmosphere = load_table_atmosphere("gost4401-81") if atmosphere is None else atmosphere
        self.magnetic_field = magnetic_field

    def __check_init__(self):
        if self.magnetic_field is not None and not isinstance(self.magnetic_field, AbstractMagneticField):
            raise TypeError(
                "Environment.magnetic_field must be an AbstractMagneticField (TiltedDipole, IGRF) or None, "
                f"got {type(self.magnetic_field).__name__}"
            )


def _zero_vector():
    return jnp.zeros(3)


class EnvironmentSample(eqx.Module):
    """The environment at one instant, in the frames the torques need.

    It is computed once per right-hand-side call and shared by every torque.

    Attributes:
        dcm_BN: inertial → body rotation, ``v_B = dcm_BN @ v_N``.
        flow_direction_B: unit velocity of the spacecraft relative to the atmosphere, body
            axes — the ``ê = (cos α, sin α sin φ, sin α cos φ)`` of ``docs/models.md#spacecraft-and-frames``.
        radius_unit_B: unit radius vector (zenith), body axes.
        dynamic_pressure_Pa: ``q = ρ V_rel²/2``.
        face_signs: the signs used for ``|ê_i|`` in projected areas: ``sign(ê)``, or the
            signs frozen by the integrator over a step (see :mod:`aerostab.simulate`).
        field_B: geomagnetic induction in body axes [T], ``C_BN B_N(t, r_N)`` (zeros without a field).
        field_rate_B: its rate as the body sees it [T/s], ``C_BN dB_N/dt − ω_B × B_B`` (module
            docstring; zeros without a field).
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
    field_B: jnp.ndarray = eqx.field(default_factory=_zero_vector)
    field_rate_B: jnp.ndarray = eqx.field(default_factory=_zero_vector)


def magnetic_field_and_rate_components_N(magnetic_field: AbstractMagneticField, t_s, position_N, velocity_N):
    """``(B_N, dB_N/dt)`` as component tuples [T], [T/s] along a trajectory through ``position_N``
    (tuple, [m]) with velocity ``velocity_N`` (tuple, [m/s]) at time ``t_s`` [s].

    ``dB_N/dt = ∂B_N/∂t + (∇B_N) v_N``: one forward-mode JVP with tangent ``(1, v_N)``.
    """
    t = jnp.asarray(t_s, dtype=float)
    return jax.jvp(magnetic_field.components_N, (t, tuple(position_N)), (jnp.ones_like(t), tuple(velocity_N)))


class FieldTaylorExpansion(AbstractMagneticField):
    r"""A field given by its quadratic Taylor expansion in time along a trajectory, uniform in space.

    ``B_N(t) = b0 + b1 τ + ½ b2 τ²``, ``τ = t − t0`` [T], whatever the position: the expansion of
    ``B_N(t, r_N(t))`` along the orbit about ``t0`` (:func:`field_taylor_expansion`). The
    integrator of :func:`aerostab.detumbling.simulate_detumbling` uses it to evaluate an expensive
    model (IGRF) once per control cycle instead of at every Runge–Kutta stage: ``B_N`` changes
    on the orbital time scale (about ``2ω_orb`` for a dipole), so over a cycle of length ``T`` the
    truncation error is about ``(2ω_orb T)³/6`` of |B| — 2e-9 for T = 1 s, 1e-6 (30 pT) for the
    8.35 s of the paper's wrong cyclogram — while the fast part, the body's rotation, stays exact
    (``B_B = C_BN B_N`` at every stage). Its rate ``dB_N/dt = b1 + b2 τ`` (the position tangent of
    :func:`magnetic_field_and_rate_components_N` does not enter).

    Attributes:
        t0_s: expansion time [s]. b0_N, b1_N, b2_N: (3,) coefficients [T], [T/s], [T/s²].
        gmst_at_epoch_rad, earth_rotation_rate_rad_s, epoch_year: those of the expanded model.
    """

    t0_s: jnp.ndarray
    b0_N: jnp.ndarray
    b1_N: jnp.ndarray
    b2_N: jnp.ndarray
    gmst_at_epoch_rad: jnp.ndarray
    earth_rotation_rate_rad_s: jnp.ndarray
    epoch_year: jnp.ndarray

    def components_N_of_time(self, t_s):
        """``B_N(t)`` [T] as a component tuple."""
        tau = t_s - self.t0_s
        return tuple(self.b0_N[i] + tau * (self.b1_N[i] + 0.5 * tau * self.b2_N[i]) for i in range(3))

    def field_components_E(self, t_s, r_E):
        # B_E = R3(θ) B_N, so that the base class's B_N = R3(θ)ᵀ B_E returns the expansion
        b_x, b_y, b_z = self.components_N_of_time(t_s)
        sin_t, cos_t = sin_cos(self.earth_rotation_angle_rad(t_s))
        zero = 0.0 * r_E[0]
        return (cos_t * b_x + sin_t * b_y + zero, cos_t * b_y - sin_t * b_x + zero, b_z + zero)


def field_taylor_expansion(environment: Environment, t_s, altitude_m, argument_of_latitude_rad):
    """:class:`FieldTaylorExpansion` of ``environment.magnetic_field`` along the circular orbit about
    ``t_s``, from the position at ``(altitude_m, argument_of_latitude_rad)`` with ``du/dt = ω_orb``
    (two nested forward-mode JVPs; the slow altitude change of a decaying orbit is left out)."""
    orbit, field = environment.orbit, environment.magnetic_field
    t0 = jnp.asarray(t_s, dtype=float)
    u0 = jnp.asarray(argument_of_latitude_rad, dtype=float)
    rate = orbit.orbital_rate(altitude_m)

    def along(tau):
        r_hat, radius, _, _ = orbit.position_velocity_components_N(altitude_m, u0 + rate * tau)
        return components.stack(field.components_N(t0 + tau, components.scale(radius, r_hat)))

    def with_rate(tau):
        return jax.jvp(along, (tau,), (jnp.ones_like(tau),))

    zero = jnp.zeros_like(t0 + u0)
    (b0, b1), (_, b2) = jax.jvp(with_rate, (zero,), (jnp.ones_like(zero),))
    return FieldTaylorExpansion(
        t0, b0, b1, b2, field.gmst_at_epoch_rad, field.earth_rotation_rate_rad_s, field.epoch_year
    )


def sample_environment(
    environment: Environment,
    dcm_BN,
    altitude_m,
    argument_of_latitude_rad,
    face_signs=None,
    *,
    t_s=None,
    omega_B=None,
) -> EnvironmentSample:
    """Evaluate the environment once for a right-hand-side call (``dcm_BN`` a (3, 3) array).

    ``t_s`` [s] (simulation time) and ``omega_B`` (3,) [rad/s] (body rates) are needed when the
    environment has a magnetic field; they are ignored otherwise.
    """
    omega = None if omega_B is None else components.split(jnp.asarray(omega_B, dtype=float))
    return sample_environment_components(
        environment,
        components.matrix_rows(dcm_BN),
        altitude_m,
        argument_of_latitude_rad,
        face_signs,
        t_s=t_s,
        omega_B=omega,
    )


def sample_environment_components(
    environment: Environment,
    dcm_BN_rows,
    altitude_m,
    argument_of_latitude_rad,
    face_signs=None,
    *,
    t_s=None,
    omega_B=None,
) -> EnvironmentSample:
    """:func:`sample_environment` with the rotation given by rows (the form the RHS computes it in)
    and ``omega_B`` as a component tuple.

    Raises:
        ValueError: the environment has a magnetic field and ``t_s`` or ``omega_B`` is missing
            (the field turns with the Earth, and its body-frame rate needs the body rates).
    """
    orbit = environment.orbit
    r_hat, radius, v_hat, speed = orbit.position_velocity_components_N(altitude_m, argument_of_latitude_rad)
    flow_N, speed_rel, r_hat_N = orbit.flow_direction_from_components_N(r_hat, radius, v_hat, speed)
    density = environment.atmosphere.density(altitude_m)
    flow_B = components.matvec(dcm_BN_rows, flow_N)
    flow_direction_B = components.stack(flow_B)
    position_N = components.scale(radius, r_hat)
    velocity_N = components.scale(speed, v_hat)
    field = {}
    if environment.magnetic_field is not None:
        if t_s is None or omega_B is None:
            raise ValueError(
                "this environment has a magnetic field: sampling it needs the time t_s (the field turns with "
                "the Earth) and the body rates omega_B (its rate in body axes)"
            )
        field_N, field_rate_N = magnetic_field_and_rate_components_N(
            environment.magnetic_field, t_s, position_N, velocity_N
        )
        field_B = components.matvec(dcm_BN_rows, field_N)
        field_rate_B = components.sub(components.matvec(dcm_BN_rows, field_rate_N), components.cross(omega_B, field_B))
        field = dict(field_B=components.stack(field_B), field_rate_B=components.stack(field_rate_B))
    return EnvironmentSample(
        dcm_BN=jnp.stack([components.stack(row) for row in dcm_BN_rows]),
        flow_direction_B=flow_direction_B,
        radius_unit_B=components.stack(components.matvec(dcm_BN_rows, r_hat_N)),
        dynamic_pressure_Pa=0.5 * density * speed_rel**2,
        density_kg_m3=density,
        speed_rel_m_s=speed_rel,
        orbital_rate_rad_s=orbit.orbital_rate(altitude_m),
        position_N=components.stack(position_N),
        velocity_N=components.stack(velocity_N),
        face_signs=components.stack(tuple(jnp.sign(e) for e in flow_B)) if face_signs is None else face_signs,
        **field,
    )
