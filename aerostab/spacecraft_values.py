"""Spacecraft values as plain numbers, importable without JAX: the paper's presets and the physical-sense checks.

A study's spacecraft section is resolved (preset + overrides) and checked with
:func:`check_spacecraft_values` once, when the study is loaded
(:func:`aerostab.study.cross_checks.resolve_spacecraft`), so ``aerostab validate`` needs no JAX;
:class:`aerostab.spacecraft.Spacecraft` is the JAX model built from those values. Outside studies,
:func:`aerostab.spacecraft.validate_spacecraft` applies the same checks to a built spacecraft.
"""

import numpy as np

from aerostab.constants import DEFAULT_DRAG_COEFFICIENT

#: Smallest principal moment of inertia accepted [kg·m²] (a gram at a millimetre): below it the
#: aerodynamic accelerations are beyond any step size.
MIN_PRINCIPAL_INERTIA_KG_M2 = 1e-9
#: Largest moment of inertia of any kind accepted [kg·m²] (a space station's is some 1e8).
MAX_INERTIA_KG_M2 = 1e9

#: The values that describe a spacecraft, in the order of :class:`aerostab.spacecraft.Spacecraft`.
SPACECRAFT_KEYS = ("size_m", "mass_kg", "inertia_kg_m2", "cp_offset_m", "drag_coefficient")


class SpacecraftError(ValueError):
    """A spacecraft description that makes no physical sense (field name in the message)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.reason = message


def check_spacecraft_values(
    size_m, mass_kg, inertia_kg_m2, cp_offset_m, drag_coefficient=DEFAULT_DRAG_COEFFICIENT
) -> None:
    """Check physical sense; raise :class:`SpacecraftError` naming the field.

    Checks: positive sides, mass and drag coefficient; a symmetric, positive-definite
    inertia tensor whose principal moments satisfy the triangle inequalities
    (J1 + J2 ≥ J3 for every permutation), are at least :data:`MIN_PRINCIPAL_INERTIA_KG_M2` and
    at most m·D² (all the mass inside the box of diagonal D); a CP offset inside the box.
    """
    size = np.asarray(size_m, dtype=float)
    if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise SpacecraftError("size_m", f"must be three positive lengths in metres, got {size.tolist()}")
    mass = float(mass_kg)
    if not np.isfinite(mass) or mass <= 0:
        raise SpacecraftError("mass_kg", f"must be positive, got {mass}")
    inertia = np.asarray(inertia_kg_m2, dtype=float)
    if inertia.shape == (3,):
        inertia = np.diag(inertia)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise SpacecraftError("inertia_kg_m2", "must be [Jx, Jy, Jz] or a 3x3 matrix of finite numbers")
    if not np.allclose(inertia, inertia.T, rtol=1e-12, atol=1e-15):
        raise SpacecraftError("inertia_kg_m2", "the inertia tensor must be symmetric")
    principal = np.linalg.eigvalsh(inertia)
    if np.any(principal <= 0):
        raise SpacecraftError("inertia_kg_m2", f"principal moments must be positive, got {principal.tolist()} kg·m²")
    if np.any(principal < MIN_PRINCIPAL_INERTIA_KG_M2):
        raise SpacecraftError(
            "inertia_kg_m2",
            f"principal moments must be at least {MIN_PRINCIPAL_INERTIA_KG_M2:g} kg·m², got {principal.tolist()} kg·m²",
        )
    # every mass element lies in the box, at most its diagonal D from the centre of mass: J <= m·D²
    largest = mass * float(np.sum(size**2))
    if np.any(principal > largest * (1 + 1e-12)):
        raise SpacecraftError(
            "inertia_kg_m2",
            f"principal moments {principal.tolist()} kg·m² exceed m·D² = {largest:.4g} kg·m², the most that mass_kg "
            f"= {mass:g} kg can have inside the box (D its diagonal): no body of this mass and size has this inertia",
        )
    j1, j2, j3 = np.sort(principal)
    if j1 + j2 < j3 * (1 - 1e-12):
        raise SpacecraftError(
            "inertia_kg_m2",
            f"violates the triangle inequality J1 + J2 >= J3 (principal moments {principal.tolist()} kg·m²):"
            " no rigid body has this inertia",
        )
    cd = float(drag_coefficient)
    if not np.isfinite(cd) or cd <= 0:
        raise SpacecraftError("drag_coefficient", f"must be positive, got {cd}")
    dx = float(cp_offset_m)
    half_length = 0.5 * size[0]
    if not np.isfinite(dx) or abs(dx) > half_length:
        raise SpacecraftError(
            "cp_offset_m", f"must be between {-half_length} and {half_length} m (inside the box), got {dx}"
        )


#: Presets of the paper: SamSat-QB50 and SamSat-218D. SamSat-218D's mass is not in the paper: we assume
#: 2.0 kg, the same as SamSat-QB50 (same 3U size and similar inertia). It enters only the
#: orbit decay (ballistic coefficient), not the attitude motion about the CM.
PRESETS = {
    "samsat-qb50": dict(
        size_m=(0.3, 0.1, 0.1),
        mass_kg=2.0,
        inertia_kg_m2=(0.0033, 0.012, 0.012),
        cp_offset_m=0.055,
        drag_coefficient=DEFAULT_DRAG_COEFFICIENT,
    ),
    "samsat-218d": dict(
        size_m=(0.3, 0.1, 0.1),
        mass_kg=2.0,
        inertia_kg_m2=(0.005, 0.025, 0.025),
        cp_offset_m=0.05,
        drag_coefficient=DEFAULT_DRAG_COEFFICIENT,
    ),
}

PRESET_NOTES = {
    "samsat-qb50": "3U after deployment, mass 2 kg (paper); launched as a 2U and deploys an aerodynamic stabiliser",
    "samsat-218d": "3U; mass 2.0 kg assumed (not given in the paper)",
}
