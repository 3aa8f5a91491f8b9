"""aerostab: attitude dynamics, Monte Carlo and design of aerodynamically stabilised CubeSats.

The public API is re-exported here. Importing aerostab never changes ``jax.config``;
call :func:`aerostab.enable_x64` (the CLI and the tests do) before building models, and
:func:`aerostab.configure_cpu_backend` before the first JAX operation to run the Monte Carlo on
every CPU core as the CLI does.
"""

from aerostab.lazy import lazy_exports

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = lazy_exports(
    globals(),
    {
        "aerostab.compilation": ("configure_cpu_backend",),
        "aerostab.control": (
            "BdotController",
            "Cyclogram",
            "Magnetometer",
            "damping_time_s",
            "spun_up",
        ),
        "aerostab.detumbling": (
            "DetumblingResult",
            "DetumblingSteps",
            "simulate_detumbling",
        ),
        "aerostab.dynamics": (
            "AttitudeModel",
            "AttitudeState",
            "angle_of_attack_and_spin",
            "initial_state",
            "planar_rhs",
            "rhs",
        ),
        "aerostab.environment": (
            "IGRF",
            "CircularOrbit",
            "Environment",
            "ExponentialAtmosphere",
            "TabulatedAtmosphere",
            "TiltedDipole",
            "load_table_atmosphere",
            "magnetic_field_from_name",
        ),
        "aerostab.precision": (
            "enable_x64",
            "require_x64",
        ),
        "aerostab.simulate": (
            "Integrator",
            "SimulationResult",
            "interpolate_history",
            "simulate",
            "simulate_planar",
        ),
        "aerostab.spacecraft": (
            "PRESETS",
            "Spacecraft",
            "SpacecraftError",
            "spacecraft_from_preset",
            "validate_spacecraft",
        ),
        "aerostab.study": (
            "StudyError",
            "run_study",
        ),
        "aerostab.torques": (
            "AbstractTorque",
            "AerodynamicTorque",
            "CoilTorque",
            "GravityGradientTorque",
            "HysteresisTorque",
            "ResidualDipoleTorque",
        ),
    },
)
