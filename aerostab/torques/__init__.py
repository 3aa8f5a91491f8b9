"""Torques about the centre of mass, body axes: ``torque(t, state, env, spacecraft) -> (3,)``."""

from aerostab.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    globals(),
    {
        "aerostab.torques.hysteresis": (
            "ROD_LOOPS",
            "AbstractHysteresisRod",
            "FlatleyHenrettyRod",
            "HysteresisRod",
            "HysteresisRods",
            "HysteresisTorque",
        ),
        "aerostab.torques.magnetic": (
            "AbstractMagneticDipole",
            "AbstractMagneticTorque",
            "CoilTorque",
            "ResidualDipole",
            "ResidualDipoleTorque",
            "dipole_torque",
        ),
        "aerostab.torques.aerodynamic": (
            "AerodynamicTorque",
            "projected_area_m2",
        ),
        "aerostab.torques.averaged": ("AveragedAerodynamicTorque",),
        "aerostab.torques.base": (
            "AbstractTorque",
            "total_torque",
        ),
        "aerostab.torques.gravity_gradient": ("GravityGradientTorque",),
        "aerostab.torques.sinusoidal": ("SinusoidalAerodynamicTorque",),
        "aerostab.torques.names": (
            "MAGNETIC_TORQUE_NAMES",
            "TORQUE_NAMES",
        ),
        "aerostab.torques.registry": ("TORQUES",),
    },
)
