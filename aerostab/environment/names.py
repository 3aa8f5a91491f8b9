"""What the environment offers by name, importable without JAX.

The study schema and ``aerostab list`` need the atmosphere tables with their altitude ranges and
the names of the field models; the models themselves (:mod:`aerostab.environment.atmosphere`,
:mod:`aerostab.environment.geomagnetic`) are JAX modules.
"""

import functools
from importlib import resources

import numpy as np

#: Table name → CSV file in ``aerostab/data`` (the first is the default).
ATMOSPHERE_TABLES = {
    "gost4401-81": "gost4401_81_density.csv",
    "us1976": "us1976_density.csv",
}

#: Altitudes [m] on which the exponential model ``ρ0·exp(−(H − H0)/H_s)`` is accepted.
EXPONENTIAL_ALTITUDE_RANGE_M = (100e3, 2000e3)

#: Names of the geomagnetic field models (``environment.magnetic_field``, besides ``none``).
MAGNETIC_FIELD_MODELS = ("dipole", "igrf")


@functools.cache
def read_atmosphere_table(name: str):
    """``(altitude_m, ln ρ, source)`` of the shipped table ``name``: numpy arrays and the file's source lines."""
    if name not in ATMOSPHERE_TABLES:
        raise ValueError(f"unknown atmosphere table {name!r}; allowed: {', '.join(ATMOSPHERE_TABLES)}")
    text = resources.files("aerostab.data").joinpath(ATMOSPHERE_TABLES[name]).read_text()
    source_lines = [line[1:].strip() for line in text.splitlines() if line.startswith("#")]
    rows = [line for line in text.splitlines() if line and not line.startswith("#")]
    header = rows[0].split(",")
    data = np.array([[float(v) for v in row.split(",")] for row in rows[1:]])
    altitude_km = data[:, header.index("altitude_km")]
    density = data[:, header.index("density_kg_m3")]
    return altitude_km * 1e3, np.log(density), " ".join(source_lines)


def table_altitude_range_m(name: str) -> tuple[float, float]:
    """Closed interval of altitudes [m] that the table ``name`` covers."""
    altitude_m, _, _ = read_atmosphere_table(name)
    return float(altitude_m[0]), float(altitude_m[-1])
