"""Numbers between summaries and tables: JSON has null where a CSV column has NaN (no JAX, no numpy)."""

import math


def finite_or_none(value) -> float | None:
    """``float(value)``, or None where it is NaN or ±inf (a summary entry: JSON has no NaN)."""
    value = float(value)
    return value if math.isfinite(value) else None


def nan_if_none(value):
    """``value``, or NaN where it is None (a table cell: the CSV writes ``nan``)."""
    return math.nan if value is None else value
