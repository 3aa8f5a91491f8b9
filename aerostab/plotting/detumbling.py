"""Figures of the magnetic kinds (``bdot``, ``hysteresis``) from their saved tables: |ω|(t), α(t),
the damping-time table and the damping-time distribution (paper Figs. 10, 12-14)."""

from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerostab.results import read_table

#: Lowest rate drawn on the logarithmic axes [°/s].
RATE_FLOOR_DEG_S = 1e-3
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray")


def _color(index: int, count: int):
    """Colour ``index`` of ``count``: the list above, or matplotlib's 20-colour cycle for more curves."""
    if count <= len(COLORS):
        return COLORS[index % len(COLORS)]
    from matplotlib import colormaps

    return colormaps["tab20"](index % 20)


def _study(results_dir: Path) -> dict:
    return yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8")) or {}


def _threshold(study: dict) -> float | None:
    return (study.get("detumbling") or {}).get("rate_threshold_deg_s")


def read_detumbling(results_dir, cases_file: str = "detumbling_cases.csv") -> tuple[dict, list[dict]]:
    """The cases table and, per row of it, that case's rows of ``detumbling.csv``.

    ``detumbling.csv`` names the case of each row by ``case_index``, the case's index in the study,
    which is the ``case_index`` column of the cases table (``cases_file``: ``detumbling_cases.csv``, or
    the kind's own ``hysteresis_cases.csv``). Folders written before that index, with the label on
    every row of ``detumbling.csv``, are read by label. Returns ``(cases, series)``: ``cases``
    column → array as :func:`aerostab.results.read_table` gives it, ``series[i]`` column → array
    for row ``i`` of ``cases`` (in file order; without the ``case_index`` and ``label`` columns).
    """
    results_dir = Path(results_dir)
    cases = read_table(results_dir / cases_file, text_columns=("label",))
    table = read_table(results_dir / "detumbling.csv", text_columns=("label",))
    labels = [str(label) for label in np.atleast_1d(cases["label"])]
    if "case_index" in table:
        numbers = np.atleast_1d(cases["case_index"]).astype(int) if "case_index" in cases else np.arange(len(labels))
        keys, row_keys = numbers.tolist(), table["case_index"].astype(int)
    else:
        keys, row_keys = labels, table["label"]
    unknown = sorted(set(np.unique(row_keys).tolist()) - set(keys), key=str)
    if unknown:
        raise ValueError(f"{results_dir / 'detumbling.csv'}: rows of cases {unknown} not in {cases_file}")
    columns = [name for name in table if name not in ("case_index", "label")]
    series = []
    for key in keys:
        rows = row_keys == key
        series.append({name: table[name][rows] for name in columns})
    return cases, series


def _draw_rate(axis, series, label, color, many_realisations: bool, text: str):
    t = series["t_s"]
    if many_realisations:
        low = np.maximum(series["rate_q05_deg_s"], RATE_FLOOR_DEG_S)
        high = np.maximum(series["rate_q95_deg_s"], RATE_FLOOR_DEG_S)
        axis.fill_between(t, low, high, color=color, alpha=0.2, lw=0)
        axis.plot(t, np.maximum(series["rate_q50_deg_s"], RATE_FLOOR_DEG_S), color=color, lw=1.2, label=text)
    else:
        axis.plot(t, np.maximum(series["rate_deg_s"], RATE_FLOOR_DEG_S), color=color, lw=1.1, label=text)


def _short_label(cases, index: int) -> str:
    """The case's label, or (for the long labels of a sweep) its initial rate and cyclogram."""
    label = str(cases["label"][index])
    if len(label) <= 40:
        return label
    text = f"Δm = {cases['dt_measure_s'][index]:g} s, Δctr = {cases['dt_control_s'][index]:g} s"
    omega0 = cases["omega0_deg_s"][index]
    return (f"ω0 = {omega0:g} °/s, " if np.isfinite(omega0) else "") + text


def _status(cases, index: int) -> str:
    damping = cases["damping_time_s"][index]
    if bool(cases["spun_up"][index]):
        return "spin-up"
    if np.isfinite(damping):
        return f"damped at {damping:.0f} s"
    return "not damped"


def _mark_outcome(axis, series, cases, index, color, threshold):
    """A tick where the rate settles below the threshold, a cross at the end of a spin-up."""
    damping = cases["damping_time_s"][index]
    if threshold is not None and np.isfinite(damping):
        axis.plot([damping], [threshold], marker="|", ms=12, mew=2.0, color=color, ls="none")
    if bool(cases["spun_up"][index]) and series["t_s"].size:
        axis.plot(
            [series["t_s"][-1]],
            [max(series["rate_deg_s"][-1], RATE_FLOOR_DEG_S)],
            marker="x",
            ms=8,
            mew=2.0,
            color=color,
            ls="none",
        )


def plot_detumbling_rate(results_dir, file_name: str = "detumbling_rate.png") -> Path:
    """|ω|(t) per case from ``detumbling.csv`` and ``detumbling_cases.csv``.

    With several initial rates and several cases each (a sweep), one panel per initial rate, one
    colour per cyclogram (Δm, Δctr) across the panels and one legend; a tick marks where each
    rate settles below the threshold, a cross the end of a spin-up.
    """
    results_dir = Path(results_dir)
    cases, series = read_detumbling(results_dir)
    study = _study(results_dir)
    threshold = _threshold(study)
    labels = [str(label) for label in np.atleast_1d(cases["label"])]
    omega0 = np.atleast_1d(cases["omega0_deg_s"])
    rates = sorted({float(w) for w in omega0 if np.isfinite(w)})
    panels = rates if len(rates) > 1 and len(labels) > len(rates) else [None]
    pair_of = [(float(m), float(c)) for m, c in zip(cases["dt_measure_s"], cases["dt_control_s"], strict=True)]
    pairs = list(dict.fromkeys(pair_of))
    # one colour per cyclogram across the panels when each panel holds each cyclogram at most once
    by_pair = panels[0] is not None and all(
        len({pair_of[i] for i in range(len(labels)) if omega0[i] == rate}) == int(np.sum(omega0 == rate))
        for rate in rates
    )
    columns = min(3, len(panels))
    rows = int(np.ceil(len(panels) / columns))
    figure = Figure(figsize=(5.0 * columns + 1.0, 3.6 * rows + 0.8), layout="constrained")
    FigureCanvasAgg(figure)
    axes = np.atleast_1d(figure.subplots(rows, columns, sharex=True, sharey=True, squeeze=False)).ravel()
    many = np.atleast_1d(cases["realisations"]) > 1
    for panel_index, rate in enumerate(panels):
        axis = axes[panel_index]
        members = [i for i in range(len(labels)) if rate is None or omega0[i] == rate]
        for count, index in enumerate(members):
            part = series[index]
            if by_pair:
                pair = pair_of[index]
                color = _color(pairs.index(pair), len(pairs))
                text = f"Δm = {pair[0]:g} s, Δctr = {pair[1]:g} s" if panel_index == 0 else None
            else:
                color = _color(count, len(members))
                text = f"{_short_label(cases, index)}: {_status(cases, index)}"
            _draw_rate(axis, part, labels[index], color, bool(many[index]), text)
            _mark_outcome(axis, part, cases, index, color, threshold)
        if threshold is not None:
            label = f"threshold {threshold:g} °/s" if panel_index == 0 or not by_pair else None
            axis.axhline(threshold, color="black", lw=0.8, ls="--", label=label)
        axis.set_yscale("log")
        axis.grid(True, which="both", lw=0.3, alpha=0.6)
        if rate is not None:
            axis.set_title(f"ω0 = {rate:g} °/s", fontsize="medium")
        if panel_index == 0 or not by_pair:
            axis.legend(fontsize="x-small" if len(members) > 6 else "small", loc="best")
    for axis in axes[len(panels) :]:
        axis.set_visible(False)
    for axis in axes[(rows - 1) * columns :]:
        axis.set_xlabel("time t [s]")
    for axis in axes[::columns]:
        axis.set_ylabel("|ω| (inertial) [deg/s]")
    notes = []
    if many.any():
        notes.append("median and 5-95 % band over the realisations")
    if panels[0] is not None:
        notes.append("|: settled below the threshold, x: spun up")
    title = "Angular rate during magnetic detumbling" + ("\n(" + "; ".join(notes) + ")" if notes else "")
    figure.suptitle(title, fontsize="medium")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path


def plot_damping_table(results_dir, file_name: str = "damping_table.png") -> Path | None:
    """Damping time against initial rate per (Δm, Δctr) from ``damping_table.csv`` (None with fewer than two rates)."""
    results_dir = Path(results_dir)
    table = read_table(results_dir / "damping_table.csv")
    omega0 = np.atleast_1d(table["omega0_deg_s"])
    if len({float(w) for w in omega0 if np.isfinite(w)}) < 2:
        return None
    study = _study(results_dir)
    horizon = float((study.get("simulation") or {}).get("horizon_s", np.nan))
    figure = Figure(figsize=(8.0, 5.4), layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
    pairs = sorted({(float(m), float(c)) for m, c in zip(table["dt_measure_s"], table["dt_control_s"], strict=True)})
    top = horizon if np.isfinite(horizon) else np.nanmax(table["damping_time_s"])
    markers = ("o", "s", "^", "D", "v", "P", "X", "*")
    for index, (measure, control) in enumerate(pairs):
        rows = (table["dt_measure_s"] == measure) & (table["dt_control_s"] == control) & np.isfinite(omega0)
        order = np.argsort(omega0[rows])
        x = omega0[rows][order]
        y = table["damping_time_s"][rows][order]
        spun = np.atleast_1d(table["spun_up"])[rows][order]
        color = _color(index, len(pairs))
        marker = markers[(index // 20) % len(markers)]
        good = np.isfinite(y) & ~spun
        axis.plot(
            x[good],
            y[good],
            marker=marker,
            ms=4,
            lw=1.2,
            color=color,
            label=f"Δm = {measure:g} s, Δctr = {control:g} s",
        )
        axis.plot(x[spun], np.full(spun.sum(), top * 1.04), ls="none", marker="x", ms=7, color=color)
        never = ~np.isfinite(y) & ~spun
        axis.plot(x[never], np.full(never.sum(), top * 1.02), ls="none", marker=marker, mfc="none", ms=6, color=color)
    recommended = np.atleast_1d(table["recommended"]).astype(bool)
    axis.plot(
        omega0[recommended],
        table["damping_time_s"][recommended],
        ls="none",
        marker="o",
        ms=12,
        mfc="none",
        mec="black",
        label="recommended (fastest without spin-up)",
    )
    if np.isfinite(horizon):
        axis.axhline(horizon, color="0.4", lw=0.8, ls=":", label="horizon (open: not damped, x: spin-up)")
    axis.set_xlabel("initial rate ω0 [deg/s]")
    axis.set_ylabel("damping time [s]")
    axis.set_ylim(bottom=0.0)
    axis.grid(True, lw=0.4, alpha=0.6)
    axis.legend(fontsize="x-small" if len(pairs) > 6 else "small", ncol=2 if len(pairs) > 6 else 1)
    threshold = _threshold(study)
    axis.set_title(
        f"Damping time of B-dot detumbling to |ω| < {threshold:g} °/s" if threshold else "Damping time",
        fontsize="medium",
    )
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path


def plot_damping_time_distribution(results_dir, file_name: str = "damping_time_distribution.png") -> Path | None:
    """Empirical CDF of the damping time per case from ``samples.npz`` (None unless a case has several realisations)."""
    results_dir = Path(results_dir)
    cases = read_table(results_dir / "detumbling_cases.csv")
    if not np.any(np.atleast_1d(cases["realisations"]) > 1):
        return None
    with np.load(results_dir / "samples.npz") as saved:
        damping, failed, labels = saved["damping_time_s"], saved["failed"], saved["case_labels"]
    study = _study(results_dir)
    horizon = float((study.get("simulation") or {}).get("horizon_s", np.nan))
    figure = Figure(figsize=(8.0, 5.0), layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
    for index, label in enumerate(labels):
        n = int(np.atleast_1d(cases["realisations"])[index])
        values = damping[index, :n][~failed[index, :n]]
        if values.size == 0:
            continue
        damped = np.sort(values[np.isfinite(values)])
        cdf = np.arange(1, damped.size + 1) / values.size
        color = _color(index, len(labels))
        x = np.concatenate([[0.0], damped, [horizon if np.isfinite(horizon) else damped[-1] if damped.size else 0]])
        y = np.concatenate([[0.0], cdf, [cdf[-1] if cdf.size else 0.0]])
        median = np.quantile(np.where(np.isnan(values), np.inf, values), 0.5, method="inverted_cdf")
        text = f"{label}: n = {values.size}, damped {100 * damped.size / values.size:.0f} %"
        if np.isfinite(median):
            text += f", median {median:.0f} s"
        axis.step(x, y, where="post", color=color, lw=1.4, label=text)
    axis.set_xlabel("damping time [s]")
    axis.set_ylabel("fraction of realisations damped by then")
    axis.set_ylim(0.0, 1.02)
    axis.set_xlim(left=0.0)
    axis.grid(True, lw=0.4, alpha=0.6)
    axis.legend(fontsize="small", loc="upper left")
    threshold = _threshold(study)
    axis.set_title(
        "Distribution of the damping time"
        + (f" to |ω| < {threshold:g} °/s" if threshold else "")
        + "\n(the CDF stops short of 1 by the share not damped within the horizon)",
        fontsize="medium",
    )
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path


def plot_hysteresis(results_dir, file_name: str = "hysteresis.png") -> Path:
    """|ω|(t) and α(t) per case from ``detumbling.csv`` and ``hysteresis_cases.csv`` (paper Figs. 13, 14).

    Cases of different horizons (rods alone over many orbits, B-dot over a few) get a column each
    (longest first), the rate above the angle of attack, each case's settling window shaded.
    """
    results_dir = Path(results_dir)
    cases, series = read_detumbling(results_dir, "hysteresis_cases.csv")
    study = _study(results_dir)
    threshold = _threshold(study)
    labels = [str(label) for label in np.atleast_1d(cases["label"])]
    ends = [float(np.max(part["t_s"])) for part in series]
    horizons = sorted(set(ends), reverse=True)[:3]
    columns = len(horizons)
    figure = Figure(figsize=(6.0 * columns + 1.5, 8.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, columns, squeeze=False)
    orbital = np.atleast_1d(cases["orbital_rate_deg_s"])
    for column, horizon in enumerate(horizons):
        rate_axis, alpha_axis = axes[0, column], axes[1, column]
        members = [i for i, end in enumerate(ends) if end == horizon or (column == columns - 1 and end < horizon)]
        for index in members:
            label = labels[index]
            color = _color(index, len(labels))
            part = series[index]
            many = bool(np.atleast_1d(cases["realisations"])[index] > 1)
            settle = cases["settling_angle_deg"][index]
            residual = cases["residual_rate_deg_s"][index]
            text = label
            if np.isfinite(settle):
                text += f": α ≤ {settle:.1f}°, mean |ω| {residual:.3g} °/s at the end"
            _draw_rate(rate_axis, part, label, color, many, text)
            alpha = part["alpha_q50_deg"] if many else part["alpha_deg"]
            alpha_axis.plot(part["t_s"], alpha, color=color, lw=0.9, label=label)
            if np.isfinite(settle):
                alpha_axis.axhline(settle, color=color, lw=0.7, ls=":")
            window = cases["settling_window_s"][index]
            if np.isfinite(window) and part["t_s"].size:
                end = float(part["t_s"][-1])
                for axis in (rate_axis, alpha_axis):
                    axis.axvspan(max(0.0, end - window), end, color=color, alpha=0.08, lw=0)
        if threshold is not None:
            rate_axis.axhline(threshold, color="black", lw=0.8, ls="--", label=f"threshold {threshold:g} °/s")
        if orbital.size and np.isfinite(orbital[0]):
            rate_axis.axhline(orbital[0], color="0.4", lw=0.8, ls="-.", label=f"orbital rate {orbital[0]:.3g} °/s")
        rate_axis.set_yscale("log")
        alpha_axis.set_ylim(0.0, 180.0)
        alpha_axis.set_xlabel("time t [s]")
        for axis in (rate_axis, alpha_axis):
            axis.grid(True, which="both", lw=0.3, alpha=0.6)
            axis.legend(fontsize="small", loc="best")
    axes[0, 0].set_ylabel("|ω| (inertial) [deg/s]")
    axes[1, 0].set_ylabel("angle of attack α [deg]")
    figure.suptitle("Hysteresis rods: angular rate and angle of attack (settling windows shaded)")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
