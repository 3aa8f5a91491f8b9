"""Checks across the sections of a study (run on whichever sections validated, so that every problem
of a file shows at once, each as ``dotted.key: what is wrong, got VALUE``): the spacecraft resolved
from its preset, altitudes against the atmosphere table, the magnetic torques against their
sections, the steps against the horizon (:func:`semantic_issues`).
"""

import math

from aerostab.constants import DEFAULT_DRAG_COEFFICIENT
from aerostab.environment.names import EXPONENTIAL_ALTITUDE_RANGE_M, table_altitude_range_m
from aerostab.spacecraft_values import PRESETS, SPACECRAFT_KEYS, SpacecraftError, check_spacecraft_values
from aerostab.study.errors import format_value
from aerostab.study.schema import SimulationSection, SpacecraftSection
from aerostab.study.schema_fields import GridRange
from aerostab.torques.names import MAGNETIC_TORQUE_NAMES


def resolve_spacecraft_values(
    section: SpacecraftSection, path: str = "spacecraft"
) -> tuple[dict, list[tuple[str, str]]]:
    """Preset values overridden by the given keys (the one place they are merged); issues
    ``(key, message)`` for the values that neither gives.

    ``path``: where the section is in the file (``spacecraft``, or e.g. ``map.spacecraft``).
    """
    given = {key: value for key, value in section if key != "preset" and value is not None}
    values = {"drag_coefficient": DEFAULT_DRAG_COEFFICIENT, **PRESETS.get(section.preset, {}), **given}
    issues = [
        (f"{path}.{key}", f"required when no preset is given (presets: {', '.join(PRESETS)})")
        for key in SPACECRAFT_KEYS
        if key not in values
    ]
    return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}, issues


def resolve_spacecraft(
    section: SpacecraftSection, path: str = "spacecraft"
) -> tuple[SpacecraftSection | None, list[tuple[str, str]]]:
    """A spacecraft section resolved and checked once: ``(the section with every value filled in,
    [])``, or ``(None, issues)`` for missing values or values without physical sense
    (:func:`aerostab.spacecraft_values.check_spacecraft_values`). The loader applies it to the
    study's ``spacecraft``; :func:`aerostab.study.build.build_spacecraft` then only constructs.
    """
    values, issues = resolve_spacecraft_values(section, path)
    if not issues:
        try:
            check_spacecraft_values(**values)
        except SpacecraftError as error:
            reason = error.reason
            if "got" not in reason:
                reason += f", got {format_value(values[error.field])}"
            issues.append((f"{path}.{error.field}", reason))
    if issues:
        return None, issues
    return section.model_copy(update=values), []


def spacecraft_issues(section: SpacecraftSection, path: str = "spacecraft") -> list[tuple[str, str]]:
    """The issues of :func:`resolve_spacecraft` (for a spacecraft inside a kind's section)."""
    return resolve_spacecraft(section, path)[1]


def resolved_spacecraft_section(section: SpacecraftSection) -> SpacecraftSection:
    """The section with every value filled in from its preset (assumes :func:`spacecraft_issues` found none)."""
    values, _ = resolve_spacecraft_values(section)
    return section.model_copy(update=values)


def atmosphere_range_km(atmosphere) -> tuple[float, float]:
    """Altitude interval [km] on which the chosen atmosphere is defined."""
    low_m, high_m = table_altitude_range_m(atmosphere) if isinstance(atmosphere, str) else EXPONENTIAL_ALTITUDE_RANGE_M
    return low_m / 1e3, high_m / 1e3


def altitude_issues(path: str, altitudes_km, atmosphere, indexed: bool = True) -> list[tuple[str, str]]:
    """Issues for altitudes [km] outside 100-1200 km or outside the atmosphere's range.

    ``indexed``: the key holds a list, so each issue names the item (``path[3]``).
    """
    low, high = atmosphere_range_km(atmosphere)
    low, high = max(low, 100.0), min(high, 1200.0)
    which = atmosphere if isinstance(atmosphere, str) else "exponential"
    issues = []
    for index, altitude in enumerate(altitudes_km):
        if not low <= altitude <= high:
            issues.append(
                (
                    f"{path}[{index}]" if indexed else path,
                    f"must be between {format_value(low)} and {format_value(high)} "
                    f"for atmosphere {which!r} (outside its range), got {format_value(float(altitude))}",
                )
            )
    return issues


def grid_altitude_issues(path: str, spec, atmosphere, triple: bool = False) -> list[tuple[str, str]]:
    """:func:`altitude_issues` for a grid field: each listed value, or the ends of a range.

    ``spec`` is a :data:`ValuesOrRange` (``triple=False``) or a :data:`RangeTriple`.
    """
    if isinstance(spec, GridRange):
        return altitude_issues(f"{path}.min", [spec.min], atmosphere, indexed=False) + altitude_issues(
            f"{path}.max", [spec.max], atmosphere, indexed=False
        )
    if triple:
        return altitude_issues(f"{path}[0]", [spec[0]], atmosphere, indexed=False) + altitude_issues(
            f"{path}[1]", [spec[1]], atmosphere, indexed=False
        )
    return altitude_issues(path, spec, atmosphere)


def magnetic_issues(sections: dict, taken=None) -> list[tuple[str, str]]:
    """The magnetic torques against the field and the sections that configure them.

    ``taken``: the section names the study's kind has (``None``: do not check that the rods
    section exists).
    """
    issues = []
    environment = sections.get("environment")
    if environment is None:
        return issues
    magnetic = [name for name in environment.torques if name in MAGNETIC_TORQUE_NAMES]
    if magnetic and environment.magnetic_field == "none":
        issues.append(
            (
                "environment.magnetic_field",
                f"the torques {', '.join(magnetic)} need a geomagnetic field ('dipole' or 'igrf'), got 'none'",
            )
        )
    if "hysteresis_rods" in environment.torques and taken is not None and "rods" not in taken:
        issues.append(
            (
                "environment.torques",
                "'hysteresis_rods' needs a rods section, which only the kinds bdot, hysteresis and resonance take",
            )
        )
    dipole = environment.residual_dipole_A_m2
    if (dipole.x, dipole.y, dipole.z) != (0.0, 0.0, 0.0) and "residual_dipole" not in environment.torques:
        issues.append(
            (
                "environment.residual_dipole_A_m2",
                "is set but does not act: add 'residual_dipole' to environment.torques, got "
                f"{format_value(dipole.model_dump())}",
            )
        )
    return issues


def semantic_issues(sections: dict, taken=None) -> list[tuple[str, str]]:
    """Checks that involve several keys or the physics; ``sections`` maps name → validated section.

    ``taken``: the names of the sections of the study's model (for checks that depend on them).
    The spacecraft is checked where it is resolved (:func:`resolve_spacecraft`, by the loader).
    """
    issues = []
    orbit, environment = sections.get("orbit"), sections.get("environment")
    if orbit is not None and environment is not None:
        issues += altitude_issues("orbit.altitude_km", [orbit.altitude_km], environment.atmosphere, indexed=False)
    issues += magnetic_issues(sections, taken)
    initial = sections.get("initial")
    if initial is not None and initial.rates.law == "tumbling" and initial.rates.direction == "fixed":
        axis = initial.rates.axis
        if math.hypot(axis.x, axis.y, axis.z) < 1e-6:
            issues.append(
                (
                    "initial.rates.axis",
                    "must be at least 1e-6 long when direction is fixed (it is normalised), got "
                    f"{format_value(axis.model_dump())}",
                )
            )
    simulation = sections.get("simulation")
    if isinstance(simulation, SimulationSection):
        for key in ("step_s", "output_step_s"):
            value = getattr(simulation, key)
            if value > simulation.horizon_s:
                issues.append(
                    (
                        f"simulation.{key}",
                        f"must be at most horizon_s = {format_value(simulation.horizon_s)}, got {format_value(value)}",
                    )
                )
    return issues
