"""The common torque interface: aerodynamic, gravity-gradient and magnetic torques.

One signature for every torque, ``torque(t, state, env, spacecraft) -> (3,)`` in body axes; the
environment sample ``env`` is computed once per right-hand side and shared (``docs/models.md#torques``).
"""

import abc

import equinox as eqx
import jax.numpy as jnp

from aerostab import components


class AbstractTorque(eqx.Module):
    """A torque model: ``torque(t, state, env, spacecraft)`` → torque about the CM [N·m], body axes.

    ``state`` is an :class:`aerostab.dynamics.AttitudeState`, ``env`` an
    :class:`aerostab.environment.EnvironmentSample` evaluated once per right-hand side.
    """

    @abc.abstractmethod
    def __call__(self, t, state, env, spacecraft): ...


def total_torque_components(torques, t, state, env, spacecraft):
    """Sum of a tuple of torques [N·m] as components (zero for an empty tuple: torque-free motion)."""
    total = (jnp.zeros(()),) * 3
    for torque in torques:
        total = components.add(total, components.split(torque(t, state, env, spacecraft)))
    return total


def total_torque(torques, t, state, env, spacecraft):
    """Sum of a tuple of torques [N·m], body axes (3,)."""
    return components.stack(total_torque_components(torques, t, state, env, spacecraft))
