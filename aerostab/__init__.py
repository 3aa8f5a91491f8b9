"""aerostab: attitude dynamics, Monte Carlo and design of aerodynamically stabilised CubeSats.

The public API is re-exported here. Importing aerostab never changes ``jax.config``;
call :func:`aerostab.enable_x64` (the CLI and the tests do) before building models, and
:func:`aerostab.configure_cpu_backend` before the first JAX operation to run the Monte Carlo on
every CPU core as the CLI does.
"""

from aerostab.compilation import configure_cpu_backend
from aerostab.control import BdotController, Cyclogram, Magnetometer, damping_time_s, spun_up
from aerostab.detumbling import DetumblingResult, DetumblingSteps, simulate_detumbling
from aerostab.dynamics import (
    AttitudeModel,
    AttitudeState,
    angle_of_attack_and_spin,
    initial_state,
    planar_rhs,
    rhs,
)
from aerostab.environment import (
    IGRF,
    CircularOrbit,
    Environment,
    ExponentialAtmosphere,
    TabulatedAtmosphere,
    TiltedDipole,
    load_table_atmosphere,
    magnetic_field_from_name,
)
from aerostab.precision import enable_x64, require_x64
from aerostab.simulate import Integrator, SimulationResult, interpolate_history, simulate, simulate_planar
from aerostab.spacecraft import PRESETS, Spacecraft, SpacecraftError, spacecraft_from_preset, validate_spacecraft
from aerostab.study import StudyError, run_study
from aerostab.torques import (
    AbstractTorque,
    AerodynamicTorque,
    CoilTorque,
    GravityGradientTorque,
    HysteresisTorque,
    ResidualDipoleTorque,
)

__version__ = "0.1.0"

__all__ = [
    "configure_cpu_backend",
    "IGRF",
    "PRESETS",
    "AbstractTorque",
    "AerodynamicTorque",
    "AttitudeModel",
    "AttitudeState",
    "BdotController",
    "CircularOrbit",
    "CoilTorque",
    "Cyclogram",
    "DetumblingResult",
    "DetumblingSteps",
    "Environment",
    "ExponentialAtmosphere",
    "GravityGradientTorque",
    "HysteresisTorque",
    "Integrator",
    "Magnetometer",
    "ResidualDipoleTorque",
    "SimulationResult",
    "Spacecraft",
    "SpacecraftError",
    "StudyError",
    "TabulatedAtmosphere",
    "TiltedDipole",
    "angle_of_attack_and_spin",
    "damping_time_s",
    "enable_x64",
    "initial_state",
    "interpolate_history",
    "load_table_atmosphere",
    "magnetic_field_from_name",
    "planar_rhs",
    "require_x64",
    "rhs",
    "run_study",
    "simulate",
    "simulate_detumbling",
    "simulate_planar",
    "spacecraft_from_preset",
    "spun_up",
    "validate_spacecraft",
]
