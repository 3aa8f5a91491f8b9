"""Study kind ``bdot_synthesis``: the B-dot cyclogram found by optimisation and verified by plain Monte Carlo
(``docs/cyclogram-synthesis.md``; the law (24), (25) and the cyclogram of ``docs/models.md#magnetic-control``).

Per case (one initial rate |ω0| of ``initial.rates``, law ``tumbling``):

1. the case's model, magnetometer, controller and tip-off law (:mod:`aerostab.study.build`, as the ``bdot``
   kind builds them);
2. :func:`aerostab.design.cyclogram.synthesise_cyclogram`: the ``bdot_synthesis.variables`` (of Δm, Δctr
   and the gain; the others held at ``control.bdot``'s) within ``bdot_synthesis.bounds`` minimising the
   damping time estimated from the loop's decelerations in ``bdot_synthesis.bands`` rate bands, on
   ``bdot_synthesis.realisations`` common random numbers per band (``bdot_synthesis.seed``), with
   forward-mode gradients and optax (``bdot_synthesis.optimiser``), from the best of a coarse screening of the
   box (``bdot_synthesis.screening``; the estimate is not convex: from the box's centre at 90 °/s, where the
   top band spins up, the descent runs to the long cycles that do little at all) and ``control.bdot``'s values;
3. verification: the ``bdot`` kind's closed loop (the full quantised, noisy sensor at the hardware's
   sample count) at the synthesised cyclogram, ``montecarlo.realisations`` realisations with
   ``montecarlo.seed`` (independent of the optimiser's), over ``simulation.horizon_s``: damping time
   median, 5–95 % and a 95 % interval of the median;
4. beside it the paper's cyclogram and range at that rate and, when given, ``bdot_synthesis.grid_best``
   (the best cell of a grid study, with its source), and the simulations each used.
"""

from typing import Literal

from aerostab.study.errors import format_value
from aerostab.study.kinds.base import RunContext, StudyKind
from aerostab.study.kinds.magnetic.checks import detumbling_size, kind_issues
from aerostab.study.kinds.magnetic.sections import COMMON_SECTIONS, SECTIONS, DetumblingSection
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import Section, option

OUTPUTS_DOC = """\
- `synthesis.csv`: one row per case: `label, omega0_deg_s`, the start and the synthesised `dt_measure_s, dt_control_s,
  gain` (`start_…`: the descent's start, the best of the screening; `synthesised_…`), `objective_start_s,
  objective_best_s` (the estimated damping time t̂_d), `iterations, status` (of the descent; `screened`: the
  points of the screening), the verification's `damping_time_s, damping_q05_s, damping_q95_s, median_ci_low_s,
  median_ci_high_s, damped_fraction, spun_up_fraction`, the paper's `paper_dt_measure_s, paper_dt_control_s,
  paper_low_s, paper_high_s`, the grid's best `grid_dt_measure_s, grid_dt_control_s, grid_damping_time_s,
  grid_q05_s, grid_q95_s`, `verdict` and the simulated realisation-seconds `optimiser_simulated_s,
  verification_simulated_s, grid_simulated_s`.
- `synthesis.md`: the same as a Markdown table, the synthesised cyclogram beside the paper's and the grid's best.
- `synthesis_history.csv`: one row per case and iteration: `label, iteration, dt_measure_s, dt_control_s, gain,
  objective_s`, the gradient per free variable (`d_objective_d_<variable>`: per s, per s, per decade of gain),
  `held, wall_time_s`.
- `synthesis_bands.csv`: per case and rate band: `label, band, low_deg_s, high_deg_s, node_deg_s,
  deceleration_start_deg_s2, deceleration_best_deg_s2`.
- `verification_cases.csv`, `verification.csv`: the verification runs as the `bdot` kind writes
  `detumbling_cases.csv` and `detumbling.csv`.
- `samples.npz`: the verification's per-realisation results, as the `bdot` kind's.
- `bdot_synthesis.png`: the estimated damping time against iteration; the synthesised (Δm, Δctr) per rate beside
  the paper's and the grid's best; the verified damping times beside theirs.
- `summary.json`: `cases`: per case `{label, omega0_deg_s, variables, start, synthesised {dt_measure_s,
  dt_control_s, gain}, objective_start_s, objective_best_s, status, message, iterations, screening [{dt_measure_s,
  dt_control_s, gain, objective_s}], verification
  {realisations, seed, horizon_s, damping_time_s, damping_time_s_q05, damping_time_s_q95, median_ci_s,
  damped_fraction, spun_up_fraction}, paper {dt_measure_s, dt_control_s, damping_time_s} (null off the paper's
  table), grid_best {…, source} (null when not given), verdict, simulated_s {optimiser, verification, grid},
  wall_time_s}`; `simulated_s` totals.
  `verdict`: `beats` (the 95 % interval of our median lies below the grid's median), `matches` (it contains
  it), `worse` (it lies above), null without a grid reference.
"""

#: The variables a study may optimise (``bdot_synthesis.variables``) → the design module's names.
VARIABLES = {"dt_measure_s": "dt_measure_s", "dt_control_s": "dt_control_s", "gain": "log10_gain"}


def _pair(default, description, unit_text=None):
    return option(
        default_factory=lambda: list(default),
        description=description,
        type_text="[min, max]",
        default_text=f"`{list(default)}`",
        unit_text=unit_text,
    )


class SynthesisBoundsSection(Section):
    """The box the optimiser searches: [min, max] of each variable."""

    dt_measure_s: list[float] = _pair((0.5, 3.0), "Δm, the measurement interval (the grid's span).")
    dt_control_s: list[float] = _pair((0.5, 5.0), "Δctr, the control interval (the grid's span).")
    gain: list[float] = _pair((2e3, 2e5), "k of m = −k·Ḃ (24), searched in log10 k.", unit_text="A·m²·s/T")


class SynthesisOptimiserSection(Section):
    """The optax minimiser (aerostab.design.bounded.minimise) on the variables scaled to [0, 1] by their bounds."""

    method: Literal["adam", "sgd"] = option("adam", description="The optax optimiser.")
    learning_rate: float = option(0.1, gt=0, le=1, description="Step size on the unit box.")
    learning_rate_decay: float = option(
        0.9, gt=0, le=1, description="The step of iteration k is the optimiser's times decay^k."
    )
    iterations: int = option(15, ge=1, le=1000, description="Evaluations at most.")
    tolerance_gradient: float = option(
        1e-3,
        gt=0,
        le=1,
        description="Converged when the projected gradient on the unit box is below this fraction of the start's "
        "estimate.",
    )


class GridBestSection(Section):
    """The best cell of a grid of cyclograms at the case's rate (a ``bdot`` study's result), for comparison."""

    dt_measure_s: float = option(gt=0, description="Its Δm.")
    dt_control_s: float = option(gt=0, description="Its Δctr.")
    damping_time_s: float = option(gt=0, description="Its median damping time.")
    damping_q05_s: float | None = option(None, gt=0, description="Its 5 % quantile.", default_text="none")
    damping_q95_s: float | None = option(None, gt=0, description="Its 95 % quantile.", default_text="none")
    cells: int = option(17, ge=1, description="Cyclograms in the grid at this rate.")
    realisations: int = option(30, ge=1, description="Realisations per cell.")
    horizon_s: float = option(50000.0, gt=0, description="Simulated time per realisation.")
    source: str = option("", description="Where the numbers come from (a results folder and its commit).")


class BdotSynthesisSection(Section):
    """The cyclogram synthesis: variables, bounds, the objective's realisations and the optimiser."""

    variables: list[Literal["dt_measure_s", "dt_control_s", "gain"]] = option(
        default_factory=lambda: ["dt_measure_s", "dt_control_s"],
        description="What the optimiser moves; the others stay at control.bdot's values.",
        default_text="`[dt_measure_s, dt_control_s]`",
    )
    bounds: SynthesisBoundsSection = option(
        default_factory=SynthesisBoundsSection, description="The box the optimiser searches."
    )
    bands: int = option(6, ge=1, le=32, description="Geometric rate bands from the threshold to |ω0|.")
    realisations: int = option(
        32, ge=1, le=4096, description="Common-random-number realisations per band (random axes, window starts, noise)."
    )
    window_s: float = option(
        300.0, gt=0, le=3600, description="Simulated time per realisation, over which its deceleration is measured."
    )
    seed: int = option(0, ge=0, description="Seed of the optimiser's realisations (not montecarlo.seed).")
    noise: bool = option(True, description="Sensor noise on the gradient path (fixed draws per realisation).")
    control_step_s: float = option(
        0.25, gt=0, le=5, description="Longest RK4 step over the longest Δctr on the gradient path."
    )
    screening: int = option(
        3,
        ge=0,
        le=10,
        description="Before the descent, the estimate at the centres of a k × k … grid of cells of the box (k per "
        "free variable) and at control.bdot's values; the descent starts from the best (0: from control.bdot's).",
    )
    optimiser: SynthesisOptimiserSection = option(
        default_factory=SynthesisOptimiserSection, description="The optax minimiser."
    )
    grid_best: GridBestSection | None = option(
        None,
        description="The best cell of a grid at this rate, to compare with (none: no comparison).",
        type_text="mapping",
        default_text="none",
    )


def synthesis_issues(sections) -> list[tuple[str, str]]:
    """Checks of one case beyond the magnetic kinds' (on the sections that validated)."""
    issues = []
    synthesis, control = sections.get("bdot_synthesis"), sections.get("control")
    initial, orbit = sections.get("initial"), sections.get("orbit")
    magnetometer, detumbling = sections.get("magnetometer"), sections.get("detumbling")
    montecarlo = sections.get("montecarlo")
    if control is not None and control.mode != "bdot":
        issues.append(
            ("control.mode", f"the bdot_synthesis kind optimises the B-dot law: needs bdot, got {control.mode!r}")
        )
    if initial is not None and initial.rates.law != "tumbling":
        issues.append(
            ("initial.rates.law", f"the synthesis starts from one rate |ω0|: needs tumbling, got {initial.rates.law!r}")
        )
    if orbit is not None and orbit.decay:
        issues.append(
            ("orbit.decay", "the synthesis tabulates the field along a circular orbit: needs false, got true")
        )
    if synthesis is None:
        return issues
    if len(set(synthesis.variables)) != len(synthesis.variables) or not synthesis.variables:
        issues.append(("bdot_synthesis.variables", f"must name distinct variables, got {synthesis.variables}"))
    bounds = synthesis.bounds
    bdot = control.bdot if control is not None else None
    for name in ("dt_measure_s", "dt_control_s", "gain"):
        pair = getattr(bounds, name)
        if len(pair) != 2 or not 0 < pair[0] < pair[1]:
            issues.append((f"bdot_synthesis.bounds.{name}", f"must be [min, max] with 0 < min < max, got {pair}"))
        elif bdot is not None and not pair[0] <= getattr(bdot, name) <= pair[1]:
            value = getattr(bdot, name)
            issues.append(
                (f"control.bdot.{name}", f"is the optimiser's start: must lie in {pair}, got {format_value(value)}")
            )
    if magnetometer is not None and len(bounds.dt_measure_s) == 2:
        shortest = 2 * magnetometer.sample_interval_s
        if bounds.dt_measure_s[0] < shortest * (1 - 1e-9):
            issues.append(
                (
                    "bdot_synthesis.bounds.dt_measure_s",
                    f"min must be at least 2 × magnetometer.sample_interval_s = {format_value(shortest)} (3 samples), "
                    f"got {format_value(bounds.dt_measure_s[0])}",
                )
            )
    if montecarlo is not None and montecarlo.seed == synthesis.seed:
        issues.append(
            (
                "bdot_synthesis.seed",
                f"must differ from montecarlo.seed = {montecarlo.seed} (verification by independent draws)",
            )
        )
    if initial is not None and detumbling is not None and initial.rates.law == "tumbling":
        if not initial.rates.magnitude_deg_s > detumbling.rate_threshold_deg_s:
            issues.append(
                (
                    "initial.rates.magnitude_deg_s",
                    f"must exceed detumbling.rate_threshold_deg_s = {format_value(detumbling.rate_threshold_deg_s)}, "
                    f"got {format_value(initial.rates.magnitude_deg_s)}",
                )
            )
    return issues


class BdotSynthesisKind(StudyKind):
    name = "bdot_synthesis"
    description = (
        "the B-dot cyclogram (Δm, Δctr, gain) found by optimisation with gradients through the closed loop, "
        "verified by plain Monte Carlo beside the paper's and the grid's best"
    )
    common_sections = COMMON_SECTIONS
    sections = {**SECTIONS, "detumbling": DetumblingSection, "bdot_synthesis": BdotSynthesisSection}
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        return kind_issues(self.name, sections) + synthesis_issues(sections)

    def size_estimate(self, cases) -> SizeEstimate:
        """The verification's (as the ``bdot`` kind's) plus the optimiser's lane-steps."""
        total = detumbling_size(cases)
        for case in cases:
            synthesis = case.study.bdot_synthesis
            bounds = synthesis.bounds
            interval = case.study.magnetometer.sample_interval_s
            bdot = case.study.control.bdot
            period = bounds.dt_measure_s[0] + bdot.dt_compute_s + bounds.dt_control_s[0] + bdot.dt_delay_s
            steps = bounds.dt_measure_s[0] / interval + bounds.dt_control_s[1] / synthesis.control_step_s + 10
            lanes = synthesis.bands * synthesis.realisations * (1 + len(synthesis.variables))
            evaluations = synthesis.optimiser.iterations + synthesis.screening ** len(synthesis.variables) + 1
            work = lanes * synthesis.window_s / period * steps * evaluations
            total += SizeEstimate(lane_steps=float(work))
        return total

    def run(self, cases, context: RunContext):
        from aerostab.study.kinds.bdot_synthesis_run import run_synthesis

        return run_synthesis(cases, context, self.name)

    def plot(self, results_dir):
        from aerostab.plotting.bdot_synthesis import plot_bdot_synthesis

        return [plot_bdot_synthesis(results_dir)]
