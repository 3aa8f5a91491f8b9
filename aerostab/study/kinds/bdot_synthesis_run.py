"""The run of the ``bdot_synthesis`` kind (:mod:`aerostab.study.kinds.bdot_synthesis`): per case the optimiser,
then the verification of every synthesised cyclogram through the ``bdot`` kind's runner, then the tables."""

import dataclasses
import itertools
import math
import sys

import numpy as np

from aerostab.montecarlo.statistics import quantile_order_statistics
from aerostab.study.kinds.base import KindOutputs
from aerostab.study.kinds.bdot_paper import PAPER_TABLE
from aerostab.study.kinds.values import finite_or_none, nan_if_none, settings_from_section
from aerostab.study.loader import ResolvedCase


def _optimise_case(case, progress_stream):
    """The synthesis of one case: its problem, the minimiser's result and its bookkeeping."""
    from aerostab.design.bounded import MinimiserSettings
    from aerostab.design.cyclogram import CyclogramProblem, SynthesisSettings, synthesise_cyclogram
    from aerostab.study.build import build_controller, build_magnetometer, build_model, build_tip_off
    from aerostab.study.kinds.bdot_synthesis import VARIABLES

    study = case.study
    synthesis, bdot = study.bdot_synthesis, study.control.bdot
    bounds = synthesis.bounds
    lower = [bounds.dt_measure_s[0], bounds.dt_control_s[0], math.log10(bounds.gain[0])]
    upper = [bounds.dt_measure_s[1], bounds.dt_control_s[1], math.log10(bounds.gain[1])]
    settings = settings_from_section(
        SynthesisSettings,
        synthesis,
        horizon_s=study.simulation.horizon_s,
        threshold_deg_s=study.detumbling.rate_threshold_deg_s,
    )
    omega0 = float(study.initial.rates.magnitude_deg_s)
    problem = CyclogramProblem(
        build_model(study),
        build_magnetometer(study.magnetometer),
        build_controller(study.control),
        build_tip_off(study.initial),
        omega0,
        bdot.dt_compute_s,
        bdot.dt_delay_s,
        lower,
        upper,
        settings,
    )
    minimiser = settings_from_section(MinimiserSettings, synthesis.optimiser)
    start = np.array([bdot.dt_measure_s, bdot.dt_control_s, math.log10(bdot.gain)])
    free = tuple(VARIABLES[name] for name in synthesis.variables)
    screened = _screen(problem, start, free, synthesis.screening, lower, upper)
    start = min(screened, key=lambda point: point[1])[0].copy()

    def progress(record):
        if progress_stream is not None:
            values = ", ".join(f"{key} = {value:.4g}" for key, value in zip(free, record.values, strict=True))
            print(
                f"{case.label}: iteration {record.iteration}: t̂_d = {record.objective:.0f} s at {values}",
                file=progress_stream,
                flush=True,
            )

    result = synthesise_cyclogram(problem, start, minimiser, progress, free)
    synthesised = np.array(start, dtype=float)  # a copy: start is a screened point
    synthesised[[list(VARIABLES.values()).index(key) for key in free]] = result.values
    return dict(
        problem=problem, result=result, free=free, start=np.asarray(start), synthesised=synthesised, screened=screened
    )


def _screen(problem, start, free, cells: int, lower, upper) -> list[tuple[np.ndarray, float]]:
    """``(point, t̂_d)`` at ``start`` and at the centres of ``cells`` cells per free variable of the box."""
    from aerostab.study.kinds.bdot_synthesis import VARIABLES

    index = [list(VARIABLES.values()).index(key) for key in free]
    low, span = np.asarray(lower)[index], np.asarray(upper)[index] - np.asarray(lower)[index]
    points = [np.asarray(start, dtype=float)]
    if cells > 0:
        centres = (np.arange(cells) + 0.5) / cells
        for u in itertools.product(centres, repeat=len(index)):
            point = np.asarray(start, dtype=float).copy()
            point[index] = low + np.asarray(u) * span
            points.append(point)
    return [(point, problem.evaluate(point, free).damping_time_s) for point in points]


def _verification_case(case, synthesised) -> ResolvedCase:
    """The case with ``control.bdot`` at the synthesised cyclogram (what the ``bdot`` kind runs)."""
    study = case.study
    bdot = study.control.bdot.model_copy(
        update=dict(
            dt_measure_s=float(synthesised[0]), dt_control_s=float(synthesised[1]), gain=float(10.0 ** synthesised[2])
        )
    )
    control = study.control.model_copy(update=dict(bdot=bdot))
    return ResolvedCase(label=case.label, study=study.model_copy(update=dict(control=control)))


def median_interval(damping_time_s, failed) -> tuple[float, float]:
    """A distribution-free 95 % interval of the median damping time (never-damped as +∞) [s]."""
    values = np.sort(np.where(np.isnan(damping_time_s), np.inf, damping_time_s)[~np.asarray(failed, dtype=bool)])
    if values.size == 0:
        return (math.nan, math.nan)
    r, s = quantile_order_statistics(values.size, 0.5, 0.95)
    return (float(values[r - 1]) if r >= 1 else -math.inf, float(values[s - 1]) if s <= values.size else math.inf)


def verdict(interval, grid_median) -> str | None:
    """``beats`` / ``matches`` / ``worse`` of the interval of our median against the grid's median."""
    if grid_median is None:
        return None
    low, high = interval
    if high < grid_median:
        return "beats"
    return "worse" if low > grid_median else "matches"


def _entry(case, optimised, run, entry) -> dict:
    """The summary entry of one case."""
    study = case.study
    result, problem = optimised["result"], optimised["problem"]
    omega0 = float(study.initial.rates.magnitude_deg_s)
    start, synthesised = optimised["start"], optimised["synthesised"]
    interval = median_interval(run.damping_time_s, run.failed)
    paper = PAPER_TABLE.get(omega0)
    grid = study.bdot_synthesis.grid_best
    verification_s = float(run.rate_deg_s.shape[0] * study.simulation.horizon_s)
    evaluations = result.iterations + len(optimised["screened"])
    optimiser_s = float(evaluations * problem.simulated_seconds_per_evaluation)
    grid_s = float(grid.cells * grid.realisations * grid.horizon_s) if grid is not None else None
    quantiles = entry["damping_time_s_quantiles"]

    def cyclogram(values):
        return dict(dt_measure_s=float(values[0]), dt_control_s=float(values[1]), gain=float(10.0 ** values[2]))

    return dict(
        label=case.label,
        omega0_deg_s=omega0,
        variables=list(study.bdot_synthesis.variables),
        start=cyclogram(start),
        synthesised=cyclogram(synthesised),
        objective_start_s=float(result.history[0].objective),
        objective_best_s=float(result.objective),
        status=result.status,
        message=result.message,
        iterations=result.iterations,
        screening=[dict(**cyclogram(point), objective_s=float(value)) for point, value in optimised["screened"]],
        band_edges_deg_s=problem.edges.tolist(),
        verification=dict(
            realisations=int(run.rate_deg_s.shape[0]),
            seed=int(study.montecarlo.seed),
            horizon_s=float(study.simulation.horizon_s),
            damping_time_s=entry["damping_time_s"],
            damping_time_s_q05=quantiles["0.05"],
            damping_time_s_q95=quantiles["0.95"],
            median_ci_s=[finite_or_none(x) for x in interval],
            damped_fraction=entry["damped_fraction"],
            spun_up_fraction=entry["spun_up_fraction"],
            failed=entry["failed"],
        ),
        paper=None
        if paper is None
        else dict(dt_measure_s=paper[0][0], dt_control_s=paper[0][1], damping_time_s=list(paper[1])),
        grid_best=None if grid is None else grid.model_dump(mode="json"),
        verdict=verdict(interval, None if grid is None else grid.damping_time_s),
        simulated_s=dict(optimiser=optimiser_s, verification=verification_s, grid=grid_s),
        wall_time_s=float(result.wall_time_s),
    )


def run_synthesis(cases, context, kind_name: str) -> KindOutputs:
    """Optimise every case, verify the synthesised cyclograms together, write the tables (module notes)."""
    from aerostab.study.kinds.magnetic.runner import run_detumbling_cases
    from aerostab.study.kinds.magnetic.tables import case_entry, cases_table, samples, time_series_table

    show = sys.stderr.isatty() if context.progress is None else bool(context.progress)
    optimised = [_optimise_case(case, sys.stderr if show else None) for case in cases]
    verification = [_verification_case(case, o["synthesised"]) for case, o in zip(cases, optimised, strict=True)]
    # the verification is the bdot kind's run, without checkpoints (the optimiser's result is not kept either)
    runs = run_detumbling_cases(verification, dataclasses.replace(context, checkpoint_dir=None), kind_name)
    bdot_entries = [case_entry(run) for run in runs]
    entries = [_entry(case, o, run, e) for case, o, run, e in zip(cases, optimised, runs, bdot_entries, strict=True)]
    (context.out_dir / "synthesis.md").write_text(synthesis_markdown(entries), encoding="utf-8")
    sampled = samples(runs)
    totals = {key: sum(e["simulated_s"][key] or 0.0 for e in entries) for key in ("optimiser", "verification", "grid")}
    return KindOutputs(
        summary=dict(
            n_cases=len(entries),
            rate_threshold_deg_s=cases[0].study.detumbling.rate_threshold_deg_s,
            cases=entries,
            simulated_s=totals,
        ),
        tables={
            "synthesis.csv": synthesis_table(entries),
            "synthesis_history.csv": history_table(cases, optimised),
            "synthesis_bands.csv": bands_table(cases, optimised),
            "verification_cases.csv": cases_table(bdot_entries),
            "verification.csv": time_series_table(runs),
        },
        arrays=dict(sampled),
        npz={"samples.npz": sampled},
        seeds={
            case.label: dict(
                optimiser=int(case.study.bdot_synthesis.seed), verification=int(case.study.montecarlo.seed)
            )
            for case in cases
        },
    )


# --------------------------------------------------------------------------------------------
# Tables


def synthesis_table(entries) -> dict[str, np.ndarray]:
    """Columns of synthesis.csv (one row per case)."""

    def column(get, dtype=float):
        return np.array([get(e) for e in entries], dtype=dtype)

    def grid(name):
        return column(lambda e: nan_if_none(e["grid_best"][name]) if e["grid_best"] else math.nan)

    def paper(index):
        return column(lambda e: e["paper"]["damping_time_s"][index] if e["paper"] else math.nan)

    verification = lambda e, name: nan_if_none(e["verification"][name])  # noqa: E731
    table = dict(label=column(lambda e: e["label"], object), omega0_deg_s=column(lambda e: e["omega0_deg_s"]))
    for which in ("start", "synthesised"):
        for name in ("dt_measure_s", "dt_control_s", "gain"):
            table[f"{which}_{name}"] = column(lambda e, w=which, n=name: e[w][n])
    table["objective_start_s"] = column(lambda e: e["objective_start_s"])
    table["objective_best_s"] = column(lambda e: e["objective_best_s"])
    table["iterations"] = column(lambda e: e["iterations"], int)
    table["status"] = column(lambda e: e["status"], object)
    table["damping_time_s"] = column(lambda e: verification(e, "damping_time_s"))
    table["damping_q05_s"] = column(lambda e: verification(e, "damping_time_s_q05"))
    table["damping_q95_s"] = column(lambda e: verification(e, "damping_time_s_q95"))
    table["median_ci_low_s"] = column(lambda e: nan_if_none(e["verification"]["median_ci_s"][0]))
    table["median_ci_high_s"] = column(lambda e: nan_if_none(e["verification"]["median_ci_s"][1]))
    table["damped_fraction"] = column(lambda e: verification(e, "damped_fraction"))
    table["spun_up_fraction"] = column(lambda e: verification(e, "spun_up_fraction"))
    table["paper_dt_measure_s"] = column(lambda e: e["paper"]["dt_measure_s"] if e["paper"] else math.nan)
    table["paper_dt_control_s"] = column(lambda e: e["paper"]["dt_control_s"] if e["paper"] else math.nan)
    table["paper_low_s"], table["paper_high_s"] = paper(0), paper(1)
    table["grid_dt_measure_s"], table["grid_dt_control_s"] = grid("dt_measure_s"), grid("dt_control_s")
    table["grid_damping_time_s"] = grid("damping_time_s")
    table["grid_q05_s"], table["grid_q95_s"] = grid("damping_q05_s"), grid("damping_q95_s")
    table["verdict"] = column(lambda e: e["verdict"] or "", object)
    for key in ("optimiser", "verification", "grid"):
        table[f"{key}_simulated_s"] = column(lambda e, k=key: nan_if_none(e["simulated_s"][k]))
    return table


def history_table(cases, optimised) -> dict[str, np.ndarray]:
    """Columns of synthesis_history.csv (one row per case and iteration; the gain in A·m²·s/T)."""
    from aerostab.study.kinds.bdot_synthesis import VARIABLES

    rows = []
    for case, o in zip(cases, optimised, strict=True):
        names = {value: key for key, value in VARIABLES.items()}
        index = [list(VARIABLES.values()).index(key) for key in o["free"]]
        for record in o["result"].history:
            full = o["start"].copy()
            full[index] = record.values
            row = dict(label=case.label, iteration=record.iteration, dt_measure_s=full[0], dt_control_s=full[1])
            row.update(gain=10.0 ** full[2], objective_s=record.objective)
            for name in VARIABLES:
                key = VARIABLES[name]
                row[f"d_objective_d_{name}"] = record.gradient[o["free"].index(key)] if key in o["free"] else math.nan
            row.update(held=" ".join(names[key] for key in record.held), wall_time_s=record.wall_time_s)
            rows.append(row)
    return {
        key: np.array([row[key] for row in rows], dtype=object if key in ("label", "held") else None) for key in rows[0]
    }


def bands_table(cases, optimised) -> dict[str, np.ndarray]:
    """Columns of synthesis_bands.csv: the decelerations per rate band at the start and at the best point."""
    rows = []
    for case, o in zip(cases, optimised, strict=True):
        history, result, problem = o["result"].history, o["result"], o["problem"]
        start = history[0].details["decelerations_deg_s2"]
        best = history[result.best_iteration].details["decelerations_deg_s2"]
        for band in range(problem.nodes.size):
            rows.append(
                dict(
                    label=case.label,
                    band=band,
                    low_deg_s=problem.edges[band],
                    high_deg_s=problem.edges[band + 1],
                    node_deg_s=problem.nodes[band],
                    deceleration_start_deg_s2=start[band],
                    deceleration_best_deg_s2=best[band],
                )
            )
    return {key: np.array([row[key] for row in rows], dtype=object if key == "label" else None) for key in rows[0]}


def _time(value) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.0f}"


def synthesis_markdown(entries) -> str:
    """synthesis.md: per rate the synthesised cyclogram and its verified damping time beside the paper's and
    the grid's best."""
    lines = [
        "The B-dot cyclogram found by optimisation (gradients through the closed loop, optax) and verified by plain "
        "Monte Carlo (the full quantised, noisy sensor; independent seed): damping time median (5–95 %) [s], "
        "beside the paper's recommended cyclogram and range and the best cell of the grid.",
        "",
        "| ω0 [°/s] | synthesised (Δm, Δctr), k | verified [s] | 95 % interval of the median [s] | paper (Δm, Δctr) "
        "| paper [s] | grid best (Δm, Δctr) | grid best [s] | verdict | simulated [realisation-s]: optimiser + "
        "verification / grid |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        s, v = e["synthesised"], e["verification"]
        ours = f"{_time(v['damping_time_s'])} ({_time(v['damping_time_s_q05'])}–{_time(v['damping_time_s_q95'])})"
        interval = f"{_time(v['median_ci_s'][0])}–{_time(v['median_ci_s'][1])}"
        paper = e["paper"]
        paper_cells = (
            ["—", "—"]
            if paper is None
            else [
                f"{paper['dt_measure_s']:g} s, {paper['dt_control_s']:g} s",
                f"{paper['damping_time_s'][0]:.0f}–{paper['damping_time_s'][1]:.0f}",
            ]
        )
        grid = e["grid_best"]
        if grid is None:
            grid_cells = ["—", "—"]
        else:
            spread = ""
            if grid["damping_q05_s"] is not None and grid["damping_q95_s"] is not None:
                spread = f" ({grid['damping_q05_s']:.0f}–{grid['damping_q95_s']:.0f})"
            grid_cells = [
                f"{grid['dt_measure_s']:g} s, {grid['dt_control_s']:g} s",
                f"{grid['damping_time_s']:.0f}{spread}",
            ]
        used = e["simulated_s"]
        budget = f"{used['optimiser']:.3g} + {used['verification']:.3g} / " + (
            "—" if used["grid"] is None else f"{used['grid']:.3g}"
        )
        cells = [
            f"{e['omega0_deg_s']:g}",
            f"{s['dt_measure_s']:.2f} s, {s['dt_control_s']:.2f} s, {s['gain']:.3g}",
            ours,
            interval,
            *paper_cells,
            *grid_cells,
            e["verdict"] or "—",
            budget,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    sources = sorted({e["grid_best"]["source"] for e in entries if e["grid_best"] and e["grid_best"]["source"]})
    if sources:
        lines += ["", "Grid: " + "; ".join(sources) + "."]
    return "\n".join(lines) + "\n"
