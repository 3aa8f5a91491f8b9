"""The design variables: which dotted study keys a design may vary, with their units (no JAX).

A variable is a value of the model that the optimiser moves, named by the dotted key a user
would write in a study. The key's suffix carries its unit; :data:`VARIABLES` gives each key's
symbol and label (for tables and figures) and the factor to SI. The study schema checks names
against this table, so ``aerostab validate`` needs no JAX; :mod:`aerostab.design.problem` puts
the values into the model.

Keys:

- ``spacecraft.cp_offset_m``: Δx, the static margin (where the ballast puts the CM);
- ``spacecraft.transverse_inertia_kg_m2``: J_n, with J_y = J_z = J_n (a dynamically symmetric
  box); ``spacecraft.inertia_y_kg_m2``, ``spacecraft.inertia_z_kg_m2`` set one of them, and
  ``spacecraft.inertia_x_kg_m2`` J_x (the roll moment);
- ``initial.rates.sigma_deg_s``: the Rayleigh scale σ of the tip-off (law rayleigh), and
  ``initial.rates.max_deg_s``: the bound of a uniform one (law uniform): the deployer's spread;
- ``orbit.altitude_km``: H, the altitude of the circular orbit (the dynamic pressure q(H)).
"""

from typing import NamedTuple


class Variable(NamedTuple):
    """One design variable: ``symbol`` and ``label`` (with unit) for output, ``to_si`` its factor to SI."""

    symbol: str
    label: str
    to_si: float
    description: str


VARIABLES = {
    "spacecraft.cp_offset_m": Variable("Δx", "static margin Δx [m]", 1.0, "CM → centre of pressure distance Δx"),
    "spacecraft.transverse_inertia_kg_m2": Variable(
        "J_n", "transverse inertia J_n [kg·m²]", 1.0, "J_y = J_z = J_n (dynamically symmetric)"
    ),
    "spacecraft.inertia_x_kg_m2": Variable("J_x", "roll inertia J_x [kg·m²]", 1.0, "J_x, the moment about body x"),
    "spacecraft.inertia_y_kg_m2": Variable("J_y", "inertia J_y [kg·m²]", 1.0, "J_y alone"),
    "spacecraft.inertia_z_kg_m2": Variable("J_z", "inertia J_z [kg·m²]", 1.0, "J_z alone"),
    "initial.rates.sigma_deg_s": Variable(
        "σ", "tip-off scale σ [°/s]", 3.141592653589793 / 180.0, "Rayleigh scale σ of the tip-off rate (law rayleigh)"
    ),
    "initial.rates.max_deg_s": Variable(
        "α̇0max", "tip-off bound α̇0max [°/s]", 3.141592653589793 / 180.0, "bound of a uniform tip-off (law uniform)"
    ),
    "orbit.altitude_km": Variable("H", "altitude H [km]", 1e3, "altitude of the circular orbit"),
}

#: Variables that need a given tip-off law (``initial.rates.law``).
RATE_LAW_OF_VARIABLE = {"initial.rates.sigma_deg_s": "rayleigh", "initial.rates.max_deg_s": "uniform"}

#: The inertia variables and the diagonal entries of the inertia tensor that each one sets.
INERTIA_AXES = {
    "spacecraft.transverse_inertia_kg_m2": (1, 2),
    "spacecraft.inertia_x_kg_m2": (0,),
    "spacecraft.inertia_y_kg_m2": (1,),
    "spacecraft.inertia_z_kg_m2": (2,),
}


def variable_issues(keys) -> list[tuple[str, str]]:
    """Unknown keys and pairs that set the same value twice, as ``(dotted key, message)`` issues."""
    issues = []
    allowed = ", ".join(VARIABLES)
    for key in keys:
        if key not in VARIABLES:
            issues.append((f"design.variables.{key}", f"is not a design variable of the model; allowed: {allowed}"))
    seen = {}
    for key in keys:
        for axis in INERTIA_AXES.get(key, ()):
            if axis in seen:
                issues.append(
                    (f"design.variables.{key}", f"sets J_{'xyz'[axis]}, which {seen[axis]} sets too: keep one of them")
                )
            seen[axis] = key
    return issues
