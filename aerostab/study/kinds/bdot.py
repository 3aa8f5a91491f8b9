"""Study kind ``bdot``: B-dot detumbling (24), (25) on a cyclogram (docs/models.md#magnetic-control).

Per case (:mod:`aerostab.study.kinds.magnetic` for the sections and the runs):

1. the attitude model of the case with its geomagnetic field (``environment.magnetic_field``),
   the B-dot controller and cyclogram of ``control.bdot``, the magnetometer of ``magnetometer``;
2. :func:`aerostab.detumbling.simulate_detumbling` from the initial rates of ``initial.rates``
   (``law: tumbling`` gives |ω0| about a fixed or random body axis), ``montecarlo.realisations``
   realisations with their own tip-off and sensor-noise keys, over ``simulation.horizon_s``;
3. per realisation the damping time (|ω| stays below ``detumbling.rate_threshold_deg_s`` until the
   horizon), the final rate and whether the cyclogram spun the satellite up
   (:mod:`aerostab.control.metrics`).

Across the cases: the **damping-time table** over initial rate × (Δm, Δctr) and, per initial
rate, the **recommended cyclogram**: among the cases at that rate that damp within the horizon
and never spin up, the one with the shortest damping time (ties: the first in file order). A
sweep over ``initial.rates.magnitude_deg_s``, ``control.bdot.dt_measure_s`` and
``control.bdot.dt_control_s`` gives the paper's table; several realisations per case give the
distribution of the damping time (Monte Carlo over tip-off directions and sensor noise).
"""

import numpy as np

from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.bdot_paper import paper_comparison, paper_comparison_markdown, paper_range_s
from aerostab.study.kinds.magnetic.checks import detumbling_size, kind_issues
from aerostab.study.kinds.magnetic.sections import COMMON_SECTIONS, SECTIONS, DetumblingSection
from aerostab.study.kinds.values import nan_if_none

OUTPUTS_DOC = """\
- `summary.json`: `rate_threshold_deg_s`, `damped_cases` and `spun_up_cases` (counts),
  `cases`: a list of `{label, omega0_deg_s, dt_measure_s,
  dt_control_s, damping_time_s, final_rate_deg_s, spun_up}` (the keys of every case) and `control,
  rods, dt_compute_s, dt_delay_s, gain, realisations, failed, initial_rate_deg_s, max_rate_deg_s,
  spun_up_fraction, damped_fraction, damping_time_s_quantiles {"0.05", "0.25", "0.5", "0.75",
  "0.95"}}`; `recommended`: per initial rate `{omega0_deg_s, dt_measure_s, dt_control_s,
  damping_time_s, label}`, the fastest case that damps and never spins up (nulls if none does);
  `paper_comparison`: per initial rate of the paper's table that the study ran `{omega0_deg_s,
  paper: {dt_measure_s, dt_control_s, damping_time_s: [shortest, longest]},
  ours_at_paper_cyclogram, ours_recommended}` (each `{label, dt_measure_s, dt_control_s,
  damping_time_s, damping_time_s_q05, damping_time_s_q95, damped_fraction, spun_up}`, null when
  not run).
  `omega0_deg_s` is |ω0| as given (null for a random magnitude); `damping_time_s` is null when
  the rate does not stay below the threshold within the horizon; with several realisations it
  is their median (never-damped counted as +∞), `final_rate_deg_s` the median, `spun_up` true
  if any realisation spun up.
- `damping_table.csv`: one row per case: `omega0_deg_s, dt_measure_s, dt_control_s,
  damping_time_s, final_rate_deg_s, spun_up, recommended, paper_damping_min_s, paper_damping_max_s,
  label` (the paper's range where the case runs the paper's recommended cyclogram at a rate of its
  table, else NaN).
- `damping_table.md`: the same as a Markdown table, initial rates down, (Δm, Δctr) across
  (one row per case when other keys vary too), the recommended cyclogram per rate in bold; cells
  give the median and, with several realisations, the 5–95 % range; then the paper's table beside
  ours, row by row.
- `detumbling_cases.csv`: one row per case: `case_index` (its index in the study, 0, 1, …), `label`,
  the case's parameters (`omega0_deg_s, dt_measure_s, dt_compute_s, dt_control_s, dt_delay_s,
  gain, dipole_limit_A_m2, control, rods, realisations`) and the summary's numbers (quantiles as `damping_q05_s` …
  `damping_q95_s`).
- `detumbling.csv`: per case the per-cycle records at `simulation.output_step_s`: `case_index, t_s,
  rate_deg_s, rate_q05_deg_s, rate_q50_deg_s, rate_q95_deg_s, alpha_deg, alpha_q50_deg,
  kinetic_energy_J, dipole_x_A_m2, dipole_y_A_m2, dipole_z_A_m2` — `case_index` is the case's index (its
  label and parameters are in `detumbling_cases.csv`), then |ω| (inertial) of realisation 0 and
  its quantiles over the realisations, α, the kinetic energy and the dipole held in the cycle that
  starts there (realisation 0).
- `samples.npz`: `case_labels`, `damping_time_s`, `final_rate_deg_s`, `spun_up`, `failed` of shape
  [n_cases, n_realisations] and `initial_rates_deg_s` [n_cases, n_realisations, 3].
- `detumbling_rate.png`: |ω|(t) per case (one panel per initial rate when the study has
  several), the threshold dashed; the 5-95 % band over the realisations when there are several.
- `damping_table.png` (two or more initial rates): damping time against initial rate, one line
  per (Δm, Δctr), spin-up and not-damped cases marked.
- `damping_time_distribution.png` (cases with several realisations): empirical CDF of the
  damping time per case.
- `damping_calibration.png` (cases of one initial rate and cyclogram that differ in the dipole limit
  or the gain): the damping time (median, 5–95 %) against that parameter, one line per initial rate
  and cyclogram, the paper's range shaded where the cyclogram is the paper's.
"""


def _key(entry) -> tuple:
    return (entry["omega0_deg_s"], entry["dt_measure_s"], entry["dt_control_s"])


def recommended_cyclograms(entries: list[dict]) -> list[dict]:
    """Per initial rate (sorted; random-magnitude cases left out) the fastest case that damps without spin-up."""
    rates = sorted({e["omega0_deg_s"] for e in entries if e["omega0_deg_s"] is not None})
    result = []
    for rate in rates:
        good = [
            e
            for e in entries
            if e["omega0_deg_s"] == rate and not e["spun_up"] and e["damping_time_s"] is not None and e["failed"] == 0
        ]
        best = min(good, key=lambda e: e["damping_time_s"]) if good else None
        result.append(
            dict(
                omega0_deg_s=rate,
                dt_measure_s=best["dt_measure_s"] if best else None,
                dt_control_s=best["dt_control_s"] if best else None,
                damping_time_s=best["damping_time_s"] if best else None,
                label=best["label"] if best else None,
            )
        )
    return result


def damping_table(entries: list[dict], recommended: list[dict]) -> dict[str, np.ndarray]:
    """Columns of damping_table.csv (one row per case)."""
    chosen = {r["label"] for r in recommended if r["label"] is not None}
    return dict(
        omega0_deg_s=np.array([nan_if_none(e["omega0_deg_s"]) for e in entries], dtype=float),
        dt_measure_s=np.array([e["dt_measure_s"] for e in entries], dtype=float),
        dt_control_s=np.array([e["dt_control_s"] for e in entries], dtype=float),
        damping_time_s=np.array([nan_if_none(e["damping_time_s"]) for e in entries], dtype=float),
        final_rate_deg_s=np.array([nan_if_none(e["final_rate_deg_s"]) for e in entries], dtype=float),
        spun_up=np.array([e["spun_up"] for e in entries], dtype=bool),
        recommended=np.array([e["label"] in chosen for e in entries], dtype=bool),
        paper_damping_min_s=np.array([paper_range_s(e)[0] for e in entries], dtype=float),
        paper_damping_max_s=np.array([paper_range_s(e)[1] for e in entries], dtype=float),
        label=np.array([e["label"] for e in entries], dtype=object),
    )


def _number(value) -> str:
    return f"{value:g}"


def _cell(entry, chosen: set) -> str:
    if entry["failed"] == entry["realisations"]:
        text = "failed"
    elif entry["spun_up"]:
        text = "spin-up"
    elif entry["damping_time_s"] is None:
        text = "—"
    else:
        text = f"{entry['damping_time_s']:.0f}"
        quantiles = entry.get("damping_time_s_quantiles") or {}
        low, high = quantiles.get("0.05"), quantiles.get("0.95")
        if entry["realisations"] > 1 and low is not None:
            text += f" ({low:.0f}–{'∞' if high is None else f'{high:.0f}'})"
    return f"**{text}**" if entry["label"] in chosen else text


def _cyclograms_down(keys, entries, recommended, chosen) -> list[str]:
    """The pivot with (Δm, Δctr) down and the initial rates across (a grid with over twice as many cyclograms),
    the recommended cyclogram per rate in the last row."""
    rates = sorted({key[0] for key in keys})
    by_key = dict(zip(keys, entries, strict=True))
    header = ["Δm [s]", "Δctr [s]"] + [f"ω0 = {_number(rate)} °/s" for rate in rates]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for measure, control in sorted({key[1:] for key in keys}):
        cells = [_number(measure), _number(control)]
        for rate in rates:
            entry = by_key.get((rate, measure, control))
            cells.append(_cell(entry, chosen) if entry is not None else "")
        lines.append("| " + " | ".join(cells) + " |")
    best = {r["omega0_deg_s"]: r for r in recommended}
    cells = ["recommended", ""]
    for rate in rates:
        choice = best.get(rate)
        if choice is None or choice["label"] is None:
            cells.append("none")
        else:
            cells.append(f"({_number(choice['dt_measure_s'])} s, {_number(choice['dt_control_s'])} s)")
    lines.append("| " + " | ".join(cells) + " |")
    return lines


def damping_table_markdown(entries: list[dict], recommended: list[dict], threshold_deg_s: float, horizon_s) -> str:
    """damping_table.md: initial rates down, (Δm, Δctr) across (down with over twice as many cyclograms); one row per
    case when (rate, Δm, Δctr) does not name a case."""
    chosen = {r["label"] for r in recommended if r["label"] is not None}
    lines = [
        f"Damping time [s] of B-dot detumbling: the time after which |ω| stays below {threshold_deg_s:g} °/s "
        f"(horizon {horizon_s}). **Bold**: the recommended cyclogram at that initial rate (fastest without "
        "spin-up); `spin-up`: the cyclogram pumped energy in; `—`: not damped within the horizon.",
        "",
    ]
    keys = [_key(e) for e in entries]
    pivot = all(key[0] is not None for key in keys) and len(set(keys)) == len(keys)
    if pivot and len({key[1:] for key in keys}) > 2 * len({key[0] for key in keys}):
        lines.extend(_cyclograms_down(keys, entries, recommended, chosen))
    elif pivot:
        rates = sorted({key[0] for key in keys})
        cyclograms = sorted({key[1:] for key in keys})
        by_key = dict(zip(keys, entries, strict=True))
        header = ["ω0 [°/s]"] + [f"Δm = {_number(m)} s, Δctr = {_number(c)} s" for m, c in cyclograms]
        header.append("recommended (Δm, Δctr)")
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        best = {r["omega0_deg_s"]: r for r in recommended}
        for rate in rates:
            cells = [_number(rate)]
            for cyclogram in cyclograms:
                entry = by_key.get((rate, *cyclogram))
                cells.append(_cell(entry, chosen) if entry is not None else "")
            choice = best.get(rate)
            if choice is None or choice["label"] is None:
                cells.append("none")
            else:
                cells.append(f"{_number(choice['dt_measure_s'])} s, {_number(choice['dt_control_s'])} s")
            lines.append("| " + " | ".join(cells) + " |")
    else:
        lines.append("| case | ω0 [°/s] | Δm [s] | Δctr [s] | damping time [s] | final rate [°/s] |")
        lines.append("|---|---|---|---|---|---|")
        for entry in entries:
            omega0 = "random" if entry["omega0_deg_s"] is None else _number(entry["omega0_deg_s"])
            final = "" if entry["final_rate_deg_s"] is None else f"{entry['final_rate_deg_s']:.3g}"
            lines.append(
                f"| {entry['label']} | {omega0} | {_number(entry['dt_measure_s'])} | "
                f"{_number(entry['dt_control_s'])} | {_cell(entry, chosen)} | {final} |"
            )
    return "\n".join(lines) + "\n"


class BdotKind(StudyKind):
    name = "bdot"
    description = (
        "B-dot detumbling on a cyclogram: damping time per initial rate and (Δm, Δctr), spin-up, "
        "the recommended cyclogram, Monte Carlo over tip-off directions"
    )
    common_sections = COMMON_SECTIONS
    sections = {**SECTIONS, "detumbling": DetumblingSection}
    outputs_doc = OUTPUTS_DOC

    def check(self, sections):
        return kind_issues(self.name, sections)

    def size_estimate(self, cases):
        return detumbling_size(cases)

    def run(self, cases, context: RunContext) -> KindOutputs:
        from aerostab.study.kinds.magnetic.runner import run_detumbling_cases
        from aerostab.study.kinds.magnetic.tables import case_entry, detumbling_outputs

        runs = run_detumbling_cases(cases, context, self.name)
        entries = [case_entry(run) for run in runs]
        recommended = recommended_cyclograms(entries)
        threshold = cases[0].study.detumbling.rate_threshold_deg_s
        horizons = sorted({case.study.simulation.horizon_s for case in cases})
        horizon_text = f"{horizons[0]:g} s" if len(horizons) == 1 else f"{horizons[0]:g} to {horizons[-1]:g} s"
        comparison = paper_comparison(entries, recommended)
        markdown = damping_table_markdown(entries, recommended, threshold, horizon_text)
        markdown += paper_comparison_markdown(comparison)
        (context.out_dir / "damping_table.md").write_text(markdown, encoding="utf-8")
        tables = {"damping_table.csv": damping_table(entries, recommended)}
        return detumbling_outputs(cases, runs, entries, tables, recommended=recommended, paper_comparison=comparison)

    def plot(self, results_dir):
        from aerostab.plotting.bdot_calibration import plot_damping_calibration
        from aerostab.plotting.detumbling import (
            plot_damping_table,
            plot_damping_time_distribution,
            plot_detumbling_rate,
        )

        paths = [plot_detumbling_rate(results_dir)]
        for plot in (plot_damping_table, plot_damping_time_distribution, plot_damping_calibration):
            path = plot(results_dir)
            if path is not None:
                paths.append(path)
        return paths
