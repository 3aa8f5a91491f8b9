"""Study kind ``resonance_map``: the resonance regions measured by Monte Carlo in the (H, ω_x) plane
(``docs/models.md#resonances``; the paper's (17), (19)–(21), Figs. 4, 5).

For each roll rate ω_x of ``resonance_map.roll_rates_deg_s`` (about body x, relative to
``initial.rates.frame``), ``montecarlo.realisations`` tip-offs with a random transverse rate
(``initial.rates``: ``rayleigh`` or ``uniform``, its ``roll_deg_s`` replaced by the grid) descend
for ``simulation.horizon_s`` on the decaying orbit. Realisation ``i`` draws the same transverse
rate at every roll rate (common random numbers: the map's rows differ by the roll rate only).

Of each realisation only the envelope is kept (:mod:`aerostab.montecarlo.envelopes`): the largest
α over each window of ``resonance_map.window_s`` and the altitude at the window's end. From it:

- **exceeds α\\***: the envelope exceeds ``resonance_map.alpha_star_deg`` in some window; its
  altitude is the start of the first such window;
- **jumps**: a window's envelope exceeds that ``resonance_map.window_orbits`` orbits earlier by more
  than ``resonance_map.threshold_deg`` (:func:`aerostab.resonance_detection.first_envelope_jump`, the
  windowed form of the resonance kind's rule); the jump altitude is the start of the first such window.

Per roll rate: both fractions with their 95 % Clopper–Pearson intervals, the 5/50/95 % quantiles of
the jump altitudes, and where the roll rate meets each critical curve (19)–(21) (closed form,
circular flow) over the band descended. Over the grid: the largest roll rate that stays clear of
resonance (it and every smaller grid rate jump in at most ``resonance_map.clear_fraction`` of the
realisations above ``resonance_map.clear_down_to_km``), beside the closed form's bound (the
smallest critical rate at the start altitude: a smaller roll rate meets no curve during the descent).

Each (roll rate, chunk of realisations) is kept in the checkpoint folder as it finishes, so
``--resume`` continues an interrupted map. The chunks run on ``--cluster`` when given, up to four
roll rates at once (:mod:`aerostab.study.kinds.resonance_map_run`), with the bits of one process.
"""

import math
import sys

import numpy as np
from tqdm import tqdm

from aerostab.study.errors import format_value
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.values import finite_or_none
from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import MAX_RATE_DEG_S, Section, ValuesOrRange, grid_size, grid_values, option

OUTPUTS_DOC = """\
- `resonance_map.csv`: one row per (case and) roll rate: `roll_rate_deg_s, realisations, failed,
  exceed_fraction, exceed_ci_low, exceed_ci_high, jump_fraction, jump_ci_low, jump_ci_high,
  jump_altitude_p05_km, jump_altitude_p50_km, jump_altitude_p95_km` and `critical_altitude_<relation>_km`
  (the highest altitude in the band where the roll rate meets that critical curve; NaN where it does
  not), and `label` first with several cases.
- `resonance_map_realisations.csv`: one row per realisation: `label, roll_rate_deg_s, index,
  initial_wy_deg_s, initial_wz_deg_s, envelope_max_deg, exceed_altitude_km, jump_altitude_km,
  final_altitude_km, failed` (altitudes NaN where it does not happen).
- `resonance_map_curves.csv`: the critical curves (19)–(21) over the band: `label, altitude_km,
  relation, omega_xkr_deg_s`.
- `resonance_map.png`: the fraction of realisations that have jumped by each altitude, in the (H, ω_x)
  plane, over the critical curves, with the median jump altitudes; beside it the jump and exceedance
  fractions against the roll rate.
- `summary.json`: `cases`: per case `{label, alpha_star_deg, threshold_deg, window_orbits,
  realisations_per_roll_rate, window_s, start_altitude_km, final_altitude_km (median),
  largest_clear_roll_rate_deg_s, clear_fraction, clear_down_to_km, closed_form_clear_below_deg_s,
  roll_rates: [{roll_rate_deg_s, exceed_fraction, exceed_ci, jump_fraction, jump_ci,
  jump_fraction_above_clear_km, jump_altitude_km: {p05, p50, p95}, critical_altitudes_km,
  failed}]}`,
  `realisation_days` (simulated, all cases).
"""

#: Realisations integrated together by default (whole vector registers on every device).
DEFAULT_CHUNK = 256

#: Format of the map's checkpoint manifest (bump when the chunk files change).
CHECKPOINT_FORMAT = "aerostab-resonance-map-checkpoint/1"


class ResonanceMapSection(Section):
    """The roll-rate grid of the resonance map and how a realisation's envelope is judged."""

    roll_rates_deg_s: ValuesOrRange = option(
        default_factory=lambda: {"min": 0.1, "max": 1.9, "step": 0.2},
        description="Initial roll rates ω_x: a list, or an evenly spaced grid {min, max, step}.",
        type_text="list or {min, max, step}",
        range_text=f"each in [0, {format_value(MAX_RATE_DEG_S)}]",
        default_text="`{min: 0.1, max: 1.9, step: 0.2}`",
    )
    alpha_star_deg: float = option(
        90.0, gt=0, lt=180, description="A realisation whose envelope exceeds α* in the descent counts as lost."
    )
    window_s: float = option(
        600.0, gt=0, le=86400, description="The envelope is the largest α over windows of this length."
    )
    threshold_deg: float = option(20.0, gt=0, le=180, description="A jump raises the envelope by more than this ...")
    window_orbits: float = option(3.0, gt=0, le=100, description="... within this many orbits.")
    clear_fraction: float = option(
        0.0, ge=0, lt=1, description="A roll rate is clear of resonance when at most this fraction of it jumps ..."
    )
    clear_down_to_km: float | None = option(
        None,
        gt=0,
        description="... above this altitude (none: anywhere in the descent).",
        default_text="none",
    )
    altitude_step_km: float = option(
        0.1, gt=0, le=10, description="Step of the altitude grid on which the critical curves (19)–(21) are met."
    )


class ResonanceMapKind(StudyKind):
    name = "resonance_map"
    description = "resonance regions by Monte Carlo: jumps of α in a descent over a grid of roll rates (17), (19)–(21)"
    sections = {"resonance_map": ResonanceMapSection}
    common_sections = ("spacecraft", "orbit", "environment", "initial", "simulation", "montecarlo")
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        issues = []
        initial = sections.get("initial")
        if initial is not None:
            rates = initial.rates
            if rates.law not in ("rayleigh", "uniform"):
                issues.append(
                    (
                        "initial.rates.law",
                        "the resonance map draws the transverse rate at each roll rate: needs rayleigh or uniform, "
                        f"got {format_value(rates.law)}",
                    )
                )
            elif rates.roll_deg_s != 0.0:
                issues.append(
                    (
                        "initial.rates.roll_deg_s",
                        "the roll rates are resonance_map.roll_rates_deg_s: leave it out, got "
                        f"{format_value(rates.roll_deg_s)}",
                    )
                )
        section = sections.get("resonance_map")
        if section is not None:
            rolls = grid_values(section.roll_rates_deg_s)
            if np.any(rolls < 0.0) or np.any(rolls > MAX_RATE_DEG_S):
                issues.append(
                    (
                        "resonance_map.roll_rates_deg_s",
                        f"each must be in [0, {format_value(MAX_RATE_DEG_S)}], got {format_value(rolls.tolist())}",
                    )
                )
            simulation = sections.get("simulation")
            if simulation is not None and section.window_s > simulation.horizon_s:
                issues.append(
                    (
                        "resonance_map.window_s",
                        f"must be at most simulation.horizon_s = {format_value(simulation.horizon_s)}, "
                        f"got {format_value(section.window_s)}",
                    )
                )
        return issues

    def size_estimate(self, cases) -> SizeEstimate:
        """Lane-steps of every realisation at every roll rate; memory: the envelopes of one case."""
        total = SizeEstimate(
            drivers={"work": "montecarlo.realisations", "memory": "montecarlo.realisations", "rows": "montecarlo"}
        )
        for case in cases:
            study = case.study
            n = study.montecarlo.realisations * grid_size(study.resonance_map.roll_rates_deg_s)
            windows = math.ceil(study.simulation.horizon_s / study.resonance_map.window_s)
            total += SizeEstimate(
                lane_steps=float(n) * study.simulation.horizon_s / study.simulation.step_s,
                memory_bytes=float(n) * windows * 16,  # α max and altitude per window (envelopes.WINDOW_BYTES)
                table_rows=float(n),
            )
        return total

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.study.kinds.resonance_map_run import check_map_resumable, run_map_case

        check_map_resumable(cases, context)
        show = sys.stderr.isatty() if context.progress is None else bool(context.progress)
        total = sum(_chunk_count(case.study) for case in cases)
        with tqdm(total=total, desc="resonance map", unit="chunk", file=sys.stderr, disable=not show) as bar:
            runs = [run_map_case(case, index, context, bar) for index, case in enumerate(cases)]
        return _outputs(cases, runs)

    def plot(self, results_dir):
        from aerostab.plotting.resonance_map import plot_resonance_map

        return [plot_resonance_map(results_dir)]


def chunk_size(study) -> int:
    """Realisations per chunk: ``montecarlo.chunk_size``, or at most :data:`DEFAULT_CHUNK`."""
    return int(study.montecarlo.chunk_size or min(DEFAULT_CHUNK, study.montecarlo.realisations))


def _chunk_count(study) -> int:
    return grid_size(study.resonance_map.roll_rates_deg_s) * math.ceil(
        study.montecarlo.realisations / chunk_size(study)
    )


def _outputs(cases, runs) -> KindOutputs:
    several = len(runs) > 1
    rows, realisations, curves, entries = [], [], [], []
    for case, run in zip(cases, runs, strict=True):
        entries.append(run["summary"])
        for row in run["rows"]:
            rows.append({"label": case.label, **row} if several else row)
        realisations.append(run["realisations"])
        curves.append(run["curves"])

    def table(dicts):
        return {key: np.array([d[key] for d in dicts]) for key in dicts[0]}

    realisations_table = {
        key: np.concatenate([np.asarray(part[key]) for part in realisations]) for key in realisations[0]
    }
    curves_table = {key: np.concatenate([np.asarray(part[key]) for part in curves]) for key in curves[0]}
    days = sum(
        case.study.montecarlo.realisations
        * grid_size(case.study.resonance_map.roll_rates_deg_s)
        * case.study.simulation.horizon_s
        / 86400.0
        for case in cases
    )
    return KindOutputs(
        summary=dict(n_cases=len(entries), cases=entries, realisation_days=finite_or_none(days)),
        tables={
            "resonance_map.csv": table(rows),
            "resonance_map_realisations.csv": realisations_table,
            "resonance_map_curves.csv": curves_table,
        },
        seeds={case.label: int(case.study.montecarlo.seed) for case in cases},
    )
