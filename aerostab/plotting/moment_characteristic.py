"""Figure of a ``moment_characteristic`` results folder: one panel per k_s, moments (1)-(7) against α."""

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.results import read_table

#: column → (legend, line style), in the order of the legend. (1) at φ = 0 coincides with (5): (5) is
#: drawn as a wide pale band, (1) at φ = 0 as open circles on it, so both show.
_STYLES = {
    "moment_eq1_phi45": ("(1) spatial, φ = 45°", dict(color="0.0", lw=1.6, ls="-")),
    "moment_eq2": ("(2) averaged over φ", dict(color="tab:blue", lw=1.6, ls="-")),
    "moment_eq3": ("(3) a_nk sin α, fit of (2)", dict(color="tab:blue", lw=1.4, ls="--")),
    "moment_eq5": (
        "(5) resonant decomposition, mean part (wide band)",
        dict(color="tab:red", lw=5.0, ls="-", alpha=0.35, solid_capstyle="butt", zorder=2),
    ),
    "moment_eq1_phi0": (
        "(1) spatial, φ = 0 (○ every 10°: equals (5))",
        dict(color="0.0", ls="none", marker="o", ms=4.5, mfc="white", mew=1.0, markevery=10, zorder=4),
    ),
    "moment_eq7": ("(7) m_nk sin α, fit of (5)", dict(color="tab:red", lw=1.4, ls="--")),
}


def plot_moment_characteristic(results_dir, file_name: str = "moment_characteristic.png") -> Path:
    """Draw ``moment_characteristic.png`` from ``moment_characteristic.csv`` and ``moment_coefficients.csv``."""
    results_dir = Path(results_dir)
    table = read_table(results_dir / "moment_characteristic.csv")
    coefficients = read_table(results_dir / "moment_coefficients.csv")
    k_values = np.atleast_1d(coefficients["k_s"])
    figure = Figure(figsize=(4.2 * len(k_values) + 0.6, 5.2), layout="constrained")
    FigureCanvasAgg(figure)
    axes = np.atleast_1d(figure.subplots(1, len(k_values), sharey=True))
    for index, (axis, k_s) in enumerate(zip(axes, k_values, strict=True)):
        rows = table["k_s"] == k_s
        alpha = table["alpha_deg"][rows]
        step = float(alpha[1] - alpha[0]) if alpha.size > 1 else 10.0
        for column, (label, style) in _STYLES.items():
            if "markevery" in style:  # a marker every 10°, whatever the grid of α
                style = {**style, "markevery": max(1, round(10.0 / step))}
            axis.plot(alpha, table[column][rows], label=label if index == 0 else None, **style)
        a_nk = np.atleast_1d(coefficients["a_nk"])[index]
        m_nk = np.atleast_1d(coefficients["m_nk"])[index]
        axis.text(0.5, 0.96, f"a_nk = {a_nk:.3f},  m_nk = {m_nk:.3f}", transform=axis.transAxes, ha="center", va="top")
        axis.axhline(0.0, color="0.6", lw=0.6)
        axis.set_title(f"k_s = {k_s:g}")
        axis.set_xlabel("angle of attack α [deg]")
        axis.set_xlim(0.0, 180.0)
        axis.set_xticks(np.arange(0, 181, 30))
        axis.grid(True, lw=0.4, alpha=0.6)
    figure.legend(loc="outside lower center", ncol=3, fontsize="small", frameon=False)
    axes[0].set_ylabel("moment M_α / |m0| [-]  (negative: restoring)")
    figure.suptitle("Aerodynamic moment characteristic of a box in free-molecular flow, paper eqs. (1)-(7)")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
