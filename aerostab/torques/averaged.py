"""Aerodynamic torque with the moment characteristic averaged over the spin angle, paper eq. (2)
(``docs/models.md#torques``).

``M_α(α) = m0 (|cos α| + k_s (4/π) sin α) sin α`` [1/s²], ``m0 = −Δx c0 S q / J_n``, ``k_s = l/b``:
moment (1) with ``|sin φ| + |cos φ|`` replaced by its mean 4/π. The torque does not depend on φ
(axisymmetric): it is the control case of the box torque with the spin-angle-dependent part of the
moment, the part that excites the resonances (17), removed.

As :class:`~aerostab.torques.sinusoidal.SinusoidalAerodynamicTorque`, with ``cos α = ê_x``: the torque
[N·m], body axes, is ``J_n m0 (|cos α| + k_s (4/π) sin α) (ê × e_x)`` (``|ê × e_x| = sin α``), no
division by sin α; restoring for Δx > 0, with no component along body x. The angular acceleration
about the normal of the α plane equals (2) exactly for ``J_y = J_z = J_n``.

The kink of ``|cos α| = |ê_x|`` at α = 90° is where the x-face turns edge-on to the flow, one of
the face crossings the integrator lands on: the torque takes ``|ê_x|`` as ``face_signs[0]·ê_x``,
like the box's projected area, and :attr:`aerostab.dynamics.AttitudeModel.has_face_kinks` counts
it (without it, and without decay, the steps would cross that kink). ``sin α = |(ê_y, ê_z)|`` has
a gradient that is kept finite at α = 0 and π.
"""

import jax.numpy as jnp

from aerostab.analytic.moment import moment_coefficient_m0
from aerostab.torques.base import AbstractTorque


class AveragedAerodynamicTorque(AbstractTorque):
    """Aerodynamic torque with the φ-averaged characteristic (2) [N·m], body axes (parameter-free)."""

    def __call__(self, t, state, env, spacecraft):
        e = env.flow_direction_B
        transverse_inertia = spacecraft.transverse_inertia_kg_m2
        m0 = moment_coefficient_m0(
            spacecraft.cp_offset_m,
            spacecraft.drag_coefficient,
            spacecraft.reference_area_m2,
            transverse_inertia,
            env.dynamic_pressure_Pa,
        )
        abs_cos_alpha = env.face_signs[0] * e[0]
        sin_squared = e[1] ** 2 + e[2] ** 2
        positive = sin_squared > 0.0
        sin_alpha = jnp.where(positive, jnp.sqrt(jnp.where(positive, sin_squared, 1.0)), 0.0)
        shape = abs_cos_alpha + spacecraft.side_ratio * (4.0 / jnp.pi) * sin_alpha
        e_cross_x = jnp.stack([jnp.zeros_like(e[0]), e[2], -e[1]])  # ê × e_x
        return transverse_inertia * m0 * shape * e_cross_x
