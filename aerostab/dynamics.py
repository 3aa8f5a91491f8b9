"""Equations of motion about the centre of mass and the planar model (8)
(``docs/models.md#equations-of-motion``).

State vector ``y`` (9,), SI units:

===========  =======================================================
``y[0:4]``   attitude quaternion ``q_BN`` (scalar first, see :mod:`aerostab.rotations`)
``y[4:7]``   body rates ``omega_B`` = ω of the body relative to inertial space [rad/s]
``y[7]``     altitude H [m] (constant unless ``orbit.decay``)
``y[8]``     argument of latitude u [rad], ``du/dt = ω_orb(H)``
===========  =======================================================

Right-hand side:

- kinematics ``dq/dt = ½ q ⊗ (0, ω_B)``;
- Euler ``J dω/dt + ω × J ω = Σ M`` (full inertia tensor);
- slow decay ``dH/dt = −σ_x ρ sqrt(μ (R_E + H))``, ``σ_x = c0 A(ê)/m`` (``docs/models.md#orbit-and-atmosphere``);
- ``du/dt = sqrt(μ/(R_E + H)³)``.

The time ``t`` enters through the environment only: a geomagnetic field turns with the Earth
(:mod:`aerostab.environment.orbit`), so the right-hand side passes ``t`` to the environment
sample; without a field nothing depends on it.
"""

import equinox as eqx
import jax
import jax.numpy as jnp

from aerostab import components
from aerostab.environment.orbit import Environment, sample_environment_components
from aerostab.rotations import quaternion_from_dcm, safe_arccos
from aerostab.spacecraft import Spacecraft
from aerostab.torques.aerodynamic import AerodynamicTorque, projected_area_m2
from aerostab.torques.averaged import AveragedAerodynamicTorque
from aerostab.torques.base import AbstractTorque, total_torque_components
from aerostab.torques.magnetic import AbstractMagneticTorque

STATE_SIZE = 9


class AttitudeState(eqx.Module):
    """Named view of the state vector (no copy of the physics, only slicing)."""

    q_BN: jnp.ndarray
    omega_B: jnp.ndarray
    altitude_m: jnp.ndarray
    argument_of_latitude_rad: jnp.ndarray

    @classmethod
    def from_vector(cls, y):
        return cls(y[0:4], y[4:7], y[7], y[8])


class AttitudeModel(eqx.Module):
    """Spacecraft + environment + the torques that act: everything the RHS needs."""

    spacecraft: Spacecraft
    environment: Environment
    torques: tuple[AbstractTorque, ...]

    def __check_init__(self):
        if self.environment.magnetic_field is None and any(
            isinstance(torque, AbstractMagneticTorque) for torque in self.torques
        ):
            names = ", ".join(type(t).__name__ for t in self.torques if isinstance(t, AbstractMagneticTorque))
            raise ValueError(
                f"magnetic torques ({names}) need a geomagnetic field: build the environment with "
                "Environment(orbit, atmosphere, magnetic_field=...)"
            )

    @property
    def has_face_kinks(self) -> bool:
        """True when the RHS contains ``|ê_i|`` (aerodynamic torque or attitude-dependent decay).

        The averaged torque (2) has only ``|ê_x|`` (its kink at α = 90°, the x-face's crossing);
        landing on the y- and z-crossings too costs a few short steps and no accuracy.
        """
        kinked = (AerodynamicTorque, AveragedAerodynamicTorque)
        return self.environment.orbit.decay or any(isinstance(t, kinked) for t in self.torques)


def _environment_altitude_m(model: AttitudeModel, altitude_m):
    """Altitude the environment is evaluated at: the state's with decay, else the orbit's (H ≡ H0).

    Without decay ``y[7]`` is carried unchanged; using the orbit's altitude makes density, speed
    and orbital rate constants of the integration instead of per-realisation work at every stage.
    """
    orbit = model.environment.orbit
    return altitude_m if orbit.decay else orbit.altitude_m


def _dcm_BN_rows(q):
    """Rows of ``dcm_BN`` from a quaternion given by components, renormalised first.

    RK stages see |q| != 1; an unnormalised q would give a DCM that is no rotation, and torques
    that depend on |q| (spurious sign changes of ê_i inside steps).
    """
    return components.transpose(components.dcm_NB_rows(components.normalise(q)))


def environment_at_components(model: AttitudeModel, y, face_signs=None, t=None):
    """``(state, env)`` for a state given as a tuple of its 9 components (see :mod:`aerostab.components`).

    ``t`` [s] is the simulation time; it is required when the environment has a magnetic field.
    """
    q, omega, altitude, u = y[0:4], y[4:7], y[7], y[8]
    env = sample_environment_components(
        model.environment,
        _dcm_BN_rows(q),
        _environment_altitude_m(model, altitude),
        u,
        face_signs,
        t_s=t,
        omega_B=tuple(omega),
    )
    return AttitudeState(components.stack(q), components.stack(omega), altitude, u), env


def environment_at(model: AttitudeModel, y, face_signs=None, t=None):
    """``(AttitudeState, EnvironmentSample)`` at the state vector ``y`` (9,) and time ``t`` [s]
    (``t`` needed only with a magnetic field)."""
    return environment_at_components(model, components.split(y), face_signs, t)


def rhs_components(model: AttitudeModel, t, y, face_signs=None):
    """:func:`rhs` on a state given as a tuple of 9 components; returns the 9 derivatives (tuple).

    This is the form the integrator calls (one fused loop under ``vmap``, see
    :mod:`aerostab.components`).
    """
    state, env = environment_at_components(model, y, face_signs, t)
    sc = model.spacecraft
    omega = y[4:7]
    inertia = components.matrix_rows(sc.inertia_kg_m2)
    torque_B = total_torque_components(model.torques, t, state, env, sc)
    gyroscopic = components.cross(omega, components.matvec(inertia, omega))
    omega_dot = components.matvec(components.inverse_rows(inertia), components.sub(torque_B, gyroscopic))
    q_dot = components.quaternion_derivative(y[0:4], omega)
    orbit = model.environment.orbit
    altitude = _environment_altitude_m(model, y[7])
    if orbit.decay:
        area = projected_area_m2(sc, env.flow_direction_B, env.face_signs)
        ballistic = sc.drag_coefficient * area / sc.mass_kg
        altitude_dot = -ballistic * env.density_kg_m3 * jnp.sqrt(orbit.mu_m3_s2 * (orbit.earth_radius_m + altitude))
    else:
        altitude_dot = jnp.zeros_like(y[7])
    u_dot = orbit.orbital_rate(altitude) + jnp.zeros_like(y[8])
    return (*q_dot, *omega_dot, altitude_dot, u_dot)


def rhs(model: AttitudeModel, t, y, face_signs=None):
    """dy/dt (9,) of the spatial motion about the CM.

    ``face_signs`` (3,) freezes ``sign(ê_i)`` in the projected area (used by the integrator
    on steps that end on a face crossing); ``None`` uses the actual signs.
    """
    return components.stack(rhs_components(model, t, components.split(y), face_signs))


def flow_direction_B(model: AttitudeModel, y):
    """ê: unit velocity relative to the atmosphere in body axes (``docs/models.md#spacecraft-and-frames``)."""
    return components.stack(flow_direction_and_rate_components_B(model, components.split(y))[0])


def flow_direction_and_rate_components_B(model: AttitudeModel, y):
    """:func:`flow_direction_and_rate_B` for a state given by components; returns two component tuples."""
    orbit = model.environment.orbit
    altitude = _environment_altitude_m(model, y[7])
    u = y[8]
    dcm_BN_rows = _dcm_BN_rows(y[0:4])
    flow_N, dflow_du = jax.jvp(
        lambda angle: orbit.flow_direction_components_N(altitude, angle)[0], (u,), (jnp.ones_like(u),)
    )
    e = components.matvec(dcm_BN_rows, flow_N)
    turning = components.matvec(dcm_BN_rows, components.scale(orbit.orbital_rate(altitude), dflow_du))
    return e, components.sub(turning, components.cross(y[4:7], e))


def flow_direction_and_rate_B(model: AttitudeModel, y):
    """ê and dê/dt along the motion; dê/dt depends only on the kinematics (q, ω, u), not on torques.

    ``dê_B/dt = −ω_B × ê_B + dcm_BN · dv̂_N/dt`` (body rotation plus the turning of the flow
    direction along the orbit, ``du/dt = ω_orb``). The small altitude rate of a decaying orbit
    is left out (this is used to predict face crossings and to interpolate cos α, where it
    changes nothing measurable).
    """
    e, e_dot = flow_direction_and_rate_components_B(model, components.split(y))
    return components.stack(e), components.stack(e_dot)


def angle_of_attack_and_spin(model: AttitudeModel, y):
    """Spatial angle of attack α ∈ [0, π] and spin angle φ ∈ (−π, π] [rad] (``docs/models.md#spacecraft-and-frames``).

    ``ê = (cos α, sin α sin φ, sin α cos φ)``: φ is the azimuth of ê's projection on the body
    y–z plane measured from z toward y.
    """
    e = flow_direction_B(model, y)
    return safe_arccos(e[0]), jnp.arctan2(e[1], e[2])


def orbital_frame_rate_B(model: AttitudeModel, y):
    """Angular velocity of the orbital frame relative to inertial space, body axes [rad/s]."""
    orbit = model.environment.orbit
    dcm_BN = jnp.stack([components.stack(row) for row in _dcm_BN_rows(components.split(y[0:4]))])
    return dcm_BN @ orbit.orbital_frame_rate_N(y[7], y[8])


@eqx.filter_jit  # eager evaluation would dispatch dozens of small ops (seconds on first call)
def initial_state(
    model: AttitudeModel,
    alpha0_rad=0.0,
    rates_B=(0.0, 0.0, 0.0),
    *,
    rates_frame: str = "orbital",
    plane_angle_rad=0.0,
    argument_of_latitude_rad=0.0,
):
    """Initial state vector (``docs/models.md#spacecraft-and-frames``).

    Attitude: body x along the flow, body z along the normal of the (flow, zenith) plane —
    the orbit normal when the atmosphere does not co-rotate, about 0.05 rad off it when it does
    — so body y is nadir;
    then turned by ``plane_angle_rad`` about body x and by ``alpha0_rad`` about the new
    body z; with ``plane_angle_rad = 0`` α0 lies in the (flow, zenith) plane.

    ``rates_B`` [rad/s] are body rates relative to the orbital frame (``rates_frame =
    "orbital"``, the default) or relative to inertial space (``"inertial"``).
    """
    orbit = model.environment.orbit
    altitude = orbit.altitude_m
    u0 = jnp.asarray(argument_of_latitude_rad, dtype=float)
    dcm_NO = orbit.dcm_NO(altitude, u0)
    flow_N, normal_N = dcm_NO[:, 0], -dcm_NO[:, 2]
    dcm_N_base = jnp.stack([flow_N, jnp.cross(normal_N, flow_N), normal_N], axis=1)
    cp, sp = jnp.cos(plane_angle_rad), jnp.sin(plane_angle_rad)
    ca, sa = jnp.cos(alpha0_rad), jnp.sin(alpha0_rad)
    roll = jnp.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    tilt = jnp.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    dcm_NB = dcm_N_base @ roll @ tilt
    q_BN = quaternion_from_dcm(dcm_NB)
    omega_B = jnp.asarray(rates_B, dtype=float)
    if rates_frame == "orbital":
        omega_B = omega_B + dcm_NB.T @ orbit.orbital_frame_rate_N(altitude, u0)
    elif rates_frame != "inertial":
        raise ValueError(f"rates_frame must be 'orbital' or 'inertial', got {rates_frame!r}")
    return jnp.concatenate([q_BN, omega_B, jnp.stack([altitude, u0])])


def planar_rhs(state, a, c):
    """Planar model (8): ``α̈ = a sin α + c sin 2α`` for ``state = (α, α̇)`` [rad, rad/s].

    ``a < 0`` (aerodynamic, restoring) and ``c > 0`` (gravity gradient) in [1/s²].
    """
    alpha, alpha_dot = state[0], state[1]
    return jnp.stack([alpha_dot, a * jnp.sin(alpha) + c * jnp.sin(2.0 * alpha)])
