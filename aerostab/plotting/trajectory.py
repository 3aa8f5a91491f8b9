"""Figure of a ``trajectory`` results folder: α(t) with α_max marked, and the body rates."""

from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.plotting.names import TUMBLING_THRESHOLD_DEG, atmosphere_name, readable_label, spacecraft_name
from aerostab.results import read_table


def _case_rows(table, labels):
    if "case" not in table:
        return {labels[0]: np.ones(len(table["t_s"]), dtype=bool)}
    return {label: table["case"] == label for label in labels}


def swing_text(alpha_max_deg: float, threshold_deg: float) -> str:
    """What α_max says: ``tumbles`` only at or above the tumbling threshold, else ``swings to …``."""
    if alpha_max_deg >= threshold_deg:
        return f"tumbles (α_max ≥ {threshold_deg:g}°)"
    return f"swings to {alpha_max_deg:.1f}°, below the {threshold_deg:g}° tumbling threshold"


def plot_trajectory(results_dir, file_name: str = "trajectory.png") -> Path:
    """Draw ``trajectory.png`` from ``trajectory.csv`` and ``trajectory_cases.csv`` in ``results_dir``.

    α_max is marked and worded against the tumbling threshold: the study's
    ``analytic.tumbling_threshold_deg`` where it has one, else 175° (the Monte Carlo convention,
    docs/models.md#monte-carlo-conventions).
    """
    results_dir = Path(results_dir)
    table = read_table(results_dir / "trajectory.csv")
    cases = read_table(results_dir / "trajectory_cases.csv")
    study_path = results_dir / "study.yaml"
    study = yaml.safe_load(study_path.read_text(encoding="utf-8")) if study_path.exists() else {}
    study = study or {}
    threshold = float((study.get("analytic") or {}).get("tumbling_threshold_deg", TUMBLING_THRESHOLD_DEG))
    labels = [str(label) for label in np.atleast_1d(cases["label"])]
    rows = _case_rows(table, labels)

    figure = Figure(figsize=(9.0, 10.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(4, 1, sharex=True)
    many = len(labels) > 1
    for index, label in enumerate(labels):
        mask = rows[label]
        t = table["t_s"][mask]
        alpha_max = float(np.atleast_1d(cases["alpha_max_deg"])[index])
        name = readable_label(study, label) or label
        text = f"{name}: {swing_text(alpha_max, threshold)}" if many and np.isfinite(alpha_max) else name
        (line,) = axes[0].plot(t, table["alpha_deg"][mask], lw=1.0, label=text if many else "α")
        if np.isfinite(alpha_max):
            t_max = float(np.atleast_1d(cases["alpha_max_time_s"])[index])
            axes[0].plot(
                [t_max],
                [alpha_max],
                marker="v",
                ls="none",
                color=line.get_color(),
                ms=7,
                label=f"α_max = {alpha_max:.2f}° at {t_max:.0f} s: {swing_text(alpha_max, threshold)}"
                if not many
                else None,
            )
            axes[0].axhline(alpha_max, color=line.get_color(), lw=0.6, ls=":")
        for axis_index, column in enumerate(("wx_deg_s", "wy_deg_s", "wz_deg_s")):
            axes[axis_index + 1].plot(
                t, table[column][mask], lw=1.0, color=line.get_color(), label=label if many else None
            )
    axes[0].axhline(threshold, color="0.3", lw=0.9, ls="--", label=f"tumbling threshold {threshold:g}°")
    axes[0].set_ylabel("angle of attack α [deg]")
    axes[0].set_ylim(0.0, 180.0)
    axes[0].set_yticks(np.arange(0, 181, 30))
    for axis, name in zip(axes[1:], ("x", "y", "z"), strict=True):
        axis.set_ylabel(f"ω_{name} [deg/s]")
    axes[-1].set_xlabel("time t [s]")
    for axis in axes:
        axis.grid(True, lw=0.4, alpha=0.6)
    legend_size = "small" if len(labels) <= 8 else "x-small"
    axes[0].legend(
        fontsize=legend_size,
        ncol=1 if len(labels) <= 8 else 2,
        title="α_max: ▼" if many else None,
        loc="lower left",
        bbox_to_anchor=(0.0, 1.01),  # above the panel: α fills it everywhere
        frameon=False,
    )
    where = [spacecraft_name(study, "")] if study else []
    altitude = (study.get("orbit") or {}).get("altitude_km")
    if altitude is not None:
        where.append(f"H = {altitude:g} km")
    if study:
        where.append(atmosphere_name(study))
    suffix = f"\n{', '.join(part for part in where if part)}" if any(where) else ""
    figure.suptitle(f"Spatial angle of attack and body rates (relative to inertial space){suffix}")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
