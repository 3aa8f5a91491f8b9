"""The spacecraft: a rectangular box with mass, inertia tensor and centre-of-pressure offset.

docs/models.md#spacecraft-and-frames. The long axis is body x; the sides are ``size_m = (l, b_y, b_z)`` (a 3U:
``(0.3, 0.1, 0.1)``). The centre of pressure of the free-molecular flow lies at the
geometric centre, a distance ``Δx = cp_offset_m`` behind the centre of mass along −x
(``Δx > 0`` means statically stable, nose = +x).

The continuous parameters (``size_m``, ``mass_kg``, ``inertia_kg_m2``, ``cp_offset_m``,
``drag_coefficient``) are array leaves, so ``jax.grad`` can differentiate a simulation
with respect to them (e.g. Δx and J_n).
"""

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from aerostab.constants import DEFAULT_DRAG_COEFFICIENT
from aerostab.spacecraft_values import (  # noqa: F401 - re-exported: the public names of the spacecraft
    PRESET_NOTES,
    PRESETS,
    SpacecraftError,
    check_spacecraft_values,
)


class Spacecraft(eqx.Module):
    """Box-shaped spacecraft (docs/models.md#spacecraft-and-frames).

    Attributes:
        size_m: box sides (l along x, b_y, b_z) [m].
        mass_kg: mass [kg].
        inertia_kg_m2: full 3×3 inertia tensor about the CM in body axes [kg·m²].
        cp_offset_m: static stability margin Δx, CM → CP distance, CP behind the CM [m].
        drag_coefficient: free-molecular drag coefficient c0 (2.2 for inelastic impact).
    """

    size_m: jnp.ndarray
    mass_kg: jnp.ndarray
    inertia_kg_m2: jnp.ndarray
    cp_offset_m: jnp.ndarray
    drag_coefficient: jnp.ndarray

    def __init__(self, size_m, mass_kg, inertia_kg_m2, cp_offset_m, drag_coefficient=DEFAULT_DRAG_COEFFICIENT):
        self.size_m = jnp.asarray(size_m, dtype=float)
        self.mass_kg = jnp.asarray(mass_kg, dtype=float)
        inertia = jnp.asarray(inertia_kg_m2, dtype=float)
        self.inertia_kg_m2 = jnp.diag(inertia) if inertia.shape == (3,) else inertia
        self.cp_offset_m = jnp.asarray(cp_offset_m, dtype=float)
        self.drag_coefficient = jnp.asarray(drag_coefficient, dtype=float)

    @property
    def face_areas_m2(self):
        """Areas of the faces normal to body x, y, z [m²] (one face of each pair)."""
        lx, ly, lz = self.size_m[0], self.size_m[1], self.size_m[2]
        return jnp.stack([ly * lz, lx * lz, lx * ly])

    @property
    def reference_area_m2(self):
        """Characteristic (frontal) area S = b_y·b_z of the face normal to x [m²]."""
        return self.size_m[1] * self.size_m[2]

    @property
    def side_ratio(self):
        """k_s = l·b/S = l/b, area of a side face over S (uses b_y)."""
        return self.size_m[0] / self.size_m[1]

    @property
    def transverse_inertia_kg_m2(self):
        """J_n, the mean of J_y and J_z (equal for the dynamically symmetric case)."""
        return 0.5 * (self.inertia_kg_m2[1, 1] + self.inertia_kg_m2[2, 2])

    @property
    def relative_margin(self):
        """Relative static stability margin Δx̄ = Δx / l."""
        return self.cp_offset_m / self.size_m[0]

    @property
    def design_parameter_m_per_kg(self):
        """d = Δx·l·b / J_n [m/kg] (docs/models.md#design-synthesis)."""
        return self.cp_offset_m * self.size_m[0] * self.size_m[1] / self.transverse_inertia_kg_m2

    def with_values(self, **changes) -> "Spacecraft":
        """A copy with some fields replaced (values are converted like in ``__init__``)."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields.update(changes)
        return Spacecraft(**fields)


def validate_spacecraft(spacecraft: Spacecraft) -> Spacecraft:
    """Check physical sense on concrete values (:func:`aerostab.spacecraft_values.check_spacecraft_values`);
    raise :class:`SpacecraftError` naming the field, or return the spacecraft."""
    check_spacecraft_values(
        np.asarray(spacecraft.size_m),
        np.asarray(spacecraft.mass_kg),
        np.asarray(spacecraft.inertia_kg_m2),
        np.asarray(spacecraft.cp_offset_m),
        np.asarray(spacecraft.drag_coefficient),
    )
    return spacecraft


def spacecraft_from_preset(name: str, **overrides) -> Spacecraft:
    """Build a preset spacecraft, any field overridden; validated."""
    if name not in PRESETS:
        raise SpacecraftError("preset", f"unknown preset {name!r}; allowed: {', '.join(sorted(PRESETS))}")
    values = dict(PRESETS[name])
    values.update({k: v for k, v in overrides.items() if v is not None})
    return validate_spacecraft(Spacecraft(**values))
