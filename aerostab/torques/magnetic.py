r"""Magnetic torques on body dipoles (``docs/models.md#torques``): ``M = m × B`` [N·m], body axes.

A magnetic dipole ``m`` [A·m²] in the geomagnetic induction ``B`` [T] feels the torque
``M = m × B`` [A·m²·T = N·m] (the field is uniform over the spacecraft, so there is no net
force worth keeping). The dipole sources — a commanded coil dipole, the
hysteresis rods (:mod:`aerostab.torques.hysteresis`) and a residual dipole — all reduce to this.

The building blocks here take the body-frame field ``B_B`` and its body-frame rate ``dB_B/dt``
as explicit arguments (a hysteresis rod needs the rate to pick its branch): an
:class:`AbstractMagneticDipole` gives ``dipole_B(field_B, field_rate_B)`` [A·m²] and
``torque_B(field_B, field_rate_B)`` [N·m]. The body-frame rate of an inertially given field is
``dB_B/dt = C_BN dB_N/dt − ω_B × B_B`` (the transport term of the rotating frame); computing it
is left to whoever samples the environment.

Vectors are arrays whose first axis is the vector index, ``(3,)`` or ``(3, …)``, as in
:mod:`aerostab.components`.

As torques of the equations of motion (:class:`aerostab.torques.base.AbstractTorque`), the
dipoles read the field from the environment sample (``env.field_B``, ``env.field_rate_B``,
:mod:`aerostab.environment.orbit`): :class:`ResidualDipoleTorque`, :class:`CoilTorque` (the
magnetorquers' dipole, held constant by the B-dot loop of
:func:`aerostab.detumbling.simulate_detumbling`) and
:class:`aerostab.torques.hysteresis.HysteresisTorque`. They are :class:`AbstractMagneticTorque` instances,
which an :class:`aerostab.dynamics.AttitudeModel` accepts only with a magnetic field.
"""

import abc

import equinox as eqx
import jax.numpy as jnp

from aerostab import components
from aerostab.torques.base import AbstractTorque


def dipole_torque(dipole_B, field_B):
    """Torque ``m × B`` [N·m] of a dipole ``m`` [A·m²] in the induction ``B`` [T], body axes."""
    return components.stack(components.cross(components.split(dipole_B), components.split(field_B)))


class AbstractMagneticDipole(eqx.Module):
    """A body-fixed magnetic dipole source: ``dipole_B(field_B, field_rate_B)`` → ``m`` [A·m²], body axes.

    ``field_B`` is the geomagnetic induction [T] and ``field_rate_B`` its rate of change seen in
    the body frame [T/s], both (3,) in body axes. Sources that do not depend on them ignore them.
    """

    @abc.abstractmethod
    def dipole_B(self, field_B, field_rate_B):
        """Dipole moment [A·m²], body axes (3,)."""

    def torque_B(self, field_B, field_rate_B):
        """Torque ``m × B`` [N·m], body axes (3,)."""
        return dipole_torque(self.dipole_B(field_B, field_rate_B), field_B)


class ResidualDipole(AbstractMagneticDipole):
    """A constant body dipole [A·m²]: the spacecraft's residual magnetic moment.

    Typical CubeSat residual dipoles are 1e-3…1e-2 A·m² per axis (harness loops, magnetic
    parts); a permanent magnet of a passive magnetic system is the same model, larger.

    Attributes:
        dipole_A_m2: (3,) dipole moment in body axes [A·m²]; an array leaf (differentiable).
    """

    dipole_A_m2: jnp.ndarray

    def __init__(self, dipole_A_m2):
        self.dipole_A_m2 = jnp.asarray(dipole_A_m2, dtype=float)

    def __check_init__(self):
        if self.dipole_A_m2.shape != (3,):
            raise ValueError(f"ResidualDipole.dipole_A_m2 must have shape (3,), got {self.dipole_A_m2.shape}")

    def dipole_B(self, field_B=None, field_rate_B=None):
        del field_B, field_rate_B
        return self.dipole_A_m2


class AbstractMagneticTorque(AbstractTorque):
    """A torque ``m × B`` of a body dipole in the geomagnetic field of the environment sample."""


class ResidualDipoleTorque(AbstractMagneticTorque):
    """Torque ``m × B`` [N·m] of a constant residual dipole ``m``, body axes.

    Attributes:
        dipole_A_m2: (3,) dipole in body axes [A·m²] (array leaf; see :class:`ResidualDipole`).
    """

    dipole_A_m2: jnp.ndarray

    def __init__(self, dipole_A_m2):
        self.dipole_A_m2 = jnp.asarray(dipole_A_m2, dtype=float)

    def __check_init__(self):
        if self.dipole_A_m2.shape != (3,):
            raise ValueError(f"ResidualDipoleTorque.dipole_A_m2 must have shape (3,), got {self.dipole_A_m2.shape}")

    def __call__(self, t, state, env, spacecraft):
        return dipole_torque(self.dipole_A_m2, env.field_B)


class CoilTorque(AbstractMagneticTorque):
    """Torque ``m_c × B`` [N·m] of the magnetorquer coils carrying the dipole ``m_c``.

    The B-dot loop (:func:`aerostab.detumbling.simulate_detumbling`) builds one per control interval
    with the dipole it holds; zero between control intervals.

    Attributes:
        dipole_A_m2: (3,) commanded dipole in body axes [A·m²] (array leaf, traced in the loop).
    """

    dipole_A_m2: jnp.ndarray

    def __init__(self, dipole_A_m2):
        self.dipole_A_m2 = jnp.asarray(dipole_A_m2, dtype=float)

    def __call__(self, t, state, env, spacecraft):
        return dipole_torque(self.dipole_A_m2, env.field_B)
