"""Values between sections, summaries and tables: JSON has null where a CSV column has NaN; a settings
dataclass filled from the section of the same field names (no JAX, no numpy)."""

import dataclasses
import math


def finite_or_none(value) -> float | None:
    """``float(value)``, or None where it is NaN or ±inf (a summary entry: JSON has no NaN)."""
    value = float(value)
    return value if math.isfinite(value) else None


def nan_if_none(value):
    """``value``, or NaN where it is None (a table cell: the CSV writes ``nan``)."""
    return math.nan if value is None else value


def settings_from_section(settings_class, section, **others):
    """``settings_class`` (a dataclass) with every field that ``section`` has taken from it, the rest from
    ``others`` (a field in neither keeps its default)."""
    values = {f.name: getattr(section, f.name) for f in dataclasses.fields(settings_class) if hasattr(section, f.name)}
    return settings_class(**{**values, **others})
