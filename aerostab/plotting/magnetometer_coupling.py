"""Figure of a ``magnetometer_coupling`` results folder (the paper's Fig. 8): the magnetometer's readings
through coil on/off with the phases shaded, and the error of the B-dot measurement against the delay Δd."""

import json
from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.plotting.names import rates_text, spacecraft_name
from aerostab.results import read_table

#: Phase name → (shading colour, legend text).
PHASES = {
    "measure": ("#2ca02c", "measure Δm"),
    "compute": ("#7f7f7f", "compute Δc"),
    "control": ("#d62728", "coils on Δctr"),
    "delay": ("#1f77b4", "delay Δd"),
}

_AXIS_NAMES = "xyz"


def _shade_phases(axis, cyclogram: dict, cycles: int, with_labels: bool) -> None:
    lengths = [cyclogram[f"dt_{name}_s"] for name in ("measure", "compute", "control", "delay")]
    period = sum(lengths)
    for k in range(cycles):
        start = k * period
        for (colour, text), length in zip(PHASES.values(), lengths, strict=True):
            label = text if with_labels and k == 0 else None
            axis.axvspan(start, start + length, color=colour, alpha=0.12, lw=0, label=label)
            start += length


def _readings_panels(figure, grid, readings: dict, summary: dict, study: dict) -> None:
    cycles = int(np.max(readings["cycle"])) + 1
    t = readings["t_s"]
    first = None
    for i, axis_name in enumerate(_AXIS_NAMES):
        axis = figure.add_subplot(grid[i, 0], sharex=first)
        first = first or axis
        _shade_phases(axis, summary["cyclogram"], cycles, with_labels=i == 0)
        axis.plot(t, readings[f"reading_{axis_name}_nT"] * 1e-3, lw=0.7, color="#444444", label="reading B̃")
        measured = readings["in_measurement"].astype(bool)
        axis.plot(t[measured], readings[f"reading_{axis_name}_nT"][measured] * 1e-3, ".", ms=1.5, color="#2ca02c")
        axis.plot(t, readings[f"field_{axis_name}_nT"] * 1e-3, lw=1.4, color="black", label="true B_B")
        axis.set_ylabel(f"field, body {axis_name} [μT]")
        axis.tick_params(labelbottom=False)
        if i == 0:
            axis.legend(loc="upper right", fontsize=7, ncol=3)
    axis = figure.add_subplot(grid[3, 0], sharex=first)
    _shade_phases(axis, summary["cyclogram"], cycles, with_labels=False)
    for axis_name, style in zip(_AXIS_NAMES, ("-", "--", ":"), strict=True):
        coil = np.abs(readings[f"coil_field_{axis_name}_nT"])
        axis.semilogy(t, np.where(coil > 0, coil, np.nan), style, lw=1.1, label=f"|κ m f|, {axis_name}")
    magnetometer = study.get("magnetometer") or {}
    axis.axhline(magnetometer.get("resolution_nT", 150.0), color="purple", lw=1.0, label="one LSB q")
    axis.axhline(magnetometer.get("noise_std_nT", 1500.0), color="orange", lw=1.0, label="noise σ_B")
    axis.set_ylim(1.0, None)
    axis.set_xlabel("time t [s]")
    axis.set_ylabel("coils' field at the sensor [nT]")
    axis.legend(loc="lower right", fontsize=7, ncol=3)


def _error_panels(figure, grid, table: dict, summary: dict) -> None:
    worst = summary["worst_axis"]
    delay = table["delay_s"]
    axis = figure.add_subplot(grid[0:2, 1])
    bias = np.abs(table[f"bias_closed_form_{worst}_nT_s"])
    axis.semilogy(delay, np.where(bias > 0, bias, np.nan), color="#d62728", lw=1.6, label="coil bias, closed form")
    index = _AXIS_NAMES.index(worst)
    truncation = summary["truncation_error_nT_s"][index]
    mean = np.abs(table[f"mean_error_{worst}_nT_s"] - truncation)
    standard_error = table[f"std_error_{worst}_nT_s"] / np.sqrt(summary["realisations"])
    axis.errorbar(
        delay,
        mean,
        yerr=standard_error,
        fmt="o",
        ms=3,
        color="#d62728",
        mfc="none",
        label="|mean error − fit truncation| ± standard error, Monte Carlo",
    )
    axis.axhline(abs(truncation), color="grey", lw=0.8, ls="--", label="fit truncation |Σ w_i B_i − Ḃ| (no sensor)")
    spread = table[f"std_error_{worst}_nT_s"]
    axis.semilogy(delay, spread, "s", ms=3, color="orange", mfc="none", label="std, Monte Carlo")
    axis.axhline(summary["noise_closed_form_nT_s"], color="orange", lw=1.2, label="noise σ_B‖w‖, closed form")
    axis.axhline(summary["one_lsb_bias_nT_s"], color="purple", lw=1.0, ls="--", label="bias of a one-LSB residual")
    true_rate = np.abs(summary["true_bdot_nT_s"][index])
    axis.axhline(true_rate, color="black", lw=0.8, ls=":", label=f"true |Ḃ_{worst}|")
    axis.axvline(summary["paper_min_delay_s"], color="black", lw=1.2, label="paper's minimum Δd = 0.25 s")
    axis.axvline(
        summary["delay_bias_below_noise_s"],
        color="orange",
        lw=1.0,
        ls="-.",
        label=f"bias = noise at Δd = {summary['delay_bias_below_noise_s']:.3f} s",
    )
    axis.axvline(
        summary["delay_residual_below_lsb_s"],
        color="purple",
        lw=1.0,
        ls="-.",
        label=f"residual < one LSB from Δd = {summary['delay_residual_below_lsb_s']:.3f} s",
    )
    axis.set_ylabel(f"error of Ḃ_{worst} [nT/s]")
    axis.set_title(f"error of the estimated Ḃ, body axis {worst} (largest previous dipole)", fontsize=9)
    # room above the curves for the legend (the curves span the lower decades)
    low, high = axis.get_ylim()
    axis.set_ylim(low, high * (high / low) ** 0.6)
    axis.legend(fontsize=6.5, loc="upper right", ncol=2)
    axis.tick_params(labelbottom=False)
    angle = figure.add_subplot(grid[2:4, 1], sharex=axis)
    angle.fill_between(
        delay,
        table["dipole_angle_p05_deg"],
        table["dipole_angle_p95_deg"],
        color="orange",
        alpha=0.25,
        label="5-95 % over the noise",
    )
    angle.plot(delay, table["dipole_angle_p50_deg"], color="orange", lw=1.4, label="median over the noise")
    angle.plot(delay, table["dipole_angle_noise_free_deg"], color="#d62728", lw=1.6, label="noise-free (bias only)")
    angle.axvline(summary["paper_min_delay_s"], color="black", lw=1.2)
    angle.set_ylim(0.0, 180.0)
    angle.set_xlabel("delay Δd from switch-off to the first sample [s]")
    angle.set_ylabel("commanded vs ideal dipole [°]")
    angle.set_title("angle between the commanded dipole and the one the true Ḃ commands", fontsize=9)
    angle.legend(fontsize=7, loc="upper right")


def plot_magnetometer_coupling(results_dir, file_name: str = "magnetometer_coupling.png") -> Path:
    """Draw ``magnetometer_coupling.png`` from ``readings.csv``, ``bdot_error_vs_delay.csv``, summary and study."""
    results_dir = Path(results_dir)
    summary = json.loads((results_dir / "summary.json").read_text(encoding="utf-8"))
    study = yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8")) or {}
    readings = read_table(results_dir / "readings.csv", text_columns=("phase",))
    table = read_table(results_dir / "bdot_error_vs_delay.csv")
    figure = Figure(figsize=(15.0, 9.0), layout="constrained")
    FigureCanvasAgg(figure)
    grid = figure.add_gridspec(4, 2, width_ratios=[1.6, 1.0])
    _readings_panels(figure, grid, readings, summary, study)
    _error_panels(figure, grid, table, summary)
    cyclogram = summary["cyclogram"]
    field = (study.get("environment") or {}).get("magnetic_field", "")
    altitude = (study.get("orbit") or {}).get("altitude_km")
    figure.suptitle(
        f"Magnetometer readings through coil on/off (body axes) and the B-dot error against the delay Δd\n"
        f"{spacecraft_name(study)}, {rates_text(study)}, {field.upper() if field == 'igrf' else field} field at "
        f"{altitude:g} km; (Δm, Δc, Δctr, Δd) = ({cyclogram['dt_measure_s']:g}, {cyclogram['dt_compute_s']:g}, "
        f"{cyclogram['dt_control_s']:g}, {cyclogram['dt_delay_s']:g}) s, {cyclogram['samples']} samples per "
        f"measurement; coils' field κ m while on",
        fontsize=10,
    )
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
