"""Figure of a ``resonance`` results folder: the α envelope through the descent (paper Fig. 4) and the
detunings of (17) measured in the motion against altitude, with the critical altitudes of (19)–(21)."""

import json
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.results import read_table

#: Relation → label with the paper's equation of its critical rate.
RELATION_LABELS = {
    "omega=-4lambda": "ω = −4λ (19)",
    "3omega=4lambda": "3ω = 4λ (19)",
    "omega=2lambda": "ω = 2λ (20)",
    "omega=4lambda": "ω = 4λ (21)",
}


def plot_resonance(results_dir, file_name: str = "resonance.png") -> Path:
    """Draw ``resonance.png`` from ``resonance_periods.csv`` and ``summary.json`` (the first case's panels on top)."""
    results_dir = Path(results_dir)
    summary = json.loads((results_dir / "summary.json").read_text(encoding="utf-8"))
    periods = read_table(results_dir / "resonance_periods.csv")
    cases = summary["cases"]
    figure = Figure(figsize=(17.0, 4.6 * len(cases)), layout="constrained")
    FigureCanvasAgg(figure)
    axes = np.atleast_2d(figure.subplots(len(cases), 3, width_ratios=[1.2, 1.0, 0.8]))
    for (left, right, rates), case in zip(axes, cases, strict=True):
        rows = periods["label"] == case["label"]
        t_h = periods["t_s"][rows] / 3600.0
        left.fill_between(
            t_h,
            periods["alpha_min_deg"][rows],
            periods["alpha_max_deg"][rows],
            color="C0",
            alpha=0.35,
            lw=0,
            label="α between its minimum and maximum of each period",
        )
        left.plot(t_h, periods["alpha_max_deg"][rows], color="C0", lw=1.0)
        for jump in case["jumps"]:
            left.axvline(jump["t_s"] / 3600.0, color="C3", ls="--", lw=1.2)
            left.annotate(
                f"jump at H = {jump['altitude_km']:.1f} km\n{jump['envelope_before_deg']:.0f}° → "
                f"{jump['envelope_after_deg']:.0f}°, "
                + (RELATION_LABELS[jump["relation"]] if jump.get("relation") else "no relation (17) within 10 %"),
                (jump["t_s"] / 3600.0, 150.0),
                xytext=(-8, 0),
                textcoords="offset points",
                ha="right",
                color="C3",
                fontsize=8,
                bbox=dict(boxstyle="round", fc="white", ec="C3", alpha=0.9),
            )
        left.set_ylim(0.0, 180.0)
        left.set_xlabel("time t [h]")
        left.set_ylabel("angle of attack α [deg]")
        roll = "" if "°/s" in case["label"] else f", initial roll rate {case['roll_rate_deg_s']:g} °/s"
        left.set_title(f"{case['label']}{roll} (cf. paper Fig. 4)", fontsize=10)
        height = left.twinx()
        height.plot(t_h, periods["altitude_km"][rows], color="black", lw=1.0, label="altitude H")
        height.set_ylabel("altitude H [km]")
        handles = left.get_legend_handles_labels()[0] + height.get_legend_handles_labels()[0]
        left.legend(handles=handles, fontsize=8, loc="lower left")

        altitude = periods["altitude_km"][rows]
        for index, (relation, label) in enumerate(RELATION_LABELS.items()):
            right.plot(
                altitude,
                periods[f"detuning_{relation}_deg_s"][rows],
                ".",
                ms=2.5,
                color=f"C{index}",
                label=f"{label}: m·ω − n·λ",
            )
            for km in case["critical_altitudes_km"].get(relation, []):
                right.axvline(km, color=f"C{index}", ls=":", lw=1.2)
        for jump in case["jumps"]:
            right.axvline(jump["altitude_km"], color="C3", ls="--", lw=1.2)
        right.axhline(0.0, color="black", lw=0.8)
        right.set_xlim(altitude.max(), altitude.min())  # the descent runs left to right
        right.set_xlabel("altitude H [km] (descending)")
        right.set_ylabel("detuning m·ω − n·λ [°/s], measured in the motion")
        right.set_title(
            "Detunings of (17) in the motion\n(dotted: the roll rate meets (19)–(21); dashed: jump)", fontsize=10
        )
        right.legend(fontsize=8, loc="best", markerscale=3)

        for name, column, color in (("ω", "omega_deg_s", "C0"), ("λ", "lambda_deg_s", "C1")):
            rates.plot(altitude, periods[column][rows], ".", ms=2.5, color=color, label=f"{name}, per α period")
        for jump in case["jumps"]:
            rates.axvline(jump["altitude_km"], color="C3", ls="--", lw=1.2)
        rates.set_xlim(altitude.max(), altitude.min())
        rates.set_xlabel("altitude H [km] (descending)")
        rates.set_ylabel("frequency [°/s], measured in the motion")
        rates.set_title("Oscillation frequency ω and mean spin rate λ", fontsize=10)
        rates.legend(fontsize=8, loc="best", markerscale=3)
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path


def plot_resonance_fig5(results_dir, file_name: str = "resonance_fig5.png") -> Path:
    """Draw ``resonance_fig5.png``: the critical curves (19)–(21) with each case's roll rate and its jumps
    (paper Fig. 5 with the simulated points), from ``resonance_curves.csv`` and ``summary.json``."""
    results_dir = Path(results_dir)
    summary = json.loads((results_dir / "summary.json").read_text(encoding="utf-8"))
    curves = read_table(results_dir / "resonance_curves.csv")
    figure = Figure(figsize=(8.0, 5.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots()
    # the curves over the widest band any case descended (they do not depend on the case's roll rate)
    widest = max(set(curves["label"]), key=lambda label: np.count_nonzero(curves["label"] == label))
    for index, (relation, label) in enumerate(RELATION_LABELS.items()):
        if relation == "omega=-4lambda":  # the same curve (19) as 3ω = 4λ
            continue
        rows = (curves["label"] == widest) & (curves["relation"] == relation)
        axes.plot(curves["altitude_km"][rows], curves["omega_xkr_deg_s"][rows], color=f"C{index}", label=label)
    for index, case in enumerate(summary["cases"]):
        rows = curves["label"] == case["label"]
        band = (np.min(curves["altitude_km"][rows]), np.max(curves["altitude_km"][rows]))
        color = f"C{index + 4}"
        axes.plot(band, [case["roll_rate_deg_s"]] * 2, color=color, lw=4, alpha=0.35, solid_capstyle="butt")
        jumps = case["jumps"]
        marker = dict(marker="*", ms=14, ls="none", mec="black", color=color)
        axes.plot(
            [jump["altitude_km"] for jump in jumps],
            [case["roll_rate_deg_s"]] * len(jumps),
            label=f"{case['label']}: " + (f"{len(jumps)} jump{'s' * (len(jumps) > 1)}" if jumps else "no jump"),
            **marker,
        )
    axes.invert_xaxis()  # the descent runs left to right
    axes.set_xlabel("altitude H [km]")
    axes.set_ylabel("roll rate ω_x [°/s]")
    axes.set_title("Critical roll rates (19)–(21) with the simulated jumps (cf. paper Fig. 5)\n"
                   "bars: the altitudes each case descended through", fontsize=10)  # fmt: skip
    axes.legend(fontsize=8, loc="best")
    path = results_dir / file_name
    figure.savefig(path, dpi=120)
    return path
