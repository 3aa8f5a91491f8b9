"""The B-dot calibration figure: damping time against the dipole limit or the gain, from the saved tables
(``detumbling_cases.csv``, ``damping_table.csv``), beside the paper's ranges."""

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.results import read_table

#: The parameters a calibration sweeps: column → (axis label, legend name, unit).
SWEPT = {
    "dipole_limit_A_m2": ("dipole limit per axis m_max [A·m²]", "m_max", "A·m²"),
    "gain": ("B-dot gain k [A·m²·s/T]", "k", "A·m²·s/T"),
}

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _groups(cases, column: str) -> dict[tuple, np.ndarray]:
    """Rows per (ω0, Δm, Δctr and every other swept column) whose ``column`` takes two or more values."""
    others = [name for name in SWEPT if name != column and name in cases]
    keys = [
        tuple(float(cases[name][i]) for name in ("omega0_deg_s", "dt_measure_s", "dt_control_s", *others))
        for i in range(len(cases["label"]))
    ]
    groups = {}
    for key in dict.fromkeys(keys):
        rows = np.array([k == key for k in keys])
        if np.all(np.isfinite(key)) and len(np.unique(cases[column][rows])) >= 2:
            groups[key] = rows
    return groups


def plot_damping_calibration(results_dir, file_name: str = "damping_calibration.png") -> Path | None:
    """Median damping time (5–95 % bars) against the dipole limit or the gain, one line per (ω0, Δm, Δctr),
    the paper's range shaded for the paper's cyclogram; one panel per swept parameter. None when no initial
    rate and cyclogram has cases that differ in either."""
    results_dir = Path(results_dir)
    cases = read_table(results_dir / "detumbling_cases.csv", text_columns=("label",))
    table = read_table(results_dir / "damping_table.csv", text_columns=("label",))
    panels = {column: _groups(cases, column) for column in SWEPT if column in cases}
    panels = {column: groups for column, groups in panels.items() if groups}
    if not panels:
        return None
    paper = {
        str(label): (low, high)
        for label, low, high in zip(
            np.atleast_1d(table["label"]), table["paper_damping_min_s"], table["paper_damping_max_s"], strict=True
        )
    }
    figure = Figure(figsize=(6.4 * len(panels), 5.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = np.atleast_1d(figure.subplots(1, len(panels), squeeze=False)[0])
    for axis, (column, groups) in zip(axes, panels.items(), strict=True):
        label_text, _, _ = SWEPT[column]
        for index, (key, rows) in enumerate(groups.items()):
            color = COLORS[index % len(COLORS)]
            order = np.argsort(cases[column][rows])
            x = cases[column][rows][order]
            median = cases["damping_time_s"][rows][order]
            low, high = cases["damping_q05_s"][rows][order], cases["damping_q95_s"][rows][order]
            omega0, measure, control = key[:3]
            name = f"ω0 = {omega0:g} °/s, Δm = {measure:g} s, Δctr = {control:g} s"
            axis.errorbar(
                x,
                median,
                yerr=[np.where(np.isfinite(low), median - low, 0.0), np.where(np.isfinite(high), high - median, 0.0)],
                color=color,
                marker="o",
                ms=4,
                lw=1.3,
                capsize=3,
                label=f"{name}: median, 5–95 %",
            )
            ranges = {paper.get(str(label)) for label in np.atleast_1d(cases["label"])[rows]}
            ranges = [r for r in ranges if r is not None and np.all(np.isfinite(r))]
            if ranges:
                text = f"the paper's range at ω0 = {omega0:g} °/s"
                axis.axhspan(*ranges[0], color=color, alpha=0.15, lw=0, label=text)
        axis.set_xscale("log")
        axis.set_xlabel(label_text)
        axis.set_ylabel("damping time [s]")
        axis.set_ylim(bottom=0.0)
        axis.grid(True, which="both", lw=0.4, alpha=0.6)
        axis.legend(fontsize="x-small")
        axis.set_title(f"Damping time against the {label_text.split(' [')[0]}", fontsize="medium")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
