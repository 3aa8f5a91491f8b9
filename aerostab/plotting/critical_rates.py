"""Figure of a ``critical_rates`` results folder: ω_xkr(H) of the four resonance relations (paper Fig. 5)."""

from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.plotting.names import atmosphere_name, readable_label, spacecraft_name
from aerostab.results import read_table

#: relation → (legend, style). The two relations of eq. (19) share one curve.
_STYLES = {
    "omega=-4lambda": ("ω = −4λ (direct precession), eq. (19)", dict(color="tab:blue", lw=2.4, ls="-")),
    "3omega=4lambda": ("3ω = 4λ (reverse precession), eq. (19)", dict(color="tab:orange", lw=1.4, ls="--")),
    "omega=2lambda": ("ω = 2λ (direct), eq. (20)", dict(color="tab:green", lw=1.8, ls="-")),
    "omega=4lambda": ("ω = 4λ (direct), eq. (21)", dict(color="tab:red", lw=1.8, ls="-")),
}


def plot_critical_rates(results_dir, file_name: str = "critical_rates.png") -> Path:
    """Draw ``critical_rates.png`` from ``critical_rates.csv`` (and the crossings table, study.yaml)."""
    results_dir = Path(results_dir)
    table = read_table(results_dir / "critical_rates.csv", text_columns=("label", "relation"))
    study = yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8"))
    crossings_path = results_dir / "critical_rates_crossings.csv"
    crossings = read_table(crossings_path, text_columns=("label", "relation")) if crossings_path.exists() else None
    labels = list(dict.fromkeys(table["label"])) if "label" in table else [None]

    figure = Figure(figsize=(8.0, 5.6), layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
    line_styles = ["-", "-.", ":", (0, (5, 1, 1, 1))]
    for case_index, label in enumerate(labels):
        rows = np.ones(len(table["altitude_km"]), dtype=bool) if label is None else table["label"] == label
        for relation, (text, style) in _STYLES.items():
            mask = rows & (table["relation"] == relation)
            style = dict(style)
            if case_index > 0:
                style["ls"] = line_styles[case_index % len(line_styles)]
            legend = text if label is None else f"{readable_label(study, label)}: {text}"
            axis.plot(table["altitude_km"][mask], table["omega_xkr_deg_s"][mask], label=legend, **style)
    reference = (study.get("critical") or {}).get("reference_roll_rate_deg_s")
    if reference is not None:
        axis.axhline(reference, color="0.2", lw=1.0, ls=":", label=f"roll rate ω_x = {reference:g} °/s")
    if crossings is not None and len(crossings["altitude_km"]):
        axis.plot(
            crossings["altitude_km"],
            crossings["reference_roll_rate_deg_s"],
            ls="none",
            marker="o",
            mfc="white",
            mec="0.1",
            ms=7,
            label="ω_xkr(H) = ω_x at H = "
            + ", ".join(f"{h:.1f} km" for h in np.unique(np.round(crossings["altitude_km"], 1))),
        )
    axis.set_xlabel("altitude H [km]")
    axis.set_ylabel("critical roll rate ω_xkr [deg/s]")
    axis.set_ylim(bottom=0.0)
    axis.grid(True, lw=0.4, alpha=0.6)
    axis.legend(fontsize="small")
    name = spacecraft_name(study) if labels == [None] else "several spacecraft"
    axis.set_title(f"Critical roll rates of the resonances (17), {name}, {atmosphere_name(study)}")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
