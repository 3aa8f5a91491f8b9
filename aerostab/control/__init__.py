"""Magnetic attitude control building blocks: magnetometer, B-dot law, cyclogram, metrics.

The models are stated in ``docs/models.md#magnetic-control``.

The closed loop itself is :func:`aerostab.detumbling.simulate_detumbling`.
"""

from aerostab.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    globals(),
    {
        "aerostab.control.bdot": (
            "COMPUTE",
            "CONTROL",
            "DELAY",
            "MEASURE",
            "MIN_DELAY_S",
            "PHASE_NAMES",
            "BdotController",
            "CyclePhase",
            "Cyclogram",
            "derivative_noise_std",
            "lsq_quadratic_derivative",
            "lsq_quadratic_derivative_weights",
        ),
        "aerostab.control.magnetometer": ("Magnetometer",),
        "aerostab.control.metrics": (
            "DEFAULT_SPIN_UP_RELATIVE_MARGIN",
            "damping_time_s",
            "spun_up",
        ),
    },
)
