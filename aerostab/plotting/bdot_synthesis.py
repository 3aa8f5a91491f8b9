"""Figure of a ``bdot_synthesis`` results folder: the optimiser's estimate against iteration, the synthesised
cyclogram per rate beside the paper's and the grid's best, and the verified damping times beside theirs."""

import json
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.results import read_table


def _rate_colours(cases):
    from matplotlib import colormaps

    colours = colormaps["viridis"](np.linspace(0.0, 0.85, max(len(cases), 1)))
    return {case["label"]: colours[i] for i, case in enumerate(cases)}


def plot_bdot_synthesis(results_dir, file_name: str = "bdot_synthesis.png") -> Path:
    """Draw ``bdot_synthesis.png`` from ``summary.json`` and ``synthesis_history.csv``."""
    results_dir = Path(results_dir)
    summary = json.loads((results_dir / "summary.json").read_text(encoding="utf-8"))
    history = read_table(results_dir / "synthesis_history.csv")
    cases = summary["cases"]
    colour = _rate_colours(cases)
    figure = Figure(figsize=(15.0, 4.8), layout="constrained")
    FigureCanvasAgg(figure)
    progress, plane, times = figure.subplots(1, 3)

    for case in cases:
        rows = history["label"] == case["label"]
        progress.plot(
            history["iteration"][rows],
            history["objective_s"][rows],
            "o-",
            color=colour[case["label"]],
            label=f"ω0 = {case['omega0_deg_s']:g} °/s",
        )
    progress.set_xlabel("iteration")
    progress.set_ylabel("estimated damping time t̂_d [s]")
    progress.set_yscale("log")
    progress.set_title("Objective: damping time from the band decelerations")
    progress.legend(fontsize="small")

    for case in cases:
        c = colour[case["label"]]
        rows = history["label"] == case["label"]
        plane.plot(history["dt_measure_s"][rows], history["dt_control_s"][rows], "-", color=c, alpha=0.5, lw=1)
        s = case["synthesised"]
        plane.plot(
            s["dt_measure_s"], s["dt_control_s"], "o", ms=9, color=c, label=f"synthesised, {case['omega0_deg_s']:g} °/s"
        )
        if case["paper"]:
            p = case["paper"]
            plane.plot(p["dt_measure_s"], p["dt_control_s"], "s", ms=11, mfc="none", mew=2, color=c)
        if case["grid_best"]:
            g = case["grid_best"]
            plane.plot(g["dt_measure_s"], g["dt_control_s"], "x", ms=11, mew=2, color=c)
    plane.plot([], [], "s", mfc="none", mew=2, color="0.3", label="the paper's")
    plane.plot([], [], "x", mew=2, color="0.3", label="the grid's best")
    plane.plot([], [], "-", color="0.3", alpha=0.5, label="optimiser's path")
    plane.set_xlabel("measurement interval Δm [s]")
    plane.set_ylabel("control interval Δctr [s]")
    plane.set_title("Cyclogram (Δm, Δctr) per initial rate")
    plane.legend(fontsize="small")

    rates = np.array([case["omega0_deg_s"] for case in cases])
    offset = 0.03 * (np.ptp(rates) if rates.size > 1 else max(rates[0], 1.0))

    def bar(x, median, low, high, **style):
        if median is None:
            return
        low = median if low is None else low
        high = median if high is None else high
        times.errorbar([x], [median], yerr=[[median - low], [high - median]], capsize=4, **style)

    for i, case in enumerate(cases):
        v = case["verification"]
        labels = i == 0
        bar(
            rates[i] - offset,
            v["damping_time_s"],
            v["damping_time_s_q05"],
            v["damping_time_s_q95"],
            fmt="o",
            color="C0",
            label="synthesised (median, 5–95 %)" if labels else None,
        )
        if case["grid_best"]:
            g = case["grid_best"]
            bar(
                rates[i],
                g["damping_time_s"],
                g["damping_q05_s"],
                g["damping_q95_s"],
                fmt="x",
                color="C1",
                label="the grid's best" if labels else None,
            )
        if case["paper"]:
            low, high = case["paper"]["damping_time_s"]
            times.plot(
                [rates[i] + offset] * 2,
                [low, high],
                "-",
                lw=5,
                color="C2",
                alpha=0.6,
                label="the paper's range" if labels else None,
            )
    times.set_xlabel("initial rate ω0 [°/s]")
    times.set_ylabel("damping time [s]")
    times.set_title(f"Verified by Monte Carlo: |ω| below {summary['rate_threshold_deg_s']:g} °/s")
    times.legend(fontsize="small")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
