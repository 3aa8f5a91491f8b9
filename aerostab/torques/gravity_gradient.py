"""Gravity-gradient torque (``docs/models.md#torques``): ``M_g = 3 ω_orb² (r̂ × J r̂)``, r̂ the unit radius in body axes.

In the orbit plane it gives ``α̈ = c sin 2α``, ``c = 3(J_n − J_x) ω_orb²/(2 J_n)``.
"""

from aerostab import components
from aerostab.torques.base import AbstractTorque


class GravityGradientTorque(AbstractTorque):
    """Gravity-gradient torque [N·m], body axes."""

    def __call__(self, t, state, env, spacecraft):
        r_hat = components.split(env.radius_unit_B)
        inertia_r = components.matvec(components.matrix_rows(spacecraft.inertia_kg_m2), r_hat)
        return components.stack(components.scale(3.0 * env.orbital_rate_rad_s**2, components.cross(r_hat, inertia_r)))
