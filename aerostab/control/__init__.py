"""Magnetic attitude control building blocks (SPEC §7): magnetometer, B-dot law, cyclogram, metrics.

The closed loop itself is :func:`aerostab.detumbling.simulate_detumbling`.
"""

from aerostab.control.bdot import (
    COMPUTE,
    CONTROL,
    DELAY,
    MEASURE,
    MIN_DELAY_S,
    PHASE_NAMES,
    BdotController,
    CyclePhase,
    Cyclogram,
    derivative_noise_std,
    lsq_quadratic_derivative,
    lsq_quadratic_derivative_weights,
)
from aerostab.control.magnetometer import Magnetometer
from aerostab.control.metrics import DEFAULT_SPIN_UP_RELATIVE_MARGIN, damping_time_s, spun_up

__all__ = [
    "COMPUTE",
    "CONTROL",
    "DEFAULT_SPIN_UP_RELATIVE_MARGIN",
    "DELAY",
    "MEASURE",
    "MIN_DELAY_S",
    "PHASE_NAMES",
    "BdotController",
    "CyclePhase",
    "Cyclogram",
    "Magnetometer",
    "damping_time_s",
    "derivative_noise_std",
    "lsq_quadratic_derivative",
    "lsq_quadratic_derivative_weights",
    "spun_up",
]
