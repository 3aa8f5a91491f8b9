"""Environment models: atmosphere density, geomagnetic field, circular (decaying) orbit, sampling per RHS call."""

from aerostab.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    globals(),
    {
        "aerostab.environment.atmosphere": (
            "ATMOSPHERE_TABLES",
            "AbstractAtmosphere",
            "ExponentialAtmosphere",
            "TabulatedAtmosphere",
            "load_table_atmosphere",
        ),
        "aerostab.environment.field_table": (
            "DEFAULT_FIELD_TABLE_STEP_S",
            "FieldTable",
            "field_table_along_orbit",
        ),
        "aerostab.environment.geomagnetic": (
            "IGRF",
            "MAGNETIC_FIELD_MODELS",
            "AbstractMagneticField",
            "TiltedDipole",
            "magnetic_field_from_name",
        ),
        "aerostab.environment.orbit": (
            "CircularOrbit",
            "Environment",
            "EnvironmentSample",
            "FieldTaylorExpansion",
            "field_taylor_expansion",
            "magnetic_field_and_rate_components_N",
            "sample_environment",
        ),
    },
)
