"""Figure of a ``design_optimisation`` results folder: the optimiser's path and the Monte Carlo certificate.

Panels, from the saved files only (``summary.json`` and the CSV tables):

- **path**: with two variables, the optimiser's iterates in their plane, over the boundary
  P = p* of the map (``design_boundary_map.csv``) when there is one; with one variable, its value
  against the iteration; with several cases that differ in altitude, the optimum against H with
  the planar-law value beside it;
- **certificate**: the verified probabilities (optimum, 5 % cheaper, planar-law design) with their
  Clopper–Pearson 95 % intervals against p*;
- **sensitivities** (mode sensitivities): the change of P for 10 % more of each variable (10 km
  more altitude), from the gradient beside its central difference.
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
    "tightness": "{fraction:.0%} {direction}",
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
    elif len(cases) > 1 and len({case["altitude_km"] for case in cases}) == len(cases) and len(keys) == 1:
        key = keys[0]
        altitude = np.array([case["altitude_km"] for case in cases])
        mc = np.array([(case["optimum"] or case["best"])[key] for case in cases])
        analytic = np.array([(case.get("analytic_design") or {}).get("values", {}).get(key, np.nan) for case in cases])
        bound = (cases[0].get("analytic_design") or {}).get("bound", "")
        axis.plot(altitude, mc, "o-", label="spatial Monte Carlo optimum (verified)")
        axis.plot(altitude, analytic, "s--", label=f"planar law {bound}")
        axis.set_xlabel("altitude H [km]")
        axis.set_ylabel(_label(key))
        axis.set_title("Largest tolerated tip-off against altitude" if "rates" in key else "Optimum against altitude")
    else:
        for index, case in enumerate(cases):
            rows = history["label"] == case["label"]
            analytic = case.get("analytic_design")
            for key in keys:
                values = history[key][rows]
                name = VARIABLES[key].symbol if key in VARIABLES else key
                if key == "spacecraft.cp_offset_m" and len(keys) == 1:  # d = Δx l b/J_n, J_n fixed
                    design = (case["optimum"] or case["best"])[key]
                    values = values * case["d_m_per_kg"] / design
                    name = "d"
                    if analytic:
                        axis.axhline(
                            analytic["d_m_per_kg"],
                            color=f"C{index}",
                            ls="--",
                            label=f"{case['label']}: planar law {analytic['bound']}, "
                            f"d = {analytic['d_m_per_kg']:.3f} m/kg",
                        )
                axis.plot(
                    history["iteration"][rows],
                    values,
                    "o-",
                    ms=3,
                    color=f"C{index}",
                    label=f"{case['label']}: {name} of the iterates"
                    + (f", optimum d = {case['d_m_per_kg']:.3f} m/kg" if name == "d" else ""),
                )
        axis.set_xlabel("iteration")
        if keys == ["spacecraft.cp_offset_m"]:
            axis.set_ylabel("design parameter d = Δx·l·b/J_n [m/kg]")
            axis.set_title("The optimiser's iterates against the planar law")
        else:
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
            maximising = any(weight < 0 for weight in case["objective"].values())
            name = _DESIGN_NAMES.get(design, design).format(
                fraction=(case.get("tightness") or {}).get("fraction", 0.05),
                direction="more tip-off" if maximising else "cheaper",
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
    for row, (centre, low, high) in enumerate(zip(centres, lows, highs, strict=True)):
        axis.annotate(
            f"{centre:.4f} ({low:.4f}–{high:.4f})",
            (high, row),
            xytext=(6, 0),
            textcoords="offset points",
            va="center",
            fontsize=7,
        )
    axis.set_xlim(min(lows.min(), p_star) - 0.02, max(highs.max(), p_star) + 0.06)
    axis.axvline(p_star, color="C3", ls="--", label=f"p* = {p_star:g}")
    axis.set_yticks(y, names, fontsize=8)
    axis.invert_yaxis()
    axis.set_xlabel("P(α_max < α*), plain Monte Carlo, 95 % Clopper–Pearson interval")
    requirement = cases[0]["requirement"]
    alpha_stars = {case["requirement"]["alpha_star_deg"] for case in cases}
    which = f"α* = {requirement['alpha_star_deg']:g}°, " if len(alpha_stars) == 1 else ""
    axis.set_title(f"Certificate: {which}horizon {requirement['horizon_orbits']:.2f} orbits")
    axis.legend(fontsize=8, loc="best")


#: The change of each variable the sensitivity panel shows P's response to: 10 % of the value, or 10 km of H.
_ALTITUDE_STEP_KM = 10.0
_RELATIVE_STEP = 0.1


def _sensitivity_panel(axis, summary, sensitivities):
    label = summary["cases"][0]["label"]
    rows = sensitivities["label"] == label
    variables = [str(v) for v in sensitivities["variable"][rows]]
    value = sensitivities["value"][rows]
    steps = np.array(
        [
            _ALTITUDE_STEP_KM if v == "orbit.altitude_km" else _RELATIVE_STEP * x
            for v, x in zip(variables, value, strict=True)
        ]
    )
    gradient = sensitivities["dP_per_unit"][rows] * steps
    fd = sensitivities["fd_dP_per_unit"][rows] * steps
    y = np.arange(len(variables))
    axis.barh(y - 0.2, gradient, height=0.4, label="forward-mode gradient")
    axis.barh(y + 0.2, fd, height=0.4, label="central difference (same realisations)")
    names = [
        f"{_label(v)}\n+{'10 km' if v == 'orbit.altitude_km' else '10 %'} from {x:.4g}"
        for v, x in zip(variables, value, strict=True)
    ]
    axis.set_yticks(y, names, fontsize=8)
    for row, change in enumerate(gradient):
        axis.annotate(
            f"{change:+.3f}",
            (change, row - 0.2),
            xytext=(4 if change >= 0 else -4, 0),
            textcoords="offset points",
            ha="left" if change >= 0 else "right",
            va="center",
            fontsize=7,
        )
    axis.axvline(0.0, color="black", lw=0.8)
    axis.set_xlabel("change of P(α_max < α*) (linear, from ∂P/∂θ)")
    axis.set_title("Which parameter buys the most margin")
    axis.legend(fontsize=8, loc="best")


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
