"""Epochs and sidereal time in plain Python (no JAX): decimal years, dates, GMST.

The study schema reads ``orbit.epoch`` with these functions, so validating a study needs no
JAX; :mod:`aerostab.environment.geomagnetic` uses them to place the field at the epoch.
"""

import datetime as _dt
import math

import numpy as np

_J2000 = _dt.datetime(2000, 1, 1, 12, 0, 0)  # JD 2451545.0 (UT1 ≈ UTC)


def decimal_year_to_datetime(year: float) -> _dt.datetime:
    """UTC datetime of a decimal year ``Y + f``: ``f·(365 or 366)`` days after 1 January of Y."""
    whole = math.floor(year)
    days_in_year = 366 if _is_leap(whole) else 365
    return _dt.datetime(whole, 1, 1) + _dt.timedelta(days=(year - whole) * days_in_year)


def datetime_to_decimal_year(moment: _dt.datetime) -> float:
    """Inverse of :func:`decimal_year_to_datetime`."""
    start = _dt.datetime(moment.year, 1, 1)
    days_in_year = 366 if _is_leap(moment.year) else 365
    return moment.year + (moment - start).total_seconds() / (86400.0 * days_in_year)


def epoch_datetime(epoch) -> _dt.datetime:
    """A naive UTC datetime from a decimal year (float/int), ``date``, ``datetime`` or ISO string.

    Naive datetimes and ISO strings without an offset are taken as UTC; aware ones are
    converted to UTC.
    """
    if isinstance(epoch, str):
        epoch = _dt.datetime.fromisoformat(epoch)
    if isinstance(epoch, _dt.datetime):
        if epoch.tzinfo is not None:
            epoch = epoch.astimezone(_dt.UTC).replace(tzinfo=None)
        return epoch
    if isinstance(epoch, _dt.date):
        return _dt.datetime(epoch.year, epoch.month, epoch.day)
    if isinstance(epoch, int | float | np.integer | np.floating):
        return decimal_year_to_datetime(float(epoch))
    raise TypeError(f"epoch must be a decimal year, date, datetime or ISO string, got {type(epoch).__name__}")


def julian_date(epoch) -> float:
    """Julian date of ``epoch`` (UTC, used as UT1)."""
    return 2451545.0 + (epoch_datetime(epoch) - _J2000).total_seconds() / 86400.0


def greenwich_mean_sidereal_angle_rad(epoch) -> float:
    """GMST θ_G [rad] in [0, 2π) at ``epoch`` (IAU 1982; Meeus 1998, eq. 12.4; module docstring)."""
    days = julian_date(epoch) - 2451545.0
    centuries = days / 36525.0
    degrees = 280.46061837 + 360.98564736629 * days + 0.000387933 * centuries**2 - centuries**3 / 38710000.0
    return math.radians(degrees % 360.0)


def _is_leap(year: int) -> bool:
    return (year % 4 == 0 and year % 100 != 0) or year % 400 == 0
