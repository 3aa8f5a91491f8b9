"""The sections of the magnetic study kinds (``bdot``, ``hysteresis``), importable without JAX.

What the sections mean, and how the kinds run them, is in :mod:`aerostab.study.kinds.magnetic`.
"""

import math
from typing import Literal

from aerostab.control.defaults import (
    DEFAULT_COIL_AREA_M2,
    DEFAULT_COIL_COUPLING_T_PER_A_M2,
    DEFAULT_COIL_DECAY_TIME_S,
    DEFAULT_CURRENT_LIMIT_A,
    DEFAULT_DETUMBLING_MAX_STEP_S,
    DEFAULT_NOISE_STD_T,
    DEFAULT_RANGE_T,
    DEFAULT_RESOLUTION_T,
    DEFAULT_SAMPLE_INTERVAL_S,
    MIN_DELAY_S,
)
from aerostab.study.schema import BiasAxes, MonteCarloSection, Section, option
from aerostab.torques.rod_loops import CUBESAT_ROD_VOLUME_M3, ROD_LOOPS

#: Default gain k [A·m²·s/T]: the command saturates (0.1 A·m²) once |Ḃ| exceeds 5e-6 T/s, i.e. from
#: about 10 °/s in a 30 μT field; below, the damping time constant is about J/(k B²) ≈ 670 s
#: for J = 0.012 kg·m² (a 3U's transverse inertia), B = 30 μT.
DEFAULT_GAIN_A_M2_S_PER_T = 2.0e4

#: Default damping-time threshold [°/s] (module docstring).
DEFAULT_RATE_THRESHOLD_DEG_S = 2.0


# --------------------------------------------------------------------------------------------
# Sections


class BdotSection(Section):
    """The B-dot law (24), (25) and its cyclogram Δm → Δc → Δctr → Δd (``docs/models.md#magnetic-control``)."""

    gain: float = option(
        DEFAULT_GAIN_A_M2_S_PER_T,
        gt=0,
        le=1e9,
        unit_text="A·m²·s/T",
        description="Gain k of the commanded dipole m = −k·Ḃ (24); coil current I = −(k/S_c)·Ḃ (25). The default "
        "saturates the dipole from about 10 °/s in a 30 μT field.",
    )
    dt_measure_s: float = option(
        1.0,
        ge=1e-3,
        le=60,
        description="Δm: measurement interval; the magnetometer is sampled every magnetometer.sample_interval_s "
        "(at least 3 samples) and Ḃ is the derivative of their least-squares quadratic at the last one.",
    )
    dt_compute_s: float = option(0.1, ge=1e-3, le=60, description="Δc: computing the dipole, coils still off.")
    dt_control_s: float = option(
        1.0,
        ge=1e-3,
        le=600,
        description="Δctr: the coils carry the dipole, held constant while the satellite turns (too long at a high "
        "rate spins it up).",
    )
    dt_delay_s: float = option(
        MIN_DELAY_S,
        ge=MIN_DELAY_S,
        le=60,
        description="Δd: wait after switch-off for the coils' field to decay before the next measurement "
        "(at least 0.25 s, the paper's minimum).",
    )
    max_current_A: float = option(
        DEFAULT_CURRENT_LIMIT_A,
        gt=0,
        le=10,
        description="Per-axis coil current limit I_max; with coil_area_m2 = 0.5 m² the default gives a 0.1 A·m² "
        "dipole per axis, mid-range of CubeSat magnetorquers (0.05-0.2 A·m²).",
    )
    coil_area_m2: float = option(
        DEFAULT_COIL_AREA_M2,
        gt=0,
        le=100,
        description="Effective area S_c of each coil (turns × area; 0.5 m²: the paper's flat 10-layer PCB coils).",
    )
    saturation: Literal["clip", "tanh"] = option(
        "clip",
        description="Current limit: `clip` (hard, as the driver does) or `tanh` (smooth, I_max·tanh(I/I_max)).",
    )


class ControlSection(Section):
    """Magnetic attitude control: the B-dot law with its cyclogram, or none."""

    mode: Literal["bdot", "none"] = option(
        "bdot",
        description="`bdot`: three orthogonal coils driven by the B-dot law; `none`: no coils (rods or the "
        "residual dipole alone); the cyclogram's period then only sets the interval of the records.",
    )
    bdot: BdotSection = option(default_factory=BdotSection, description="The B-dot law and its cyclogram.")


class MagnetometerSection(Section):
    """The three-axis magnetometer (the paper's values): quantised, clipped B + bias + coils' field + noise."""

    noise_std_nT: float = option(
        DEFAULT_NOISE_STD_T * 1e9, ge=0, le=1e6, description="σ_B, white Gaussian noise per axis and sample."
    )
    resolution_nT: float = option(DEFAULT_RESOLUTION_T * 1e9, ge=1e-3, le=1e5, description="One LSB of the reading.")
    range_uT: float = option(
        DEFAULT_RANGE_T * 1e6, ge=1, le=1e5, description="Full scale ±B_range per axis (Earth's field: 20-65 μT)."
    )
    sample_interval_s: float = option(
        DEFAULT_SAMPLE_INTERVAL_S,
        ge=1e-4,
        le=10,
        description="Spacing of the samples in the measurement interval (0.01 s: 100 Hz, the AK8963's fastest "
        "continuous mode); the integrator takes one step per sample there.",
    )
    bias_nT: BiasAxes = option(default_factory=BiasAxes, description="Constant bias per body axis (at most 10 mT).")
    coil_coupling_T_per_A_m2: float = option(
        DEFAULT_COIL_COUPLING_T_PER_A_M2,
        ge=0,
        le=1,
        unit_text="T/(A·m²)",
        description="The coils' own field at the sensor per unit dipole (1.6e-3: a dipole's on-axis field at 5 cm).",
    )
    coil_decay_time_s: float = option(
        DEFAULT_COIL_DECAY_TIME_S,
        gt=0,
        le=10,
        description="Decay time constant of the coils' field after switch-off (0.035 s: below one LSB after 0.25 s).",
    )


RodAxis = Literal["x", "y", "z"]


class RodsSection(Section):
    """Hysteresis rods ([docs/models.md](models.md#torques)), acting when `environment.torques` lists them."""

    loop_model: Literal["parallelogram", "flatley_henretty"] = option(
        "parallelogram",
        description="`parallelogram`: the paper's model m = (μ V B_r/(μ0 H_c))(B_τ/μ0 − H_c sign Ḃ_τ) with tanh "
        "saturation; `flatley_henretty`: the arctangent loop of Flatley & Henretty (1995).",
    )
    material: Literal[tuple(ROD_LOOPS)] = option(
        "hymu80_apparent",
        description="Loop parameters (H_c, B_r, B_s) of a published CubeSat rod (aerostab.torques.hysteresis."
        "ROD_LOOPS): `hymu80_apparent` (a thin HyMu-80 rod's measured loop: H_c 12 A/m, B_r 0.004 T, B_s 0.025 T).",
    )
    axes: list[RodAxis] = option(
        default_factory=lambda: ["y", "z"],
        description="Body axes that carry rods (default: the two transverse axes, which the tumble turns through the "
        "field).",
    )
    per_axis: int = option(1, ge=1, le=100, description="Identical rods along each axis (their dipoles add).")
    volume_m3: float = option(
        CUBESAT_ROD_VOLUME_M3,
        gt=0,
        le=1e-3,
        description="Volume of one rod (default 1 mm × 1 mm × 95 mm).",
        default_text="`9.5e-08`",
    )
    relative_permeability: float = option(
        1.0,
        gt=0,
        le=1e6,
        description="The paper's μ in the parallelogram model (1: the standard loop; see aerostab.torques.hysteresis).",
    )
    saturate: bool = option(
        True, description="Limit the parallelogram's induction smoothly at B_s (false: the paper's formula as written)."
    )
    demagnetising_factor: float | None = option(
        None,
        ge=0,
        lt=1,
        description="Flatley-Henretty only: the rod's demagnetising factor N when the loop parameters are the bulk "
        "material's (none: they are the rod's apparent ones).",
        default_text="none",
    )
    coercive_force_A_m: float | None = option(
        None, gt=0, description="H_c, overriding the material's.", default_text="material's"
    )
    remanence_T: float | None = option(
        None, gt=0, description="B_r, overriding the material's.", default_text="material's"
    )
    saturation_T: float | None = option(
        None, gt=0, description="B_s, overriding the material's.", default_text="material's"
    )


class DetumblingSimulationSection(Section):
    """Integration of the closed loop (aerostab.detumbling.simulate_detumbling): horizon, steps, output spacing."""

    horizon_s: float = option(5400.0, gt=0, le=2.592e6, description="Simulated time (5400 s: about one orbit).")
    max_step_s: float = option(
        DEFAULT_DETUMBLING_MAX_STEP_S,
        ge=1e-4,
        le=10,
        description="Longest RK4 step of the compute, control and delay phases (the measurement phase steps once "
        "per magnetometer sample); the default is the engine's, from its step-size study at 90 °/s.",
    )
    output_step_s: float = option(
        10.0,
        ge=1e-2,
        description="Spacing of the rows of detumbling.csv (the records are taken once per control cycle; the "
        "damping time uses every record). With control.mode none it is also the record interval.",
    )


class DetumblingMonteCarloSection(MonteCarloSection):
    """Realisations per case (tip-off direction and sensor noise drawn per realisation), seed, chunk size."""

    realisations: int = option(
        1, ge=1, le=1_000_000, description="Realisations per case (1: one run with the case's own noise draw)."
    )
    chunk_size: int | None = option(
        None,
        ge=1,
        description="Realisations per vmapped chunk (and per checkpoint of `--resume`); results do not depend on it.",
        default_text="chosen from a memory budget",
    )


class DetumblingSection(Section):
    """How a detumbling is judged: the rate below which the satellite counts as damped."""

    rate_threshold_deg_s: float = option(
        DEFAULT_RATE_THRESHOLD_DEG_S,
        gt=0,
        le=100,
        description="Damping time = the time after which |ω| (inertial) stays below this until the horizon "
        "(2 °/s: well below the 10-90 °/s B-dot removes, above the derivative's noise floor, about the rate "
        "from which the aerodynamic moment of a 3U at 300-350 km takes over).",
    )
    spin_up_margin_deg_s: float = option(
        0.0,
        ge=0,
        le=100,
        description="Spun up = the final |ω| exceeds the initial one by 5 % plus this (aerostab.control.metrics."
        "spun_up); raise it for slow starts, where the aerodynamic moment alone changes |ω| by more than 5 %.",
    )


class HysteresisDetumblingSection(DetumblingSection):
    """How a detumbling is judged: the damping threshold and the final window of settling angle and residual rate."""

    settling_window_s: float = option(
        5400.0,
        gt=0,
        description="The last part of the horizon over which the trim angle (median α), the settling angle (max α) "
        "and the residual rate (mean |ω|) are taken (5400 s: about one orbit).",
    )


#: The sections of the magnetic kinds beyond the common ones (``detumbling`` is the kind's own).
SECTIONS = {
    "control": ControlSection,
    "magnetometer": MagnetometerSection,
    "rods": RodsSection,
    "simulation": DetumblingSimulationSection,
    "montecarlo": DetumblingMonteCarloSection,
}

#: The common sections the magnetic kinds take.
COMMON_SECTIONS = ("spacecraft", "orbit", "environment", "initial")


def omega0_deg_s(initial) -> float | None:
    """|ω0| [°/s] that a case starts from (in its rates frame): the tumbling magnitude, the norm of
    fixed rates, None for a random magnitude (normal, rayleigh, uniform)."""
    rates = initial.rates
    if rates.law == "tumbling":
        return float(rates.magnitude_deg_s)
    if rates.law == "fixed":
        d = rates.deg_s
        return float(math.sqrt(d.x**2 + d.y**2 + d.z**2))
    return None
