"""Figure of a ``design_optimisation`` results folder: the optimiser's path and the Monte Carlo certificate.

Panels, from the saved files only (``summary.json`` and the CSV tables):

- **path**: with two variables, the optimiser's iterates in their plane, over the boundary
  P = p* of the map (``design_boundary_map.csv``) when there is one; with one variable, its value
  against the iteration; with several cases that differ in altitude, the optimum against H with
  the planar-law value beside it;
- **certificate**: the verified probabilities (optimum, 5 % cheaper, planar-law design) with their
  Clopper–Pearson 95 % intervals against p*;
- **sensitivities** (mode sensitivities): the elasticities θ ∂P/∂θ, the gradient beside its
  central difference.
"""

import json
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.design.variables import VARIABLES
from aerostab.results import read_table

_DESIGN_NAMES = {
    "optimum": "optimum",
    "best": "best (infeasible)",
    "given": "given design",
    "tightness": "{fraction:.0%} cheaper",
    "analytic": "planar law {bound}",
}


def _label(key: str) -> str:
    return VARIABLES[key].label if key in VARIABLES else key


def _path_panel(axis, summary, history, boundary):
    cases = summary["cases"]
    keys = list(cases[0]["optimum"] or cases[0]["best"] or {})
    if len(keys) == 2:
        if boundary is not None:
            rows = boundary["label"] == cases[0]["label"]
            x, y = np.unique(boundary[keys[0]][rows]), np.unique(boundary[keys[1]][rows])
            p = boundary["probability"][rows].reshape(len(y), len(x))
            filled = axis.contourf(x, y, p, levels=np.linspace(0, 1, 11), cmap="Greys", alpha=0.45)
            axis.figure.colorbar(filled, ax=axis, label="P(α_max < α*) (grid, plain MC)")
            p_star = cases[0]["requirement"]["p_star"]
            axis.contour(x, y, p, levels=[p_star], colors="C3", linewidths=1.6)
            axis.plot([], [], color="C3", label=f"P = p* = {p_star:g} (grid)")
        for index, case in enumerate(cases):
            rows = history["label"] == case["label"]
            axis.plot(
                history[keys[0]][rows],
                history[keys[1]][rows],
                "o-",
                ms=3,
                color=f"C{index}",
                label=f"optimiser path {case['label']}" if len(cases) > 1 else "optimiser path",
            )
            design = case["optimum"] or case["best"]
            axis.plot(design[keys[0]], design[keys[1]], "*", ms=14, color=f"C{index}", mec="black")
            analytic = case.get("analytic_design")
            if analytic and analytic.get("values"):
                axis.plot(
                    analytic["values"][keys[0]],
                    analytic["values"][keys[1]],
                    "D",
                    ms=7,
                    mfc="none",
                    color="C2",
                    label=f"planar law {analytic['bound']}" if index == 0 else None,
                )
        axis.set_xlabel(_label(keys[0]))
        axis.set_ylabel(_label(keys[1]))
        axis.set_title("Design plane: the boundary and the optimiser's path")
    elif len(cases) > 1 and len({c["requirement"]["alpha_star_deg"] for c in cases}) == 1 and keys:
        key = next(iter(cases[0]["objective"]), keys[0])
        altitudes = [case["sensitivities"]["variables"].get("orbit.altitude_km", {}).get("value") for case in cases]
        x_values = [case["label"] for case in cases]
        x = np.arange(len(cases))
        mc = [(case["optimum"] or case["best"])[key] for case in cases]
        analytic = [(case.get("analytic_design") or {}).get("values", {}).get(key, np.nan) for case in cases]
        axis.plot(x, mc, "o-", label="spatial Monte Carlo (this engine)")
        axis.plot(x, analytic, "s--", label="planar law (22)/(23)")
        axis.set_xticks(x, x_values, rotation=20, ha="right")
        axis.set_ylabel(_label(key))
        axis.set_xlabel("case" if None in altitudes else "case (altitude)")
        axis.set_title("Optimum of each case against the planar law")
    else:
        for index, case in enumerate(cases):
            rows = history["label"] == case["label"]
            for key in keys:
                axis.plot(
                    history["iteration"][rows],
                    history[key][rows],
                    "o-",
                    ms=3,
                    color=f"C{index}",
                    label=f"{case['label']}: {VARIABLES[key].symbol}" if key in VARIABLES else key,
                )
        axis.set_xlabel("iteration")
        axis.set_ylabel(", ".join(_label(key) for key in keys))
        axis.set_title("The optimiser's iterates")
    axis.legend(fontsize=8, loc="best")


def _certificate_panel(axis, summary, verification):
    cases = summary["cases"]
    p_star = cases[0]["requirement"]["p_star"]
    names, centres, lows, highs, colours = [], [], [], [], []
    for index, case in enumerate(cases):
        rows = np.flatnonzero(verification["label"] == case["label"])
        for row in rows:
            design = str(verification["design"][row])
            name = _DESIGN_NAMES.get(design, design).format(
                fraction=(case.get("tightness") or {}).get("fraction", 0.05),
                bound=(case.get("analytic_design") or {}).get("bound", ""),
            )
            names.append(f"{case['label']}: {name}" if len(cases) > 1 else name)
            centres.append(verification["probability"][row])
            lows.append(verification["ci_low"][row])
            highs.append(verification["ci_high"][row])
            colours.append(f"C{index}")
    y = np.arange(len(names))
    centres, lows, highs = map(np.asarray, (centres, lows, highs))
    axis.errorbar(centres, y, xerr=[centres - lows, highs - centres], fmt="none", ecolor="black", capsize=3)
    axis.scatter(centres, y, c=colours, zorder=3)
    axis.axvline(p_star, color="C3", ls="--", label=f"p* = {p_star:g}")
    axis.set_yticks(y, names, fontsize=8)
    axis.invert_yaxis()
    axis.set_xlabel("P(α_max < α*), plain Monte Carlo, 95 % Clopper–Pearson interval")
    requirement = cases[0]["requirement"]
    axis.set_title(
        f"Certificate: α* = {requirement['alpha_star_deg']:g}°, horizon {requirement['horizon_orbits']:.2f} orbits"
    )
    axis.legend(fontsize=8, loc="lower left")


def _sensitivity_panel(axis, summary, sensitivities):
    label = summary["cases"][0]["label"]
    rows = sensitivities["label"] == label
    variables = [str(v) for v in sensitivities["variable"][rows]]
    elasticity = sensitivities["elasticity"][rows]
    fd = sensitivities["fd_dP_per_unit"][rows] * sensitivities["value"][rows]
    y = np.arange(len(variables))
    axis.barh(y - 0.2, elasticity, height=0.4, label="forward-mode gradient")
    axis.barh(y + 0.2, fd, height=0.4, label="central difference (same realisations)")
    axis.set_yticks(y, [_label(v) for v in variables], fontsize=8)
    axis.axvline(0.0, color="black", lw=0.8)
    axis.set_xlabel("elasticity θ·∂P/∂θ (change of P per 100 % change of θ)")
    axis.set_title("Which parameter buys the most margin")
    axis.legend(fontsize=8)


def plot_design_optimisation(results_dir, file_name: str = "design_optimisation.png") -> Path:
    """Draw ``design_optimisation.png`` from the folder's ``summary.json`` and CSV tables."""
    results_dir = Path(results_dir)
    summary = json.loads((results_dir / "summary.json").read_text(encoding="utf-8"))
    verification = read_table(results_dir / "design_verification.csv", text_columns=("label", "design"))
    sensitivities = read_table(results_dir / "design_sensitivities.csv", text_columns=("label", "variable"))
    history_path, map_path = results_dir / "design_history.csv", results_dir / "design_boundary_map.csv"
    history = read_table(history_path, text_columns=("label",)) if history_path.exists() else None
    boundary = read_table(map_path, text_columns=("label",)) if map_path.exists() else None
    sensitivities_only = summary["cases"][0]["mode"] == "sensitivities"
    figure = Figure(figsize=(13.0, 5.2), layout="constrained")
    FigureCanvasAgg(figure)
    left, right = figure.subplots(1, 2)
    if sensitivities_only:
        _sensitivity_panel(left, summary, sensitivities)
    else:
        _path_panel(left, summary, history, boundary)
    _certificate_panel(right, summary, verification)
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
