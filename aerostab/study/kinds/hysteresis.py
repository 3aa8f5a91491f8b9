"""Study kind ``hysteresis``: rods, alone or beside B-dot (docs/models.md#magnetic-control; paper Figs. 13, 14).

The cases run exactly as those of ``bdot`` (:mod:`aerostab.study.kinds.magnetic`): the rods are
the torque ``hysteresis_rods`` of ``environment.torques`` (configured in ``rods``), B-dot acts
when ``control.mode`` is ``bdot``. A study typically has the rods alone from a slow tumble
(``control.mode: none``, 0.5 °/s) and B-dot from 30 °/s with and without rods.

Besides the damping time, final rate and spin-up of ``bdot``, each case reports over the last
``detumbling.settling_window_s`` of the horizon:

- the **trim angle** (``trim_angle_deg``): the median angle of attack α there, the steady offset
  about which α swings. This is how we read the paper's Fig. 13 ("settles at a trim angle of about
  8°"): the level of the α(t) curve at the end, not its peaks;
- the **settling angle** (``settling_angle_deg``): the largest α there, the amplitude the
  aerodynamically stabilised satellite settles to (what the Monte Carlo kinds bound);
- the **residual rate** (``residual_rate_deg_s``): the mean inertial |ω| there; a satellite that
  follows the flow still turns at the orbital rate, reported beside it as ``orbital_rate_deg_s``.

With several realisations each is the median over the realisations that did not fail.
"""

import math

import numpy as np

from aerostab.study.errors import format_value
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.magnetic.checks import detumbling_size, kind_issues
from aerostab.study.kinds.magnetic.sections import COMMON_SECTIONS, SECTIONS, HysteresisDetumblingSection
from aerostab.study.kinds.values import finite_or_none, nan_if_none

OUTPUTS_DOC = """\
- `summary.json`: `rate_threshold_deg_s`, `damped_cases` and `spun_up_cases` (counts),
  `cases`: a list of `{label, omega0_deg_s, control, rods,
  damping_time_s, final_rate_deg_s, spun_up, trim_angle_deg, settling_angle_deg, residual_rate_deg_s,
  orbital_rate_deg_s, final_alpha_deg, settling_window_s}` and the other keys of a `bdot` case
  (`dt_measure_s, dt_control_s, realisations, failed, …`). Over the last `detumbling.settling_window_s`:
  `trim_angle_deg` the median α (the steady offset, as the paper reads Fig. 13), `settling_angle_deg`
  the largest α, `residual_rate_deg_s` the mean inertial |ω| (compare `orbital_rate_deg_s`, the rate
  of a satellite that follows the flow).
- `hysteresis_cases.csv`: one row per case: `case_index, label, control, rods, omega0_deg_s,
  damping_time_s, final_rate_deg_s, trim_angle_deg, settling_angle_deg, residual_rate_deg_s,
  orbital_rate_deg_s, final_alpha_deg, spun_up, settling_window_s, realisations, failed` (`case_index`: the
  case's index in the study).
- `detumbling_cases.csv`, `detumbling.csv` (rows keyed by `case_index`), `samples.npz`: as for `bdot`.
- `hysteresis.png`: |ω|(t) (log scale, the threshold and the orbital rate dashed) and α(t), one
  line per case, the settling window shaded, the trim angle dotted.
"""


def orbital_rate_deg_s(orbit) -> float:
    """ω_orb = sqrt(μ/(R_E + H)³) [°/s] of the case's circular orbit (docs/models.md#orbit-and-atmosphere)."""
    radius_m = orbit.earth_radius_km * 1e3 + orbit.altitude_km * 1e3
    return math.degrees(math.sqrt(orbit.mu_m3_s2 / radius_m**3))


def settling(run, window_s: float) -> dict:
    """Trim angle (median α), settling angle (max α) and residual rate (mean |ω|) over the last
    ``window_s`` of the records, each the median over the realisations that did not fail."""
    ok = ~run.failed
    if not ok.any():
        return dict(trim_angle_deg=None, settling_angle_deg=None, residual_rate_deg_s=None, final_alpha_deg=None)
    window = run.time_s >= run.time_s[-1] - window_s
    return dict(
        trim_angle_deg=finite_or_none(np.median(np.median(run.alpha_deg[ok][:, window], axis=1))),
        settling_angle_deg=finite_or_none(np.median(np.max(run.alpha_deg[ok][:, window], axis=1))),
        residual_rate_deg_s=finite_or_none(np.median(np.mean(run.rate_deg_s[ok][:, window], axis=1))),
        final_alpha_deg=finite_or_none(np.median(run.alpha_deg[ok, -1])),
    )


HYSTERESIS_COLUMNS = (
    "omega0_deg_s",
    "damping_time_s",
    "final_rate_deg_s",
    "trim_angle_deg",
    "settling_angle_deg",
    "residual_rate_deg_s",
    "orbital_rate_deg_s",
    "final_alpha_deg",
)


class HysteresisKind(StudyKind):
    name = "hysteresis"
    description = (
        "hysteresis rods alone or beside B-dot: |ω|(t) and α(t), damping time, trim and settling angles, residual rate"
    )
    common_sections = COMMON_SECTIONS
    sections = {**SECTIONS, "detumbling": HysteresisDetumblingSection}
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        issues = kind_issues(self.name, sections)
        detumbling, simulation = sections.get("detumbling"), sections.get("simulation")
        if detumbling is not None and simulation is not None and detumbling.settling_window_s > simulation.horizon_s:
            issues.append(
                (
                    "detumbling.settling_window_s",
                    f"must be at most simulation.horizon_s = {format_value(simulation.horizon_s)}, "
                    f"got {format_value(detumbling.settling_window_s)}",
                )
            )
        return issues

    def size_estimate(self, cases):
        return detumbling_size(cases)

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.study.kinds.magnetic.runner import run_detumbling_cases
        from aerostab.study.kinds.magnetic.tables import case_entry, detumbling_outputs

        runs = run_detumbling_cases(cases, context, self.name)
        entries = []
        for run in runs:
            window = run.study.detumbling.settling_window_s
            entry = case_entry(run)
            entry.update(settling(run, window))
            entry["orbital_rate_deg_s"] = orbital_rate_deg_s(run.study.orbit)
            entry["settling_window_s"] = window
            entries.append(entry)
        table = dict(
            case_index=np.arange(len(entries), dtype=np.int64),
            label=np.array([e["label"] for e in entries], dtype=object),
        )
        table["control"] = np.array([e["control"] for e in entries], dtype=object)
        table["rods"] = np.array([e["rods"] for e in entries], dtype=bool)
        for name in HYSTERESIS_COLUMNS:
            table[name] = np.array([nan_if_none(e[name]) for e in entries], dtype=float)
        table["spun_up"] = np.array([e["spun_up"] for e in entries], dtype=bool)
        table["settling_window_s"] = np.array([e["settling_window_s"] for e in entries], dtype=float)
        table["realisations"] = np.array([e["realisations"] for e in entries])
        table["failed"] = np.array([e["failed"] for e in entries])
        return detumbling_outputs(cases, runs, entries, {"hysteresis_cases.csv": table})

    def plot(self, results_dir):
        from aerostab.plotting.detumbling import plot_hysteresis

        return [plot_hysteresis(results_dir)]
