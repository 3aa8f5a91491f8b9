"""Figure of a ``torque_ratio`` results folder: where the aerodynamic moment dominates in (H, Δx̄) (paper Fig. 2)."""

from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.plotting.names import SPACECRAFT_NAMES, atmosphere_name
from aerostab.results import read_table

_SCALE_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:brown")
_CASE_MARKERS = ("o", "s", "^", "D", "v", "P")


def _power_text(value: float) -> str:
    exponent = np.log10(value)
    if value > 1 and np.isclose(exponent, round(exponent)):
        return f"$10^{{{round(exponent)}}}$"
    return f"{value:.3g}"


def _scale_text(scale: float, spacecraft: str) -> str:
    if scale == 1.0:
        return f"3U ({SPACECRAFT_NAMES.get(spacecraft, spacecraft)})" if spacecraft != "custom" else "base satellite"
    return f"{scale:g}× larger (mass ×{_power_text(scale**3)}, inertia ×{_power_text(scale**5)})"


def plot_torque_ratio(results_dir, file_name: str = "torque_ratio.png") -> Path:
    """Draw ``torque_ratio.png`` from ``torque_ratio_boundary.csv``, ``torque_ratio_cases.csv`` and study.yaml."""
    results_dir = Path(results_dir)
    study = yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8"))
    cases = read_table(results_dir / "torque_ratio_cases.csv")
    boundary_path = results_dir / "torque_ratio_boundary.csv"
    figure = Figure(figsize=(8.6, 6.0), layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
    section = study.get("map")
    labels = [str(label) for label in np.atleast_1d(cases.get("label", np.array([], dtype=str)))]
    if section is not None and boundary_path.exists():
        boundary = read_table(boundary_path, text_columns=("curve",))
        margin = section["relative_margin"]
        low, high = (margin["min"], margin["max"]) if isinstance(margin, dict) else (margin[0], margin[1])
        spacecraft = (section.get("spacecraft") or {}).get("preset") or "custom"
        for index, scale in enumerate(section["scale"]):
            rows = boundary["curve"] == f"scale {scale:g}"
            h, curve = boundary["altitude_km"][rows], boundary["relative_margin_boundary"][rows]
            colour = _SCALE_COLOURS[index % len(_SCALE_COLOURS)]
            axis.plot(h, curve, color=colour, lw=2.0, label=f"M_a,max = M_g,max: {_scale_text(scale, spacecraft)}")
            shading = (
                dict(color=colour, alpha=0.15, lw=0)
                if index == 0
                else dict(facecolor="none", edgecolor=colour, hatch="///", lw=0, alpha=0.6)
            )
            axis.fill_between(
                h,
                np.clip(curve, low, high),
                high,
                **shading,
                label=f"aerodynamic moment dominates ({'3U' if scale == 1 else f'{scale:g}× larger'})",
            )
        for index, label in enumerate(labels):
            rows = boundary["curve"] == label
            if rows.any():
                axis.plot(
                    boundary["altitude_km"][rows],
                    boundary["relative_margin_boundary"][rows],
                    color="0.25",
                    lw=0.9,
                    ls=(0, (4, 2 + index)),
                    label=f"M_a,max = M_g,max with the inertia of {label}",
                )
        axis.set_xlim(boundary["altitude_km"].min(), boundary["altitude_km"].max())
        axis.set_ylim(low, high)
    for index, label in enumerate(labels):
        altitude = np.atleast_1d(cases["altitude_km"])[index]
        margin_value = np.atleast_1d(cases["relative_margin"])[index]
        ratio = np.atleast_1d(cases["ratio_max_aero_to_max_gravity"])[index]
        axis.plot(
            [altitude],
            [margin_value],
            ls="none",
            marker=_CASE_MARKERS[index % len(_CASE_MARKERS)],
            ms=8,
            mfc="white",
            mec="black",
            mew=1.5,
            label=f"{label}: H = {altitude:g} km, Δx̄ = {margin_value:.3f}",
        )
        axis.annotate(
            f"{label}\nM_a/M_g = {ratio:.3g}",
            (altitude, margin_value),
            textcoords="offset points",
            xytext=(10, -6 - 22 * (index % 2)),
            fontsize="small",
            va="top",
        )
    axis.set_yscale("log")
    axis.set_xlabel("altitude H [km]")
    axis.set_ylabel("relative static stability margin Δx̄ = Δx / l [-]")
    axis.grid(True, which="both", lw=0.4, alpha=0.5)
    axis.legend(fontsize="x-small", loc="lower right")
    axis.set_title(f"Largest aerodynamic vs largest gravity-gradient moment ({atmosphere_name(study)})")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
