"""Figure of a ``design_bound`` results folder: the design nomograms of the paper's Figs. 6, 7."""

from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

from aerostab.plotting.names import SPACECRAFT_NAMES, atmosphere_name
from aerostab.results import read_table

_CASE_STYLES = ("-", "--", "-.", ":")

#: The paper's worked example: the d required at H = 380 km for a Rayleigh tip-off σ = 0.05 °/s
#: (docs/models.md#design-synthesis); drawn where the table has that altitude (the study's
#: ``report_altitude_km`` when it gives one) and that rate.
WORKED_EXAMPLE_ALTITUDE_KM = 380.0
WORKED_EXAMPLE_RATE_DEG_S = 0.05


def plot_design_nomogram(results_dir, file_name: str = "design_nomogram.png") -> Path:
    """Draw ``design_nomogram.png`` from ``design_bound.csv``, ``design_nomogram.csv`` and study.yaml.

    Left: one panel per α*, the required d against H for each rate of the study, the
    spacecraft's d as a horizontal line (where a curve lies below it, the design meets the
    requirement). Right: d = Δx l b/J_n against Δx for several J_n, the spacecraft marked. The
    panels share one logarithmic d axis, so a d read on the left is found on the right at the
    same height: the worked example (380 km, σ = 0.05 °/s, a star) is carried across to the Δx it
    needs at the spacecraft's J_n.
    """
    results_dir = Path(results_dir)
    table = read_table(results_dir / "design_bound.csv", text_columns=("label", "case", "law"))
    nomogram = read_table(results_dir / "design_nomogram.csv", text_columns=("case",))
    study = yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8"))
    section = study["design"]
    cases = list(dict.fromkeys(table["case"]))
    first = table["case"] == cases[0]
    alpha_stars = list(dict.fromkeys(table["alpha_star_deg"][first]))
    rates = list(dict.fromkeys(table["rate_deg_s"][first]))
    law = str(table["law"][0])
    symbol = "σ" if law == "rayleigh" else "α̇0max"

    tolerated_path = results_dir / "design_tolerated.csv"
    tolerated = read_table(tolerated_path, text_columns=("case", "law")) if tolerated_path.exists() else None

    figure = Figure(figsize=(4.6 * (len(alpha_stars) + 1), 5.4), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(alpha_stars) + 1, sharey=True)
    colours = [f"C{index}" for index in range(len(rates))]
    d_spacecraft = {case: float(table["d_spacecraft_m_per_kg"][table["case"] == case][0]) for case in cases}
    report = section.get("report_altitude_km")
    example_altitude = WORKED_EXAMPLE_ALTITUDE_KM if report is None else float(report)
    examples = []  # (α*, d) of the worked example, per panel
    for axis, alpha_star in zip(axes[:-1], alpha_stars, strict=True):
        for colour, rate in zip(colours, rates, strict=True):
            rows = first & (table["alpha_star_deg"] == alpha_star) & (table["rate_deg_s"] == rate)
            axis.plot(
                table["altitude_km"][rows],
                table["d_required_m_per_kg"][rows],
                color=colour,
                lw=1.6,
                label=f"{symbol} = {rate:g} °/s",
            )
        for index, case in enumerate(cases):
            name = _case_name(study, case, len(cases))
            axis.axhline(
                d_spacecraft[case],
                color="black",
                lw=1.2,
                ls=_CASE_STYLES[index % len(_CASE_STYLES)],
                label=f"{name}: d = {d_spacecraft[case]:.3f} m/kg",
            )
        if report is not None:
            axis.axvline(report, color="0.5", lw=0.8, ls=":")
        example = (
            first
            & (table["alpha_star_deg"] == alpha_star)
            & np.isclose(table["rate_deg_s"], WORKED_EXAMPLE_RATE_DEG_S)
            & np.isclose(table["altitude_km"], example_altitude)
        )
        lines = []
        if example.any():
            d_example = float(table["d_required_m_per_kg"][example][0])
            examples.append((alpha_star, d_example))
            lines.append(
                f"★ worked example: {example_altitude:g} km, {symbol} = {WORKED_EXAMPLE_RATE_DEG_S:g} °/s"
                f" → d = {d_example:.3f} m/kg"
            )
            axis.plot([example_altitude], [d_example], ls="none", marker="*", ms=15, mfc="gold", mec="black", zorder=6)
        if tolerated is not None:
            lines += [
                f"{_case_name(study, case, len(cases))} tolerates {symbol} ≤ {value:.3g} °/s at {altitude:g} km"
                for case, altitude, a_star, value in zip(
                    tolerated["case"],
                    tolerated["altitude_km"],
                    tolerated["alpha_star_deg"],
                    tolerated["allowed_rate_deg_s"],
                    strict=True,
                )
                if a_star == alpha_star
            ]
        if lines:
            axis.text(
                0.98,
                0.03,
                "\n".join(lines),
                transform=axis.transAxes,
                ha="right",
                va="bottom",
                fontsize="small",
                bbox=dict(boxstyle="round", fc="white", ec="0.7"),
            )
        axis.set_yscale("log")
        axis.set_xlabel("altitude H [km]")
        axis.set_title(f"α* = {alpha_star:g}°, p* = {section['p_star']:g}, α0 = {section['alpha0_deg']:g}°")
        axis.grid(True, which="both", lw=0.4, alpha=0.5)
        axis.legend(fontsize="x-small", loc="upper left")
    axis = axes[-1]
    rows_case = nomogram["case"] == cases[0]
    inertias = list(dict.fromkeys(nomogram["transverse_inertia_kg_m2"][rows_case]))
    positive = rows_case & (nomogram["cp_offset_m"] > 0)  # both axes logarithmic: d ∝ Δx are parallel lines
    x_low = 1e3 * float(np.min(nomogram["cp_offset_m"][positive]))
    for index, inertia in enumerate(inertias):
        rows = positive & (nomogram["transverse_inertia_kg_m2"] == inertia)
        axis.plot(
            nomogram["cp_offset_m"][rows] * 1e3,
            nomogram["d_m_per_kg"][rows],
            color=f"C{index}",
            lw=1.4,
            label=f"J_n = {inertia:g} kg·m²",
        )
    for index, case in enumerate(cases):
        spacecraft = _case_spacecraft(study, case)
        if spacecraft is None:
            continue
        axis.plot(
            [spacecraft["cp_offset_m"] * 1e3],
            [d_spacecraft[case]],
            ls="none",
            marker="o",
            mfc="white",
            mec="black",
            mew=1.5,
            ms=8,
            label=f"{_case_name(study, case, len(cases))}: Δx = {spacecraft['cp_offset_m'] * 1e3:g} mm, "
            f"J_n = {_transverse(spacecraft):g} kg·m²",
        )
        axis.axhline(d_spacecraft[case], color="black", lw=0.8, ls=_CASE_STYLES[index % len(_CASE_STYLES)])
    size = (_case_spacecraft(study, cases[0]) or {}).get("size_m", [0.3, 0.1, 0.1])
    spacecraft = _case_spacecraft(study, cases[0])
    if examples and spacecraft is not None and "inertia_kg_m2" in spacecraft:
        # carried across: the Δx that gives the example's d at the spacecraft's J_n (d = Δx l b / J_n)
        inertia = _transverse(spacecraft)
        for alpha_star, d_example in examples:
            offset_mm = 1e3 * d_example * inertia / (size[0] * size[1])
            axis.plot([x_low, offset_mm], [d_example, d_example], color="0.3", lw=0.9, ls="--")
            axis.plot([offset_mm], [d_example], ls="none", marker="*", ms=15, mfc="gold", mec="black", zorder=6)
            axis.annotate(
                f"★ α* = {alpha_star:g}°: Δx = {offset_mm:.0f} mm",
                (x_low, d_example),
                xytext=(4, -3),
                textcoords="offset points",
                va="top",
                fontsize="small",
            )
    axis.set_xscale("log")
    axis.set_xlim(x_low, None)
    axis.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    axis.set_xlabel("static stability margin Δx [mm]")
    axis.set_title(f"d of a box l × b = {size[0]:g} m × {size[1]:g} m")
    axis.grid(True, which="both", lw=0.4, alpha=0.5)
    axis.legend(fontsize="x-small", loc="upper left")
    axes[0].set_ylabel("design parameter d = Δx·l·b / J_n [m/kg]")
    atmosphere = atmosphere_name(study)
    law_text = "Rayleigh |α̇0|, eq. (22)" if law == "rayleigh" else "uniform |α̇0|, eq. (23)"
    figure.suptitle(f"Design nomograms: d for α_max < α* with probability p* ({law_text}; {atmosphere})")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path


def _case_spacecraft(study: dict, case: str) -> dict | None:
    """The resolved spacecraft mapping of a case (the first case's sections, patched by its entry in `cases`)."""
    spacecraft = dict(study.get("spacecraft") or {})
    for entry in study.get("cases") or []:
        if entry.get("label") == case:
            spacecraft.update(entry.get("spacecraft") or {})
    return spacecraft or None


def _case_name(study: dict, case: str, n_cases: int) -> str:
    spacecraft = _case_spacecraft(study, case) or {}
    preset = spacecraft.get("preset")
    name = SPACECRAFT_NAMES.get(preset, preset)
    if n_cases == 1:
        return name or "the spacecraft"
    return f"{case} ({name})" if preset else case


def _transverse(spacecraft: dict) -> float:
    inertia = np.asarray(spacecraft["inertia_kg_m2"], dtype=float)
    inertia = np.diag(inertia) if inertia.shape == (3,) else inertia
    return 0.5 * (inertia[1, 1] + inertia[2, 2])
