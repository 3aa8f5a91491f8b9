"""Figure of an ``alpha_max_cdf`` results folder: analytic law (11)/(12) against the Monte Carlo CDFs (paper Fig. 3)."""

from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.plotting.names import (
    atmosphere_name,
    case_value,
    horizon_text,
    orbital_period_s,
    orbits_text,
    rates_text,
    readable_label,
    spacecraft_name,
)
from aerostab.results import read_table

_LAW_NAMES = {
    "rayleigh": "law (11), Rayleigh |α̇0|",
    "uniform": "law (12), uniform |α̇0|",
    "half_normal": "planar limit, half-normal |α̇0|, exact moment (1)",
}


def plot_alpha_max_cdf(results_dir, file_name: str = "alpha_max_cdf.png") -> Path:
    """Draw ``alpha_max_cdf.png`` from ``alpha_max_cdf_curves.csv``, ``alpha_max_cdf_cases.csv`` and study.yaml.

    The curves are numbered as in the paper's Fig. 3: "1" the analytic law (one number per
    distinct analytic curve), then the Monte Carlo CDFs of the cases in their order ("2"-"4" in
    the gallery's Fig. 3: 3σ_ωx = 0.5, 1.5, 2.5 °/s), each number written on its curve.
    """
    results_dir = Path(results_dir)
    curves = read_table(results_dir / "alpha_max_cdf_curves.csv")
    cases = read_table(results_dir / "alpha_max_cdf_cases.csv")
    study = yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8"))
    law = ((study.get("analytic") or {}).get("law")) or "rayleigh"
    labels = list(cases["label"])
    rows_of = [curves["label"] == label for label in labels]

    # the distinct analytic curves first ("1", …), each with the cases it belongs to
    laws: list[tuple[np.ndarray, np.ndarray, list[int]]] = []
    for index, rows in enumerate(rows_of):
        analytic = curves["analytic_cdf"][rows]
        if not np.all(np.isfinite(analytic)):
            continue
        for _, other, members in laws:
            if other.shape == analytic.shape and np.allclose(analytic, other, atol=1e-9):
                members.append(index)
                break
        else:
            laws.append((curves["alpha_deg"][rows], analytic, [index]))

    figure = Figure(figsize=(8.6, 6.0), layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for number, (alpha, analytic, members) in enumerate(laws, start=1):
        text = f'"{number}": {_LAW_NAMES.get(law, law)}'
        if len(laws) > 1:
            text += " (" + "; ".join(readable_label(study, labels[i]) for i in members) + ")"
        axis.plot(alpha, analytic, color="black", lw=2.2, ls="-" if number == 1 else "--", label=text, zorder=5)
        at = len(alpha) // 3
        axis.annotate(
            str(number),
            (alpha[at], analytic[at]),
            xytext=(-14, 6),
            textcoords="offset points",
            fontsize=12,
            fontweight="bold",
        )
    single = len(labels) == 1
    for index, label in enumerate(labels):
        rows = rows_of[index]
        alpha = curves["alpha_deg"][rows]
        empirical = curves["empirical_cdf"][rows]
        color = colors[index % len(colors)]
        number = len(laws) + index + 1
        name = readable_label(study, label) or rates_text(study, label)
        ks = cases["ks_distance"][index]
        tumble = cases["tumbling_fraction"][index]
        n = int(cases["realisations"][index])
        text = f'"{number}": Monte Carlo' + (f", {name}" if name else "") + f": n = {n}"
        if np.isfinite(ks):
            text += f", sup|F_n − F| = {ks:.3f}"
        if np.isfinite(tumble):
            text += f", tumbling {100 * tumble:.1f} %"
        axis.fill_between(
            alpha, curves["dkw_low"][rows], curves["dkw_high"][rows], step="post", color=color, alpha=0.18, lw=0
        )
        axis.step(alpha, empirical, where="post", color=color, lw=1.4, label=text)
        # the number on its curve: at α spread over 100°-165° between the curves, a leader line down to it
        x_at = 100.0 + (65.0 * index / max(len(labels) - 1, 1) if not single else 40.0)
        at = min(int(np.searchsorted(alpha, x_at)), len(alpha) - 1)
        axis.annotate(
            str(number),
            (alpha[at], empirical[at]),
            xytext=(10, -34),
            textcoords="offset points",
            fontsize=12,
            fontweight="bold",
            color=color,
            arrowprops=dict(arrowstyle="-", color=color, lw=0.8, shrinkA=0, shrinkB=0),
        )
    if laws:
        tumbling = cases["analytic_tumbling_fraction"]
        axis.axhline(1.0 - tumbling[0], color="0.4", lw=0.8, ls=":", label=f"analytic F(180°) = {1 - tumbling[0]:.3f}")
    axis.set_xlim(0.0, 180.0)
    axis.set_ylim(0.0, 1.02)
    axis.set_xticks(np.arange(0, 181, 20))
    axis.set_xlabel("α_max [deg]")
    axis.set_ylabel("probability P(α_max ≤ α) [-]")
    axis.grid(True, lw=0.4, alpha=0.6)
    axis.legend(fontsize="small", loc="upper left")
    orbit = study.get("orbit") or {}
    initial = study.get("initial") or {}
    horizons = {case_value(study, label, "simulation.horizon_s") for label in labels}
    when = ""
    if len(horizons) == 1 and None not in horizons:
        when = f", over {horizon_text(float(horizons.pop()), orbital_period_s(study))}"
    elif None not in horizons:
        period = orbital_period_s(study)
        when = f", over {orbits_text(min(horizons), period)} to {orbits_text(max(horizons), period)}"
    axis.set_title(
        f"Distribution of α_max: {spacecraft_name(study)}, H = {orbit.get('altitude_km', float('nan')):g} km, "
        f"α0 = {initial.get('alpha0_deg', float('nan')):g}°{when}\n"
        f"({atmosphere_name(study)}; bands: 95 % DKW)",
        fontsize="medium",
    )
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
