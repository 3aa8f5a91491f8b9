"""Published hysteresis-rod loops and the size of a typical CubeSat rod, importable without JAX.

The study schema offers these loops by name (``rods.material``); the rod models that use them
are in :mod:`aerostab.torques.hysteresis`.
"""

from typing import NamedTuple


class RodLoop(NamedTuple):
    """Hysteresis-loop parameters of a rod, with where they come from."""

    coercive_force_A_m: float
    remanence_T: float
    saturation_T: float
    source: str


#: Named loop presets, each from a published CubeSat rod design (``source``).
ROD_LOOPS = {
    "hymu80_apparent": RodLoop(
        coercive_force_A_m=12.0,
        remanence_T=0.004,
        saturation_T=0.025,
        source=(
            "Apparent (measured-on-the-rod) loop of a thin HyMu-80 rod (95 mm long, 1-2 mm across): the 'typical small "
            "satellite damper in the literature' of Princeton Satellite Systems' CubeSat Toolbox demo "
            "MagneticHysteresisOrbit (2014); the University of Washington HuskySat-1 ADCS simulation "
            "(init_hysteresis_rods.m, 'apparent parameters') has the same H_c and B_r with B_s = 0.027 T. "
            "Commonly traced to the apparent values of Gerhardt & Palo, 'Passive Magnetic Attitude Control "
            "for CubeSat Spacecraft', AIAA/USU SmallSat 2010 (CSSWE); that paper's table was not re-read here."
        ),
    ),
    "hymu80_bulk": RodLoop(
        coercive_force_A_m=1.59,
        remanence_T=0.35,
        saturation_T=0.73,
        source=(
            "HyMu-80 bulk material (H_c = 0.02 Oe): HuskySat-1 ADCS simulation (University of Washington, "
            "init_hysteresis_rods.m, 'material parameters'); the same values in the open-source adcsim "
            "CubeSat simulator. Use with a demagnetising factor (FlatleyHenrettyRod) — a thin rod's apparent "
            "loop is far flatter."
        ),
    ),
    "hymu80_bulk_gerhardt_palo": RodLoop(
        coercive_force_A_m=0.96,
        remanence_T=0.35,
        saturation_T=0.74,
        source=(
            "HyMu-80 bulk material, values attributed to Gerhardt & Palo, SmallSat 2010 (CSSWE); "
            "not re-checked against that paper here."
        ),
    ),
}

#: Length [m] and width [m] of a typical CubeSat hysteresis rod, 1 mm × 1 mm × 95 mm: it fits along a 1U
#: edge; 95 mm is the length of the rods in PSS's CubeSat Toolbox demo (which are 2 mm across).
CUBESAT_ROD_LENGTH_M = 0.095
CUBESAT_ROD_WIDTH_M = 1.0e-3
#: Volume of that rod [m³] (square cross-section).
CUBESAT_ROD_VOLUME_M3 = CUBESAT_ROD_LENGTH_M * CUBESAT_ROD_WIDTH_M**2
