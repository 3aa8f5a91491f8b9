"""Earth and physical constants (SI units), each with its source.

These are defaults: every model that uses them takes them as parameters, so a user
may substitute e.g. WGS-84 values.
"""

#: Earth's gravitational parameter μ [m³/s²] (WGS-84 / EGM96 value; ``docs/models.md#orbit-and-atmosphere``).
EARTH_MU_M3_S2 = 3.986004418e14

#: Mean Earth radius R_E [m] (the paper's R₃ = 6371 km).
EARTH_RADIUS_M = 6371.0e3

#: Earth's rotation rate [rad/s] (sidereal, IERS conventions 2010, 7.292115e-5).
EARTH_ROTATION_RATE_RAD_S = 7.292115e-5

#: Free-molecular drag coefficient of a box with totally inelastic impact (``docs/models.md#spacecraft-and-frames``).
DEFAULT_DRAG_COEFFICIENT = 2.2

#: Vacuum permeability μ0 [N/A²] as used by the paper for hysteresis rods (``docs/models.md#torques``).
VACUUM_PERMEABILITY_N_A2 = 1.2566e-6
