"""Aerodynamic torque with a sinusoidal moment characteristic (paper eqs. (3), (7);
``docs/models.md#torques``).

The analytic laws (``docs/models.md#analytic-laws``) replace the box's characteristic (1) by ``M_α = m0·k·sin α``
(``k = m_nk`` for (7), ``a_nk`` for (3)); this torque lets the spatial integrator run that
model, so the laws can be checked against numerics.

``m0 = −Δx c0 S q / J_n`` [1/s²]. A positive rotation about ``n̂ = (ê × e_x)/sin α`` increases
α (it turns e_x away from ê), so the torque with angular acceleration ``M_α`` about n̂ is
``J_n M_α n̂ = J_n m0 k (ê × e_x)``: no division by sin α, smooth at α = 0 and π. For Δx > 0
it points like the box torque ``r_cp × F = Δx c0 q A (e_x × ê)`` (restoring), whose
magnitude over J_n is (1). The angular acceleration about n̂ equals ``M_α`` exactly for a
dynamically symmetric body (J_y = J_z = J_n).
"""

import jax.numpy as jnp

from aerostab.torques.base import AbstractTorque


class SinusoidalAerodynamicTorque(AbstractTorque):
    """Aerodynamic torque with characteristic ``m0·coefficient·sin α`` [N·m], body axes (paper (3)/(7)).

    Attributes:
        coefficient: dimensionless fit coefficient (``m_nk`` of (7) or ``a_nk`` of (3)); an array
            leaf, so it can be differentiated.
    """

    coefficient: jnp.ndarray

    def __init__(self, coefficient):
        self.coefficient = jnp.asarray(coefficient, dtype=float)

    def __call__(self, t, state, env, spacecraft):
        e = env.flow_direction_B
        transverse_inertia = spacecraft.transverse_inertia_kg_m2
        m0 = (
            -spacecraft.cp_offset_m
            * spacecraft.drag_coefficient
            * spacecraft.reference_area_m2
            * env.dynamic_pressure_Pa
            / transverse_inertia
        )
        e_cross_x = jnp.stack([jnp.zeros_like(e[0]), e[2], -e[1]])  # ê × e_x
        return transverse_inertia * m0 * self.coefficient * e_cross_x
