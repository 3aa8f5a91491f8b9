"""Free-molecular aerodynamic torque of a box, paper eq. (1) (``docs/models.md#torques``).

Totally inelastic impact, no shadowing (convex box), resultant at the geometric centre:

- projected area ``A(ê) = Σ_i |ê_i|·area_i`` over the three face pairs (x-face S, side faces),
- force ``F = −c0·q·A(ê)·ê`` (drag, opposite to the velocity relative to the atmosphere),
- torque ``M = r_cp × F``, ``r_cp = −Δx·e_x``.

For a box this is exactly moment (1): ``|M|/J_n = Δx c0 S q (|cos α| + k_s sin α(|sin φ| +
|cos φ|)) sin α``, restoring for Δx > 0.

The kinks: ``|ê_i|`` is not differentiable where a face turns edge-on to the flow. The
environment sample carries ``face_signs`` (``sign(ê_i)`` normally); the integrator may freeze
them over a step that ends exactly on a crossing, so that each step sees a smooth
right-hand side (see :mod:`aerostab.simulate`).
"""

import jax.numpy as jnp

from aerostab import components
from aerostab.torques.base import AbstractTorque


def projected_area_m2(spacecraft, flow_direction_B, face_signs=None):
    """Area of the box projected on the plane normal to the flow [m²].

    ``face_signs`` (3,) replaces ``sign(ê_i)`` when given (frozen-sign stepping).
    """
    signs = jnp.sign(flow_direction_B) if face_signs is None else face_signs
    e, s, areas = (components.split(v) for v in (flow_direction_B, signs, spacecraft.face_areas_m2))
    return components.dot(tuple(s_i * e_i for s_i, e_i in zip(s, e, strict=True)), areas)


class AerodynamicTorque(AbstractTorque):
    """Torque of the free-molecular drag about the CM [N·m], body axes."""

    def __call__(self, t, state, env, spacecraft):
        area = projected_area_m2(spacecraft, env.flow_direction_B, env.face_signs)
        force_B = components.scale(
            -spacecraft.drag_coefficient * env.dynamic_pressure_Pa * area, components.split(env.flow_direction_B)
        )
        # r_cp × F with r_cp = (−Δx, 0, 0), written out (components, see aerostab.components)
        dx = spacecraft.cp_offset_m
        return components.stack((jnp.zeros_like(force_B[0]), dx * force_B[2], -dx * force_B[1]))
