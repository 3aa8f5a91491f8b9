"""Figure of a ``resonance_map`` results folder: the resonance regions measured in the (H, ω_x) plane over
the critical curves (19)–(21), and the fractions that jump or exceed α* against the roll rate."""

import json
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.plotting.resonance import RELATION_LABELS
from aerostab.results import read_table

#: Altitude cells of the map [km].
_CELLS = 120


def _row_position(rates, rolls: np.ndarray) -> np.ndarray:
    """Rows are equally spaced, one per grid roll rate: a rate's position, piecewise linear between the rows
    (NaN outside the grid), so that the curves (19)–(21) run through the rows they cross."""
    return np.interp(rates, rolls, np.arange(rolls.size, dtype=float), left=np.nan, right=np.nan)


def _clear_text(case) -> str:
    if case["largest_clear_roll_rate_deg_s"] is None:
        return ""
    where = "" if case.get("clear_down_to_km") is None else f" down to {case['clear_down_to_km']:g} km"
    return f"largest clear roll rate{where}: {case['largest_clear_roll_rate_deg_s']:g} °/s"


def plot_resonance_map(results_dir, file_name: str = "resonance_map.png") -> Path:
    """Draw ``resonance_map.png`` from the map's tables and ``summary.json`` (one row of panels per case)."""
    results_dir = Path(results_dir)
    summary = json.loads((results_dir / "summary.json").read_text(encoding="utf-8"))
    realisations = read_table(results_dir / "resonance_map_realisations.csv")
    curves = read_table(results_dir / "resonance_map_curves.csv")
    cases = summary["cases"]
    figure = Figure(figsize=(13.0, 5.0 * len(cases)), layout="constrained")
    FigureCanvasAgg(figure)
    axes = np.atleast_2d(figure.subplots(len(cases), 2, width_ratios=[2.2, 1.0]))
    for (left, right), case in zip(axes, cases, strict=True):
        mine = realisations["label"] == case["label"]
        entries = sorted(case["roll_rates"], key=lambda e: e["roll_rate_deg_s"])
        rolls = np.array([e["roll_rate_deg_s"] for e in entries])
        low = np.nanmin(realisations["final_altitude_km"][mine])
        high = case["start_altitude_km"]
        altitude_edges = np.linspace(low, high, _CELLS + 1)
        centres = 0.5 * (altitude_edges[1:] + altitude_edges[:-1])
        jumped_by = np.full((len(rolls), _CELLS), np.nan)
        for i, roll in enumerate(rolls):
            rows = (
                mine
                & np.isclose(realisations["roll_rate_deg_s"], roll, rtol=1e-9)
                & ~realisations["failed"].astype(bool)
            )
            jump_km = realisations["jump_altitude_km"][rows]
            if rows.any():
                jumped_by[i] = np.mean(np.nan_to_num(jump_km, nan=-np.inf)[:, None] >= centres[None, :], axis=0)
        mesh = left.pcolormesh(
            altitude_edges,
            np.arange(rolls.size + 1) - 0.5,
            jumped_by,
            cmap="magma_r",
            vmin=0.0,
            vmax=1.0,
            shading="flat",
        )
        figure.colorbar(mesh, ax=left, label="fraction of realisations jumped by altitude H")
        curve_rows = curves["label"] == case["label"]
        for relation, label in RELATION_LABELS.items():
            if relation == "omega=-4lambda":  # the same curve (19) as 3ω = 4λ
                continue
            rows = curve_rows & (curves["relation"] == relation)
            left.plot(
                curves["altitude_km"][rows],
                _row_position(curves["omega_xkr_deg_s"][rows], rolls),
                lw=1.6,
                label=f"critical {label}",
            )
        medians = [(e["roll_rate_deg_s"], e["jump_altitude_km"]) for e in entries if e["jump_altitude_km"]["p50"]]
        if medians:
            roll_values = np.array([m[0] for m in medians])
            p50 = np.array([m[1]["p50"] for m in medians])
            spread = np.array([[m[1]["p50"] - m[1]["p05"], m[1]["p95"] - m[1]["p50"]] for m in medians]).T
            left.errorbar(
                p50,
                _row_position(roll_values, rolls),
                xerr=spread,
                fmt="o",
                color="white",
                mec="black",
                ecolor="black",
                ms=5,
                capsize=3,
                label="simulated jump altitude (median, 5–95 %)",
            )
        left.set_xlim(high, low)  # the descent runs left to right
        for panel in (left, right):
            panel.set_ylim(-0.5, rolls.size - 0.5)
            panel.set_yticks(np.arange(rolls.size), [f"{roll:g}" for roll in rolls])
        left.set_xlabel("altitude H [km]")
        left.set_ylabel("initial roll rate ω_x [°/s] (one row per simulated rate)")
        left.set_title(
            f"Resonance map: {case['realisations_per_roll_rate']} tip-offs per roll rate, "
            f"descent {high:g} → {case['final_altitude_km']:.1f} km (median)"
        )
        left.legend(loc="upper left", fontsize=8, framealpha=0.9)

        for key, name, color in (("jump", "jumps", "C3"), ("exceed", None, "C0")):
            fraction = np.array([np.nan if e[f"{key}_fraction"] is None else e[f"{key}_fraction"] for e in entries])
            ci = np.array([[np.nan, np.nan] if e[f"{key}_ci"][0] is None else e[f"{key}_ci"] for e in entries])
            label = (
                f"envelope jumps by > {case['threshold_deg']:g}° within {case['window_orbits']:g} orbits"
                if name
                else f"envelope exceeds α* = {case['alpha_star_deg']:g}°"
            )
            right.errorbar(
                fraction,
                np.arange(rolls.size),
                xerr=np.abs(np.stack([fraction - ci[:, 0], ci[:, 1] - fraction])),
                fmt="o-",
                color=color,
                capsize=3,
                label=label,
            )
        clear, closed = case["largest_clear_roll_rate_deg_s"], case["closed_form_clear_below_deg_s"]
        marks = (
            (clear, _clear_text(case), "0.3", ":", 0.98, "right"),
            (
                closed,
                f"closed form: below {closed:.2f} °/s\nno curve is met" if closed else "",
                "C2",
                "--",
                0.3,
                "left",
            ),
        )
        for value, text, color, style, x, side in marks:
            if value is None:
                continue
            right.axhline(_row_position(value, rolls), color=color, ls=style, lw=1.2)
            right.annotate(
                text,
                (x, _row_position(value, rolls)),
                xycoords=("axes fraction", "data"),
                ha=side,
                va="bottom",
                fontsize=8,
                color=color,
            )
        right.set_xlim(-0.02, 1.02)
        right.set_xlabel("fraction of realisations (95 % interval)")
        right.set_ylabel("initial roll rate ω_x [°/s]")
        right.set_title("Jumps and losses in the descent")
        right.legend(loc="upper right", fontsize=8, framealpha=0.9)
    path = results_dir / file_name
    figure.savefig(path, dpi=130)
    return path
