"""The building blocks of the study schema (:mod:`aerostab.study.schema`): :func:`option` (an option
declared once, with its unit, default, range and description), :class:`Section`, the units read
from key names (:func:`unit_of_key`), the validators of numbers, vectors, inertia and epochs, and
the grids (:class:`GridRange`, :data:`ValuesOrRange`, :func:`grid_values`).
"""

import datetime
import math
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PlainValidator,
    Tag,
    model_validator,
)
from pydantic_core import PydanticCustomError, PydanticUndefined

from aerostab.environment.epochs import datetime_to_decimal_year, epoch_datetime
from aerostab.environment.names import (
    ATMOSPHERE_TABLES,
    MAGNETIC_FIELD_MODELS,
)
from aerostab.spacecraft_values import PRESETS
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


def custom_error(message: str):
    return PydanticCustomError(CUSTOM_ERROR, message)


def _finite_number(value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise custom_error("must be a finite number")
    try:
        number = float(value)  # an int beyond float's range raises OverflowError
    except OverflowError:
        raise custom_error("must be a finite number") from None
    if not math.isfinite(number):
        raise custom_error("must be a finite number")
    return number


#: Sides of the box [m] that the schema accepts: from a PocketQube's 5 cm down to 1 cm, up to 100 m.
SIDE_RANGE_M = (0.01, 100.0)


def _vector3_positive(value):
    """Three lengths [l, b_y, b_z] in :data:`SIDE_RANGE_M` (a list or tuple)."""
    message = f"must be a list of three lengths [l, b, b] between {SIDE_RANGE_M[0]:g} and {SIDE_RANGE_M[1]:g} m"
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise custom_error(message)
    try:
        numbers = [_finite_number(v) for v in value]
    except PydanticCustomError:
        raise custom_error(message) from None
    if not all(SIDE_RANGE_M[0] <= v <= SIDE_RANGE_M[1] for v in numbers):
        raise custom_error(message)
    return numbers


def _inertia(value):
    """``[Jx, Jy, Jz]`` (principal axes = body axes) or a full 3×3 matrix, kg·m²."""
    message = "must be [Jx, Jy, Jz] or a 3x3 matrix of numbers in kg·m²"
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise custom_error(message)
    try:
        if all(isinstance(row, list | tuple) for row in value):
            if any(len(row) != 3 for row in value):
                raise custom_error(message)
            return [[_finite_number(v) for v in row] for row in value]
        return [_finite_number(v) for v in value]
    except PydanticCustomError:
        raise custom_error(message) from None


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
        raise custom_error(message)
    if isinstance(value, datetime.datetime):
        text = value.isoformat()
    elif isinstance(value, datetime.date):
        text = value.isoformat()
    elif isinstance(value, str):
        text = value.strip()
        try:
            epoch_datetime(text)
        except ValueError:
            raise custom_error(message) from None
    elif isinstance(value, int | float):
        year = _finite_number(value)
        if not EPOCH_MIN.year <= year <= EPOCH_MAX.year:
            raise custom_error(EPOCH_RANGE_MESSAGE)
        text = year
    else:
        raise custom_error(message)
    try:
        moment = epoch_datetime(text)
    except (ValueError, OverflowError):
        raise custom_error(message) from None
    if not EPOCH_MIN <= moment <= EPOCH_MAX:
        raise custom_error(EPOCH_RANGE_MESSAGE)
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
            raise custom_error(problem)
        return self


def _range_triple(value):
    """``[min, max, step]`` → three floats (checked: min <= max, step > 0, not too many points)."""
    message = "must be [min, max, step] (or {min, max, step}) with min <= max and step > 0"
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise custom_error(message)
    try:
        low, high, step = (_finite_number(v) for v in value)
    except PydanticCustomError:
        raise custom_error(message) from None
    problem = _grid_problem(low, high, step)
    if problem is not None:
        raise custom_error(f"{message}: {problem}")
    return [low, high, step]


def _value_list(value):
    """A non-empty list of finite numbers."""
    message = "must be a non-empty list of numbers (or a mapping {min, max, step})"
    if not isinstance(value, list | tuple) or not value:
        raise custom_error(message)
    try:
        return [_finite_number(v) for v in value]
    except PydanticCustomError:
        raise custom_error(message) from None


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
