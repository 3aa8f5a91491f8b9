"""The typed study schema: every option declared once, with type, unit, default, range, description.

A study file (docs/study-reference.md) is a mapping of sections. Each section is a pydantic model that
forbids unknown keys and validates strictly (``"330"`` is not a number, ``1`` is not
``true``). Units are part of the key names (``altitude_km``, ``alpha0_deg``,
``three_sigma_deg_s``); :func:`unit_of_key` reads them back for the reference document,
which :mod:`aerostab.study.reference` generates from these declarations — nothing about an
option is written twice.

Ranges are pydantic constraints (``ge``/``gt``/``le``/``lt``); checks that involve several
sections (the altitude against the chosen atmosphere table, the spacecraft's physical sense,
what a study kind accepts) are in :func:`semantic_issues` and the kinds' own checks, so
that every problem of a file is reported at once, each as ``dotted.key: what is wrong, got VALUE``.

Study kinds add their own sections (:class:`aerostab.study.kinds.StudyKind`): the model of
a study of kind ``K`` is :class:`StudyBase` plus the sections that ``K`` declares.
"""

import datetime
import math
import re
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PlainValidator,
    Tag,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError, PydanticUndefined

from aerostab.constants import DEFAULT_DRAG_COEFFICIENT, EARTH_MU_M3_S2, EARTH_RADIUS_M
from aerostab.environment.epochs import datetime_to_decimal_year, epoch_datetime
from aerostab.environment.names import (
    ATMOSPHERE_TABLES,
    EXPONENTIAL_ALTITUDE_RANGE_M,
    MAGNETIC_FIELD_MODELS,
    table_altitude_range_m,
)
from aerostab.spacecraft_values import PRESETS, SPACECRAFT_KEYS, SpacecraftError, check_spacecraft_values
from aerostab.study.errors import format_value
from aerostab.torques.names import MAGNETIC_TORQUE_NAMES, TORQUE_NAMES

#: Custom pydantic error type whose message is already in our words (see errors.py).
CUSTOM_ERROR = "aerostab"

#: Key-name suffix → unit, longest suffix first (every key with a unit carries it in its name).
UNIT_SUFFIXES = (
    ("_m3_s2", "m³/s²"),
    ("_kg_m3", "kg/m³"),
    ("_kg_m2", "kg·m²"),
    ("_deg_s", "°/s"),
    ("_A_m2", "A·m²"),
    ("_days", "days"),
    ("_A_m", "A/m"),
    ("_deg", "°"),
    ("_km", "km"),
    ("_kg", "kg"),
    ("_m2", "m²"),
    ("_m3", "m³"),
    ("_nT", "nT"),
    ("_uT", "μT"),
    ("_m", "m"),
    ("_s", "s"),
    ("_T", "T"),
    ("_A", "A"),
)


#: Key names that end like a unit but are dimensionless symbols of the paper.
DIMENSIONLESS_KEYS = ("k_s",)


def unit_of_key(dotted_key: str) -> str:
    """The unit that a key's name carries (``"orbit.altitude_km"`` → ``"km"``), ``""`` if none.

    For a component of a vector (``three_sigma_deg_s.x``) the unit of the vector's key.
    """
    for part in reversed(dotted_key.split(".")):
        part = part.removesuffix("[]")
        if part in DIMENSIONLESS_KEYS:
            return ""
        for suffix, unit in UNIT_SUFFIXES:
            if part.endswith(suffix) or part == suffix[1:]:
                return unit
    return ""


def option(
    default: Any = PydanticUndefined,
    *,
    description: str,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    default_factory=None,
    type_text: str | None = None,
    range_text: str | None = None,
    default_text: str | None = None,
    unit_text: str | None = None,
):
    """Declare one study option: default (omit for a required key), range, description.

    ``type_text``/``range_text``/``default_text`` replace what the reference document would
    otherwise derive from the annotation, the constraints and the default; ``unit_text`` gives
    the unit of a key whose name cannot carry it (``control.bdot.gain``: A·m²·s/T).
    """
    extra = {
        key: value
        for key, value in (
            ("type_text", type_text),
            ("range_text", range_text),
            ("default_text", default_text),
            ("unit_text", unit_text),
        )
        if value is not None
    }
    kwargs = dict(description=description, ge=ge, gt=gt, le=le, lt=lt, json_schema_extra=extra or None)
    if default_factory is not None:
        return Field(default_factory=default_factory, **kwargs)
    return Field(default, **kwargs)


class Section(BaseModel):
    """A study section: unknown keys are errors, types are strict, numbers finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=True)


def _custom(message: str):
    return PydanticCustomError(CUSTOM_ERROR, message)


def _finite_number(value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _custom("must be a finite number")
    try:
        number = float(value)  # an int beyond float's range raises OverflowError
    except OverflowError:
        raise _custom("must be a finite number") from None
    if not math.isfinite(number):
        raise _custom("must be a finite number")
    return number


#: Sides of the box [m] that the schema accepts: from a PocketQube's 5 cm down to 1 cm, up to 100 m.
SIDE_RANGE_M = (0.01, 100.0)


def _vector3_positive(value):
    """Three lengths [l, b_y, b_z] in :data:`SIDE_RANGE_M` (a list or tuple)."""
    message = f"must be a list of three lengths [l, b, b] between {SIDE_RANGE_M[0]:g} and {SIDE_RANGE_M[1]:g} m"
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise _custom(message)
    try:
        numbers = [_finite_number(v) for v in value]
    except PydanticCustomError:
        raise _custom(message) from None
    if not all(SIDE_RANGE_M[0] <= v <= SIDE_RANGE_M[1] for v in numbers):
        raise _custom(message)
    return numbers


def _inertia(value):
    """``[Jx, Jy, Jz]`` (principal axes = body axes) or a full 3×3 matrix, kg·m²."""
    message = "must be [Jx, Jy, Jz] or a 3x3 matrix of numbers in kg·m²"
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise _custom(message)
    try:
        if all(isinstance(row, list | tuple) for row in value):
            if any(len(row) != 3 for row in value):
                raise _custom(message)
            return [[_finite_number(v) for v in row] for row in value]
        return [_finite_number(v) for v in value]
    except PydanticCustomError:
        raise _custom(message) from None


#: Epochs the IGRF-14 coefficients cover (the dipole is IGRF's degree 1, so the same range).
EPOCH_MIN = datetime.datetime(1900, 1, 1)
EPOCH_MAX = datetime.datetime(2030, 1, 1)
EPOCH_RANGE_MESSAGE = "must be between 1900-01-01 and 2030-01-01 (the span of the IGRF-14 coefficients)"
EPOCH_RANGE_TEXT = "1900-01-01 to 2030-01-01 (decimal years 1900 to 2030), the span of the IGRF-14 coefficients"


def _epoch(value):
    """A date (``2026-01-01``), a date and time (``2026-03-20T12:00:00``, UTC) or a decimal year (``2026.5``).

    Returned as given, in a form that YAML writes back and reads again: an ISO string (dates and
    times) or a float (decimal years). Checked against the IGRF-14 span.
    """
    message = "must be a date (2026-01-01), an ISO date and time (2026-01-01T06:00:00, UTC) or a decimal year (2026.0)"
    if isinstance(value, bool):
        raise _custom(message)
    if isinstance(value, datetime.datetime):
        text = value.isoformat()
    elif isinstance(value, datetime.date):
        text = value.isoformat()
    elif isinstance(value, str):
        text = value.strip()
        try:
            epoch_datetime(text)
        except ValueError:
            raise _custom(message) from None
    elif isinstance(value, int | float):
        year = _finite_number(value)
        if not EPOCH_MIN.year <= year <= EPOCH_MAX.year:
            raise _custom(EPOCH_RANGE_MESSAGE)
        text = year
    else:
        raise _custom(message)
    try:
        moment = epoch_datetime(text)
    except (ValueError, OverflowError):
        raise _custom(message) from None
    if not EPOCH_MIN <= moment <= EPOCH_MAX:
        raise _custom(EPOCH_RANGE_MESSAGE)
    return text


def epoch_decimal_year(epoch) -> float:
    """Decimal year of a validated ``orbit.epoch`` value."""
    return datetime_to_decimal_year(epoch_datetime(epoch))


Length3 = Annotated[list[float], PlainValidator(_vector3_positive)]
Inertia = Annotated[list[float] | list[list[float]], PlainValidator(_inertia)]
Epoch = Annotated[str | float, PlainValidator(_epoch)]

PresetName = Literal[tuple(PRESETS)]
TableName = Literal[tuple(ATMOSPHERE_TABLES)]
#: Torque names of ``environment.torques``: the parameter-free ones of :data:`aerostab.torques.TORQUES`
#: and the magnetic ones that the study layer builds from their sections (rods, residual dipole).
TorqueName = Literal[(*TORQUE_NAMES, *MAGNETIC_TORQUE_NAMES)]
MagneticFieldName = Literal[("none", *MAGNETIC_FIELD_MODELS)]
RatesFrame = Literal["orbital", "inertial"]


#: Most points a grid given as {min, max, step} may have.
MAX_GRID_POINTS = 100_000


def grid_count(low: float, high: float, step: float) -> int:
    """Points of the grid low, low + step, … ≤ high (high included when the steps land on it)."""
    return math.floor((high - low) / step * (1 + 1e-12) + 1e-9) + 1


def _grid_problem(low: float, high: float, step: float) -> str | None:
    if high < low:
        return "max must be at least min"
    if step <= 0:
        return "step must be greater than 0"
    intervals = (high - low) / step  # may overflow to inf (step 5e-324): compare before counting
    if not intervals < MAX_GRID_POINTS:
        return f"(max - min)/step must give at most {MAX_GRID_POINTS} points, got {intervals:.3g} steps"
    if grid_count(low, high, step) > MAX_GRID_POINTS:
        return f"(max - min)/step must give at most {MAX_GRID_POINTS} points"
    return None


class GridRange(Section):
    """An evenly spaced grid ``min, min + step, …`` up to ``max`` (included when a step lands on it)."""

    min: float = option(description="First value.")
    max: float = option(description="Last value (at least min).")
    step: float = option(gt=0, description="Spacing.")

    @model_validator(mode="after")
    def _ordered(self):
        problem = _grid_problem(self.min, self.max, self.step)
        if problem is not None:
            raise _custom(problem)
        return self


def _range_triple(value):
    """``[min, max, step]`` → three floats (checked: min <= max, step > 0, not too many points)."""
    message = "must be [min, max, step] (or {min, max, step}) with min <= max and step > 0"
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise _custom(message)
    try:
        low, high, step = (_finite_number(v) for v in value)
    except PydanticCustomError:
        raise _custom(message) from None
    problem = _grid_problem(low, high, step)
    if problem is not None:
        raise _custom(f"{message}: {problem}")
    return [low, high, step]


def _value_list(value):
    """A non-empty list of finite numbers."""
    message = "must be a non-empty list of numbers (or a mapping {min, max, step})"
    if not isinstance(value, list | tuple) or not value:
        raise _custom(message)
    try:
        return [_finite_number(v) for v in value]
    except PydanticCustomError:
        raise _custom(message) from None


def _grid_tag(value):
    if isinstance(value, list | tuple):
        return "list"
    if isinstance(value, dict | GridRange):
        return "mapping"
    return None


_GRID_ERROR = dict(custom_error_type=CUSTOM_ERROR)

#: ``[min, max, step]`` or ``{min, max, step}``: an evenly spaced grid.
RangeTriple = Annotated[
    Union[  # noqa: UP007
        Annotated[Annotated[list[float], PlainValidator(_range_triple)], Tag("list")],
        Annotated[GridRange, Tag("mapping")],
    ],
    Discriminator(
        _grid_tag, custom_error_message="must be [min, max, step] or a mapping {min, max, step}", **_GRID_ERROR
    ),
]

#: A list of values, or ``{min, max, step}``.
ValuesOrRange = Annotated[
    Union[  # noqa: UP007
        Annotated[Annotated[list[float], PlainValidator(_value_list)], Tag("list")],
        Annotated[GridRange, Tag("mapping")],
    ],
    Discriminator(
        _grid_tag, custom_error_message="must be a list of numbers or a mapping {min, max, step}", **_GRID_ERROR
    ),
]


def grid_size(spec, triple: bool = False) -> int:
    """How many values a :data:`ValuesOrRange` (``triple=False``) or :data:`RangeTriple` field holds."""
    if isinstance(spec, GridRange):
        return grid_count(spec.min, spec.max, spec.step)
    if triple:
        return grid_count(*spec)
    return len(spec)


def grid_values(spec, triple: bool = False):
    """The values of a :data:`ValuesOrRange` (``triple=False``) or :data:`RangeTriple` field, as a numpy array.

    A range's values ``min + k·step`` are rounded to 15 significant digits, so that a grid from 0 by 0.075
    holds 0.15, not 0.15000000000000002 (float64 holds 15.9 digits: only the rounding error is removed)."""
    if isinstance(spec, GridRange):
        low, high, step = spec.min, spec.max, spec.step
    elif triple:
        low, high, step = spec
    else:
        return np.asarray(spec, dtype=float)
    return np.array([float(f"{value:.15g}") for value in low + step * np.arange(grid_count(low, high, step))])


class SpacecraftSection(Section):
    """The spacecraft box (docs/models.md#spacecraft-and-frames): a preset, any of whose values a key overrides."""

    preset: PresetName | None = option(
        None,
        description="Spacecraft of the paper (see `aerostab list`); the other keys override its values. "
        "Without a preset, size_m, mass_kg, inertia_kg_m2 and cp_offset_m are required.",
        default_text="none",
    )
    size_m: Length3 | None = option(
        None,
        description="Box sides [l, b, b]: length along the long body axis x, then the base.",
        type_text="[l, b, b]",
        range_text="> 0 each",
        default_text="preset's",
    )
    mass_kg: float | None = option(
        None,
        ge=0.01,
        le=1e5,
        description="Mass (enters the orbit decay only). Range: a 10 g chip-satellite to a 100 t station.",
        default_text="preset's",
    )
    inertia_kg_m2: Inertia | None = option(
        None,
        description="Inertia about the CM in body axes: [Jx, Jy, Jz] or a full 3x3 matrix. "
        "Checked for symmetry, positive principal moments and the triangle inequalities.",
        type_text="[Jx, Jy, Jz] or 3x3",
        range_text="principal moments > 0, J1 + J2 >= J3",
        default_text="preset's",
    )
    cp_offset_m: float | None = option(
        None,
        description="Static stability margin Δx: CM → centre of pressure, CP behind the CM (> 0 is stable).",
        range_text="|Δx| <= l/2",
        default_text="preset's",
    )
    drag_coefficient: float | None = option(
        None,
        ge=0.5,
        le=5,
        description="Free-molecular drag coefficient c0 (2.2: totally inelastic impact; free-molecular values lie "
        "between about 2 and 4).",
        default_text="preset's (2.2)",
    )


class OrbitSection(Section):
    """The circular orbit (docs/models.md#orbit-and-atmosphere)."""

    altitude_km: float = option(
        ge=100,
        le=1200,
        description="Initial altitude H of the circular orbit; must also lie inside the atmosphere table.",
    )
    inclination_deg: float = option(51.6, ge=0, le=180, description="Inclination (51.6°: ISS deployment).")
    raan_deg: float = option(0.0, ge=-360, le=360, description="Right ascension of the ascending node.")
    decay: bool = option(False, description="Let the altitude decay by drag while the attitude evolves.")
    mu_m3_s2: float = option(
        EARTH_MU_M3_S2,
        ge=3.94e14,
        le=4.03e14,
        description="Earth's gravitational parameter μ, within about 1 % of 3.986e14 (the atmosphere and field "
        "models are the Earth's).",
    )
    earth_radius_km: float = option(
        EARTH_RADIUS_M / 1e3,
        ge=6350,
        le=6400,
        description="Earth's radius R_E (6371 km: the paper's mean radius; polar 6356.8, equatorial 6378.1 km).",
    )
    epoch: Epoch = option(
        "2026-01-01",
        description="UTC date (or date and time, or decimal year) of t = 0: the Earth's rotation angle and the "
        "IGRF coefficients of the geomagnetic field (environment.magnetic_field) are taken at this epoch.",
        type_text="date or decimal year",
        range_text=EPOCH_RANGE_TEXT,
        default_text="`2026-01-01`",
    )


class Axes(Section):
    """A vector given per body axis."""

    x: float = option(0.0, description="Component along body x (the long axis; roll).")
    y: float = option(0.0, description="Component along body y.")
    z: float = option(0.0, description="Component along body z.")


class BiasAxes(Axes):
    """A magnetometer bias per body axis [nT]."""

    x: float = option(0.0, ge=-1e7, le=1e7, description="Component along body x (the long axis).")
    y: float = option(0.0, ge=-1e7, le=1e7, description="Component along body y.")
    z: float = option(0.0, ge=-1e7, le=1e7, description="Component along body z.")


class ResidualDipoleAxes(Axes):
    """The residual dipole per body axis [A·m²]."""

    x: float = option(0.0, ge=-10, le=10, description="Component along body x (the long axis).")
    y: float = option(0.0, ge=-10, le=10, description="Component along body y.")
    z: float = option(0.0, ge=-10, le=10, description="Component along body z.")


class DirectionAxes(Axes):
    """A direction in body axes (normalised; need not be a unit vector, but at least 1e-6 long)."""

    x: float = option(0.0, ge=-1e6, le=1e6, description="Component along body x (the long axis; roll).")
    y: float = option(0.0, ge=-1e6, le=1e6, description="Component along body y.")
    z: float = option(1.0, ge=-1e6, le=1e6, description="Component along body z.")


class ExponentialAtmosphereSection(Section):
    """``ρ = ρ0·exp(−(H − H0)/H_s)`` (docs/models.md#orbit-and-atmosphere), valid from 100 to 2000 km."""

    model: Literal["exponential"] = option(description="Selects the exponential model.")
    rho0_kg_m3: float = option(
        gt=0, le=1.3, description="Density ρ0 at the reference altitude H0 (at most sea level's 1.225 kg/m³)."
    )
    h0_km: float = option(ge=0, le=2000, description="Reference altitude H0.")
    scale_height_km: float = option(
        ge=1, le=1000, description="Density scale height H_s (about 6-100 km from 100 to 1000 km altitude)."
    )


def _atmosphere_tag(value):
    if isinstance(value, str):
        return "table"
    if isinstance(value, dict | ExponentialAtmosphereSection):
        return "mapping"
    return None


Atmosphere = Annotated[
    Union[Annotated[TableName, Tag("table")], Annotated[ExponentialAtmosphereSection, Tag("mapping")]],  # noqa: UP007
    Discriminator(
        _atmosphere_tag,
        custom_error_type=CUSTOM_ERROR,
        custom_error_message="must be a table name ('gost4401-81', 'us1976') or a mapping {model: exponential, ...}",
    ),
]


class EnvironmentSection(Section):
    """Atmosphere, co-rotation, geomagnetic field, torques (docs/models.md#orbit-and-atmosphere, #torques)."""

    atmosphere: Atmosphere = option(
        "gost4401-81",
        description="Density model: a table (`gost4401-81`, the paper's standard; `us1976`) or "
        "{model: exponential, rho0_kg_m3, h0_km, scale_height_km}. Altitudes outside it are errors.",
        type_text="table name or mapping",
        range_text="`gost4401-81` (80-1200 km), `us1976` (86-1000 km), exponential (100-2000 km)",
    )
    corotation: bool = option(
        True, description="The atmosphere co-rotates with the Earth (the default; the paper's analysis ignores it)."
    )
    torques: list[TorqueName] = option(
        default_factory=lambda: ["aerodynamic", "gravity_gradient"],
        description="Torques that act, by name; an empty list gives torque-free motion. `hysteresis_rods`: the "
        "rods of the `rods` section (kinds bdot, hysteresis); `residual_dipole`: the constant dipole "
        "`residual_dipole_A_m2`. Both need a magnetic field; the B-dot coils are set in `control`, not here.",
    )
    magnetic_field: MagneticFieldName = option(
        "none",
        description="Geomagnetic field: `none`, `dipole` (the tilted dipole of IGRF's degree-1 terms at orbit.epoch) "
        "or `igrf` (IGRF-14 to degree 13), turning with the Earth under the orbit. The magnetic kinds "
        "(bdot, hysteresis) and the magnetic torques need one.",
    )
    residual_dipole_A_m2: ResidualDipoleAxes = option(
        default_factory=ResidualDipoleAxes,
        description="Residual magnetic dipole of the spacecraft in body axes (typical CubeSats: 1e-3 to 1e-2 A·m² "
        "per axis); acts when `residual_dipole` is in `torques`.",
    )

    @field_validator("torques")
    @classmethod
    def _no_repeats(cls, torques):
        if len(set(torques)) != len(torques):
            raise _custom("must not name a torque twice")
        return torques


#: Largest body rate [°/s] a study may give (2.8 turns per second, beyond any tip-off or tumble after
#: separation: deployers give a few °/s, a failed separation some 100 °/s).
MAX_RATE_DEG_S = 1000.0


class SigmaAxes(Section):
    """Per-axis 3σ of the normal law; defaults: the deployer of the paper's Fig. 3."""

    x: float = option(0.5, ge=0, le=MAX_RATE_DEG_S, description="3σ about body x (roll).")
    y: float = option(2.5, ge=0, le=MAX_RATE_DEG_S, description="3σ about body y.")
    z: float = option(2.5, ge=0, le=MAX_RATE_DEG_S, description="3σ about body z.")


class RateAxes(Section):
    """Body rates per axis [°/s]."""

    x: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Rate about body x (roll).")
    y: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Rate about body y.")
    z: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Rate about body z.")


_FRAME_DESCRIPTION = "Rates relative to the orbital frame (default) or to inertial space."


class NormalRates(Section):
    """Independent normal rates per body axis, zero mean, given 3σ."""

    law: Literal["normal"] = option(description="Per-axis normal law.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    three_sigma_deg_s: SigmaAxes = option(default_factory=SigmaAxes, description="3σ per body axis.")


class RayleighRates(Section):
    """Transverse rate of Rayleigh-distributed magnitude, uniformly random direction; fixed roll."""

    law: Literal["rayleigh"] = option(description="Rayleigh transverse magnitude, random direction.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    sigma_deg_s: float = option(
        ge=0, le=MAX_RATE_DEG_S, description="Rayleigh scale σ of the transverse rate magnitude."
    )
    roll_deg_s: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Fixed roll rate ω_x.")


class UniformRates(Section):
    """Transverse rate of magnitude uniform on [0, max], uniformly random direction; fixed roll."""

    law: Literal["uniform"] = option(description="Uniform transverse magnitude, random direction.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    max_deg_s: float = option(ge=0, le=MAX_RATE_DEG_S, description="Upper bound of the transverse rate magnitude.")
    roll_deg_s: float = option(0.0, ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S, description="Fixed roll rate ω_x.")


class FixedRates(Section):
    """Given rates (one realisation)."""

    law: Literal["fixed"] = option(description="Given values.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    deg_s: RateAxes = option(default_factory=RateAxes, description="Body rates per axis.")


class TumblingRates(Section):
    """Rates of given magnitude |ω0| about a fixed body axis or a uniformly random one (tumbling after separation)."""

    law: Literal["tumbling"] = option(description="Given magnitude, fixed or random direction.")
    frame: RatesFrame = option("orbital", description=_FRAME_DESCRIPTION)
    magnitude_deg_s: float = option(
        ge=0, le=MAX_RATE_DEG_S, description="|ω0|, the magnitude of the initial body rates."
    )
    direction: Literal["fixed", "random"] = option(
        "fixed",
        description="`fixed`: along `axis`; `random`: uniform on the unit sphere, drawn per realisation "
        "(stream `tip_off`).",
    )
    axis: DirectionAxes = option(
        default_factory=DirectionAxes,
        description="Direction of ω0 in body axes when `direction` is fixed (normalised; default body z, a "
        "transverse tumble).",
    )


Rates = Annotated[
    Union[NormalRates, RayleighRates, UniformRates, FixedRates, TumblingRates],  # noqa: UP007
    Field(discriminator="law"),
]
RATE_LAWS = {
    "normal": NormalRates,
    "rayleigh": RayleighRates,
    "uniform": UniformRates,
    "fixed": FixedRates,
    "tumbling": TumblingRates,
}


class InitialSection(Section):
    """Initial attitude and tip-off rates (docs/models.md#monte-carlo-conventions)."""

    alpha0_deg: float = option(
        0.0, ge=0, le=180, description="Initial angle of attack α0 (tilt of body x from the flow)."
    )
    plane_angle_deg: float = option(
        0.0,
        ge=-360,
        le=360,
        description="Roll of the α0 plane about the flow (0: α0 lies in the orbit plane).",
    )
    rates: Rates = option(
        default_factory=lambda: FixedRates(law="fixed"),
        description="Initial body rates: a mapping with `law` = normal | rayleigh | uniform | fixed | tumbling "
        "(tables below).",
        type_text="mapping",
        default_text="`{law: fixed, deg_s: {x: 0, y: 0, z: 0}}`",
    )


#: Longest simulated time [s]: a Julian year (orbits of these satellites decay within weeks to years).
MAX_HORIZON_S = 365.25 * 86400.0


class SimulationSection(Section):
    """Integration settings (see docs/integrator.md)."""

    horizon_s: float = option(
        5400.0, gt=0, le=MAX_HORIZON_S, description="Simulated time (5400 s: about one orbit; at most a year)."
    )
    method: Literal["rk4", "tsit5"] = option(
        "rk4",
        description=(
            "Runge–Kutta tableau: `rk4` (classic, order 4; the faster for α_max errors of about 1e-2°) "
            "or `tsit5` (Tsitouras 5(4), order 5, second-order crossing prediction; the faster at 1e-4° "
            "and below, e.g. h = 12 s for 1e-4°)."
        ),
    )
    step_s: float = option(
        0.5, ge=1e-4, le=600, description="Nominal step h; steps are shortened to land on face crossings."
    )
    output_step_s: float = option(
        1.0,
        ge=1e-3,
        description="Spacing of the tabulated output; α_max is the maximum over the motion itself, not over this grid.",
    )
    locate_face_crossings: bool = option(
        True, description="Land steps on face crossings (keeps the method's order); false steps across the kinks."
    )


#: Most realisations per case (10⁹: the samples alone then take some 40 GB).
MAX_REALISATIONS = 10**9
#: Largest seed: jax.random.key takes a signed 64-bit integer.
MAX_SEED = 2**63 - 1
#: Most realisations in one vmapped chunk (2²⁰: some hundred MB of states per chunk).
MAX_CHUNK_SIZE = 2**20


class MonteCarloSection(Section):
    """Ensemble settings (used by the Monte Carlo kinds)."""

    realisations: int = option(1000, ge=1, le=MAX_REALISATIONS, description="Number of realisations per case.")
    seed: int = option(
        1, ge=0, le=MAX_SEED, description="Seed of the study's random streams (jax.random.key(seed), a 64-bit integer)."
    )
    chunk_size: int | None = option(
        None,
        ge=1,
        le=MAX_CHUNK_SIZE,
        description="Realisations per vmapped chunk (and per checkpoint); results do not depend on it.",
        default_text="chosen from a memory budget",
    )


_NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


class StudyHeader(Section):
    """The top-level keys of every study: ``name``, ``kind``, ``description``."""

    name: str = option(
        description="Study name; also the default results folder results/<name>/.",
        range_text="letters, digits, `.`, `_`, `-`",
    )
    kind: str = option(description="Study kind (see `aerostab list`).", range_text="a registered kind")
    description: str = option("", description="Free text, copied into the results.")
    confirm_large_run: bool = option(
        False,
        description="Run a study whose estimated work, table rows or memory exceed the limits that otherwise refuse "
        "it before it starts (docs/study-reference.md, 'Limits'); a study beyond this machine's memory is refused "
        "regardless.",
    )

    @field_validator("name")
    @classmethod
    def _file_name_safe(cls, name):
        if not _NAME_PATTERN.match(name):
            raise _custom("must be usable as a folder name (letters, digits, '.', '_', '-', not starting with '.')")
        return name


class StudyBase(StudyHeader):
    """Top-level keys and the sections that the study kinds share (docs/study-reference.md).

    A kind takes all of them (``trajectory``) or a subset (:attr:`StudyKind.common_sections`).
    """

    spacecraft: SpacecraftSection = option(description="The spacecraft.", type_text="mapping")
    orbit: OrbitSection = option(description="The orbit.", type_text="mapping")
    environment: EnvironmentSection = option(
        default_factory=EnvironmentSection, description="Atmosphere and torques.", type_text="mapping"
    )
    initial: InitialSection = option(
        default_factory=InitialSection, description="Initial conditions.", type_text="mapping"
    )
    simulation: SimulationSection = option(
        default_factory=SimulationSection, description="Integration settings.", type_text="mapping"
    )
    montecarlo: MonteCarloSection = option(
        default_factory=MonteCarloSection, description="Monte Carlo settings.", type_text="mapping"
    )


#: Section name → model, for the sections that every kind has (in file order).
COMMON_SECTIONS = {
    "spacecraft": SpacecraftSection,
    "orbit": OrbitSection,
    "environment": EnvironmentSection,
    "initial": InitialSection,
    "simulation": SimulationSection,
    "montecarlo": MonteCarloSection,
}

#: Top-level keys handled before validation (expanded into cases).
CASE_KEYS = ("cases", "sweep")


# --------------------------------------------------------------------------------------------
# Checks across sections (run on whichever sections validated, so all problems show at once)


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
