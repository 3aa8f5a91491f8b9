"""Study kind ``magnetometer_coupling``: the magnetometer's readings while the coils switch, and the error of the
B-dot measurement against the delay Δd (the paper's Fig. 8; ``docs/magnetometer-coupling.md``).

One case. The satellite of the case tumbles from its ``initial`` rates (realisation 0 of the tip-off
stream when they are random); the B-dot loop of ``control.bdot`` runs ``coupling.cycles`` cycles from
t = 0 while the magnetometer is read at its own rate (``magnetometer.sample_interval_s``) through every
phase (:func:`aerostab.magnetometer_readings.readings_through_cycles`): the true field in body axes,
the reading with the coils' field (``κ m`` while on, decaying as ``e^{−t_off/τ_d}`` after), noise,
quantisation and clipping, and the phases.

Then the last cycle's measurement is repeated at each delay of ``coupling.delays_s``
(:func:`aerostab.magnetometer_readings.bdot_error_against_delay`): the previous dipole's residual is
``Δd`` older, the samples and the true field the same, over ``montecarlo.realisations`` noise draws
common to every delay. Per delay: the error of the LSQ-quadratic Ḃ against the true Ḃ_B at the last
sample — its closed-form bias ``κ m e^{−Δd/τ_d} Σ w_i e^{−τ_i/τ_d}``, its mean and std over the draws,
the closed-form noise ``σ_B‖w‖`` — and the angle between the commanded and the ideal dipole.
"""

import math

import numpy as np

from aerostab.study.errors import format_value
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.magnetic.checks import kind_issues
from aerostab.study.kinds.magnetic.sections import ControlSection, MagnetometerSection
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import MAX_SEED, Section, ValuesOrRange, grid_size, grid_values, option

OUTPUTS_DOC = """\
- `readings.csv`: one row per magnetometer sample of the cycles read: `t_s, cycle, phase` (`measure`,
  `compute`, `control`, `delay`), `in_measurement` (one of the samples the estimate uses), per body axis
  `field_{x,y,z}_nT` (the true B_B), `reading_{x,y,z}_nT` (what the sensor gives) and `coil_field_{x,y,z}_nT`
  (the coils' field at the sensor).
- `cycles.csv`: one row per control cycle: `cycle, start_s, rate_deg_s` (|ω| at its start),
  `dipole_{x,y,z}_A_m2` (held in its control interval), `bdot_estimate_{x,y,z}_nT_s`, `bdot_true_{x,y,z}_nT_s`
  (at the measurement's last sample).
- `bdot_error_vs_delay.csv`: one row per delay: `delay_s, residual_first_sample_nT` (largest axis), per axis
  `bias_closed_form_{x,y,z}_nT_s`, `noise_free_error_{x,y,z}_nT_s`, `mean_error_{x,y,z}_nT_s`,
  `std_error_{x,y,z}_nT_s`, then `noise_closed_form_nT_s` (σ_B‖w‖), `dipole_angle_noise_free_deg`,
  `dipole_angle_p05_deg, dipole_angle_p50_deg, dipole_angle_p95_deg`.
- `magnetometer_coupling.png`: the readings against time per axis with the phases shaded, the coils' field
  at the sensor on a log scale; the error of Ḃ against Δd with the noise, one LSB and Δd = 0.25 s; the dipole
  angle error against Δd.
- `summary.json`: `cyclogram {dt_measure_s, dt_compute_s, dt_control_s, dt_delay_s, samples}`,
  `assumptions`, `previous_dipole_A_m2`, `worst_axis`, `coil_field_on_nT` (κ|m| on that axis),
  `residual_gain_per_s`, `derivative_weights_norm_per_s`, `noise_closed_form_nT_s`,
  `noise_with_quantiser_nT_s`, `noise_monte_carlo_nT_s` (mean over delays and axes), `one_lsb_bias_nT_s`,
  `truncation_error_nT_s`, `true_bdot_nT_s`, `delay_residual_below_lsb_s`, `delay_bias_below_noise_s`,
  `delay_bias_below_tenth_noise_s`, `paper_min_delay_s` (0.25), `by_delay`: per delay `{delay_s,
  residual_first_sample_nT, bias_closed_form_nT_s, mean_error_nT_s, standard_error_nT_s, std_error_nT_s,
  dipole_angle_noise_free_deg, dipole_angle_p50_deg, dipole_angle_p95_deg}` (worst axis), `realisations`.
"""

#: The paper's minimum delay between switch-off and the next measurement [s].
PAPER_MIN_DELAY_S = 0.25

#: Longest delay on the grid [s] (300 decay times of the default coils).
MAX_DELAY_S = 10.0


class CouplingSection(Section):
    """The control cycles read at the sensor's rate, and the delays at which the B-dot measurement is judged."""

    cycles: int = option(
        3,
        ge=2,
        le=50,
        description="Control cycles from t = 0 during which the magnetometer is read at its sample rate; the "
        "error against the delay is that of the last cycle's measurement (the previous cycle's dipole decaying).",
    )
    delays_s: ValuesOrRange = option(
        default_factory=lambda: {"min": 0.0, "max": 0.5, "step": 0.025},
        description="Delays Δd from switch-off to the first sample at which the Ḃ error is evaluated (they may be "
        "shorter than the loop's own control.bdot.dt_delay_s, which is at least 0.25 s).",
        type_text="list or {min, max, step}",
        range_text=f"each in [0, {format_value(MAX_DELAY_S)}]",
        default_text="`{min: 0, max: 0.5, step: 0.025}`",
    )


class NoiseMonteCarloSection(Section):
    """Noise draws of the last measurement (the same draws at every delay) and the seed of the study."""

    realisations: int = option(2000, ge=2, le=1_000_000, description="Noise draws per delay (common to every delay).")
    seed: int = option(
        1,
        ge=0,
        le=MAX_SEED,
        description="Seed of the tip-off and sensor-noise streams (draw r is realisation r of a bdot study's noise).",
    )


def _delay_issues(section) -> list[tuple[str, str]]:
    delays = grid_values(section.delays_s)
    if delays.size == 0 or np.any(delays < 0.0) or np.any(delays > MAX_DELAY_S):
        return [
            (
                "coupling.delays_s",
                f"each must be in [0, {format_value(MAX_DELAY_S)}] s (at least one), "
                f"got {format_value(delays.tolist())}",
            )
        ]
    return []


class MagnetometerCouplingKind(StudyKind):
    name = "magnetometer_coupling"
    description = (
        "the magnetometer's readings while the coils switch, and the B-dot measurement error against the delay Δd "
        "(Fig. 8)"
    )
    common_sections = ("spacecraft", "orbit", "environment", "initial")
    sections = {
        "control": ControlSection,
        "magnetometer": MagnetometerSection,
        "coupling": CouplingSection,
        "montecarlo": NoiseMonteCarloSection,
    }
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        issues = kind_issues(self.name, sections)
        control, environment = sections.get("control"), sections.get("environment")
        if control is not None and control.mode != "bdot":
            issues.append(("control.mode", f"the coils must switch: needs bdot, got {format_value(control.mode)}"))
        if environment is not None and "hysteresis_rods" in environment.torques:
            issues.append(
                (
                    "environment.torques",
                    "the magnetometer_coupling kind has no rods section: leave hysteresis_rods out, got "
                    f"{format_value(list(environment.torques))}",
                )
            )
        if sections.get("coupling") is not None:
            issues.extend(_delay_issues(sections["coupling"]))
        return issues

    def check_study(self, cases):
        return self.single_case_issues(cases, "one satellite, rate and cyclogram")

    def size_estimate(self, cases) -> SizeEstimate:
        """Work: the RK4 steps of the cycles read plus one per noisy reading (draws × delays × samples)."""
        total = SizeEstimate(drivers={"work": "montecarlo.realisations", "memory": "montecarlo.realisations"})
        for case in cases:
            study = case.study
            bdot, interval = study.control.bdot, study.magnetometer.sample_interval_s
            period = bdot.dt_measure_s + bdot.dt_compute_s + bdot.dt_control_s + bdot.dt_delay_s
            samples = math.floor(bdot.dt_measure_s / interval + 1e-9) + 1
            readings = study.coupling.cycles * math.ceil(period / interval)
            delays = grid_size(study.coupling.delays_s)
            draws = float(study.montecarlo.realisations)
            total += SizeEstimate(
                lane_steps=readings + draws * delays * samples,
                memory_bytes=draws * samples * 3 * 8 * 3 + draws * delays * 4 * 8,
                table_rows=readings + delays + study.coupling.cycles,
            )
        return total

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.study.kinds.magnetometer_coupling_run import run_coupling_case

        return run_coupling_case(cases[0])

    def plot(self, results_dir):
        from aerostab.plotting.magnetometer_coupling import plot_magnetometer_coupling

        return [plot_magnetometer_coupling(results_dir)]
