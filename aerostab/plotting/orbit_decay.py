"""Figure of an ``orbit_decay`` results folder: altitude against time for each satellite (paper Fig. 1)."""

from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.plotting.names import atmosphere_name
from aerostab.results import read_table

_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)))


def plot_orbit_decay(results_dir, file_name: str = "orbit_decay.png") -> Path:
    """Draw ``orbit_decay.png`` from ``orbit_decay.csv``, ``orbit_decay_satellites.csv`` and study.yaml."""
    results_dir = Path(results_dir)
    history = read_table(results_dir / "orbit_decay.csv")
    satellites = read_table(results_dir / "orbit_decay_satellites.csv", text_columns=("label", "area_from"))
    study = yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8"))
    section = study["decay"]
    figure = Figure(figsize=(8.6, 6.6), layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
    for index, label in enumerate(np.atleast_1d(satellites["label"])):
        rows = history["label"] == label
        sigma = np.atleast_1d(satellites["ballistic_coefficient_m2_kg"])[index]
        mass = np.atleast_1d(satellites["mass_kg"])[index]
        area = np.atleast_1d(satellites["area_m2"])[index]
        after = np.atleast_1d(satellites["altitude_after_km"])[index]
        lifetime = np.atleast_1d(satellites["lifetime_days"])[index] / (365.2425 / 12.0)
        lost = (
            f"−{section['altitude0_km'] - after:.0f} km, lifetime {lifetime:.0f} months"
            if np.isfinite(after)
            else f"down to {section['end_altitude_km']:g} km after {lifetime:.1f} months"
        )
        axis.plot(
            history["t_months"][rows],
            history["altitude_km"][rows],
            lw=1.8,
            ls=_STYLES[index % len(_STYLES)],
            label=f"{label}: m = {mass:g} kg, A = {area:.3g} m², σ_x = {sigma:.3g} m²/kg ({lost})",
        )
    end = section["end_altitude_km"]
    low, high = np.nanmin(history["altitude_km"]), section["altitude0_km"]
    if low - 0.1 * (high - low) <= end:
        axis.axhline(end, color="0.4", lw=0.8, ls=":", label=f"end of lifetime: {end:g} km")
    axis.set_xlabel("time since separation [months]")
    axis.set_ylabel("altitude of the circular orbit H [km]")
    axis.set_xlim(0.0, section["duration_days"] / (365.2425 / 12.0))
    axis.grid(True, lw=0.4, alpha=0.6)
    figure.legend(loc="outside lower center", fontsize="small", frameon=False)
    axis.set_title(f"Orbit decay from {section['altitude0_km']:g} km ({atmosphere_name(study)}, σ_x = c0·A/m)")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
