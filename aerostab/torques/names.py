"""Study-file names of the torques (``environment.torques``), importable without JAX.

The schema and ``aerostab list`` need only the names and a line on each; the classes are in
:data:`aerostab.torques.TORQUES` (built in :mod:`aerostab.torques.registry`).
"""

#: Parameter-free torques, built by name: name → what it is (shown by ``aerostab list``).
#: SinusoidalAerodynamicTorque is not listed: it needs its fit coefficient (m_nk or a_nk), so it is
#: built in code, not by name.
TORQUE_NAMES = {
    "aerodynamic": "Torque of the free-molecular drag about the CM [N·m], body axes (paper eqs. (1)-(7)).",
    "gravity_gradient": "Gravity-gradient torque [N·m], body axes.",
    "aerodynamic_averaged": "Moment (1) averaged over the spin angle φ, as a torque [N·m], body axes (paper eq. (2)).",
}

#: Torques that the study layer builds from their sections (they need parameters): the hysteresis
#: rods of the ``rods`` section and the constant dipole ``environment.residual_dipole_A_m2``.
MAGNETIC_TORQUE_NAMES = {
    "hysteresis_rods": "hysteresis rods of the `rods` section (kinds bdot, hysteresis); needs a magnetic field",
    "residual_dipole": "constant body dipole `environment.residual_dipole_A_m2`; needs a magnetic field",
}
