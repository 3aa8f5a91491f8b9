"""Figures of the magnetic kinds (``bdot``, ``hysteresis``) from their saved tables: |ω|(t), α(t),
the damping-time table and the damping-time distribution (paper Figs. 10, 12-14)."""

import json
from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from aerostab.plotting.names import (
    case_value,
    orbital_period_s,
    orbits_text,
    rates_text,
    readable_label,
    spacecraft_name,
)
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


#: The paper's wrong cyclogram: with (Δm, Δctr) = (3 s, 5 s) the satellite spins up from 40 and
#: 50 °/s to 72 and 78 °/s in three orbits (docs/models.md#magnetic-control). Drawn as labelled
#: marks on a case with that cyclogram, that initial rate and a horizon within 10 % of three orbits.
PAPER_SPIN_UP_DEG_S = {(3.0, 5.0): {40.0: 72.0, 50.0: 78.0}}
PAPER_SPIN_UP_ORBITS = 3.0

#: Rates spanning fewer decades than this are drawn on a linear axis (readable to a few °/s).
LINEAR_RATE_DECADES = 2.0


def _rate_axis(axis, log: bool) -> None:
    """|ω| axis: logarithmic with ticks 1, 2, 5 × 10^k written as numbers, or linear from 0."""
    if log:
        axis.set_yscale("log")
        axis.yaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
        axis.yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
        axis.yaxis.set_minor_formatter(NullFormatter())
    else:  # the caller sets the lower limit 0 once everything is drawn (a limit stops the autoscaling)
        axis.yaxis.set_major_locator(MaxNLocator(nbins=10, steps=[1, 2, 5, 10]))


def _spans_decades(series_list, columns) -> bool:
    """Whether the rates drawn span at least :data:`LINEAR_RATE_DECADES` decades."""
    values = np.concatenate([np.ravel(part[c]) for part in series_list for c in columns if c in part] or [[1.0]])
    values = values[np.isfinite(values) & (values > 0)]
    return values.size > 0 and np.log10(values.max() / max(values.min(), RATE_FLOOR_DEG_S)) >= LINEAR_RATE_DECADES


def _paper_marks(axis, study, cases, members, labels, pair_of, omega0, t_end) -> None:
    """The paper's spin-up rates (:data:`PAPER_SPIN_UP_DEG_S`) as labelled marks over the last part of the run."""
    drawn = set()
    for index in members:
        rate = PAPER_SPIN_UP_DEG_S.get(pair_of[index], {}).get(float(omega0[index]))
        horizon = case_value(study, labels[index], "simulation.horizon_s")
        period = orbital_period_s(study, labels[index])
        if rate is None or horizon is None or rate in drawn:
            continue
        if not abs(float(horizon) / period - PAPER_SPIN_UP_ORBITS) <= 0.1 * PAPER_SPIN_UP_ORBITS:
            continue
        drawn.add(rate)
        measure, control = pair_of[index]
        axis.plot([0.55 * t_end, t_end], [rate, rate], color="0.15", lw=1.6, ls=(0, (6, 2)))
        axis.annotate(
            f"paper: {rate:g} °/s after {PAPER_SPIN_UP_ORBITS:g} orbits ({measure:g} s, {control:g} s)",
            (0.55 * t_end, rate),
            xytext=(0, 3),
            textcoords="offset points",
            va="bottom",
            fontsize="small",
        )


def _study(results_dir: Path) -> dict:
    return yaml.safe_load((results_dir / "study.yaml").read_text(encoding="utf-8")) or {}


def _summary(results_dir: Path) -> dict:
    path = results_dir / "summary.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}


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


def _short_label(cases, index: int, study: dict, label: str | None = None) -> str:
    """The case's label for a legend; for the one case of a study without cases (labelled with the
    study's name) its tip-off and cyclogram; for the long labels of a sweep its initial rate and cyclogram."""
    label = str(cases["label"][index]) if label is None else label
    cyclogram = f"Δm = {cases['dt_measure_s'][index]:g} s, Δctr = {cases['dt_control_s'][index]:g} s"
    if label == study.get("name") and not study.get("cases"):
        tip_off = rates_text(study)
        return (f"{tip_off},\n" if tip_off else "") + cyclogram
    if len(label) <= 40:
        return readable_label(study, label)
    omega0 = cases["omega0_deg_s"][index]
    return (f"ω0 = {omega0:g} °/s, " if np.isfinite(omega0) else "") + cyclogram


def _status(cases, index: int) -> str:
    damping = cases["damping_time_s"][index]
    if bool(cases["spun_up"][index]):
        return "spin-up"
    if np.isfinite(damping):
        many = int(np.atleast_1d(cases["realisations"])[index]) > 1
        return f"median damping time {damping:.0f} s" if many else f"damped at {damping:.0f} s"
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
    log = _spans_decades(series, ("rate_deg_s", "rate_q05_deg_s", "rate_q95_deg_s"))
    t_end = max((float(np.max(part["t_s"])) for part in series if part["t_s"].size), default=1.0)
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
                text = f"{_short_label(cases, index, study)}: {_status(cases, index)}"
            _draw_rate(axis, part, labels[index], color, bool(many[index]), text)
            _mark_outcome(axis, part, cases, index, color, threshold)
            if bool(cases["spun_up"][index]) and len(members) <= 4 and part["t_s"].size:
                final = float(part["rate_deg_s"][-1])
                axis.annotate(
                    f"{final:.1f} °/s",
                    (float(part["t_s"][-1]), final),
                    xytext=(-6, -6),
                    textcoords="offset points",
                    ha="right",
                    va="top",
                    fontsize="small",
                    color=color,
                )
        if threshold is not None:
            label = f"threshold {threshold:g} °/s" if panel_index == 0 or not by_pair else None
            axis.axhline(threshold, color="black", lw=0.8, ls="--", label=label)
        _paper_marks(axis, study, cases, members, labels, pair_of, omega0, t_end)
        _rate_axis(axis, log)
        axis.grid(True, which="both", lw=0.3, alpha=0.6)
        if rate is not None:
            axis.set_title(f"ω0 = {rate:g} °/s", fontsize="medium")
        if by_pair and len(pairs) > 4:
            pass  # one legend below the panels, drawn after them
        elif panel_index == 0 or not by_pair:
            axis.legend(fontsize="x-small" if len(members) > 6 else "small", loc="best")
    if by_pair and len(pairs) > 4:
        figure.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=5, fontsize="small")
    if not log:
        axes[0].set_ylim(0.0, 1.06 * axes[0].get_ylim()[1])  # shared: all panels; room for the marks' labels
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
    altitude = case_value(study, None, "orbit.altitude_km")
    where = f": {spacecraft_name(study)}" + (f", H = {altitude:g} km" if altitude is not None else "")
    title = f"Angular rate during magnetic detumbling{where}" + ("\n(" + "; ".join(notes) + ")" if notes else "")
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
    pairs = sorted({(float(m), float(c)) for m, c in zip(table["dt_measure_s"], table["dt_control_s"], strict=True)})
    many = len(pairs) > 6  # the legend goes beside the axes, where it hides no line
    figure = Figure(figsize=(11.0 if many else 8.0, 5.4), layout="constrained")
    FigureCanvasAgg(figure)
    axis = figure.subplots()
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
    comparison = _summary(results_dir).get("paper_comparison") or []
    for index, row in enumerate(comparison):
        low, high = row["paper"]["damping_time_s"]
        axis.plot(
            [row["omega0_deg_s"]] * 2,
            [low, high],
            color="0.25",
            lw=5,
            alpha=0.35,
            solid_capstyle="butt",
            label="the paper's range at its recommended cyclogram" if index == 0 else None,
        )
    axis.set_xlabel("initial rate ω0 [deg/s]")
    axis.set_ylabel("damping time [s]")
    axis.set_ylim(bottom=0.0)
    axis.grid(True, lw=0.4, alpha=0.6)
    if many:
        axis.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    else:
        axis.legend(fontsize="small")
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
    cases = read_table(results_dir / "detumbling_cases.csv", text_columns=("label",))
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
        text = f"{_short_label(cases, index, study, str(label))}: n = {values.size}"
        text += f", damped {100 * damped.size / values.size:.0f} %"
        if np.isfinite(median):
            text += f", median {median:.0f} s"
        axis.step(x, y, where="post", color=color, lw=1.4, label=text)
    axis.set_xlabel("damping time [s]")
    axis.set_ylabel("fraction of realisations damped by then [-]")
    axis.set_ylim(0.0, 1.02)
    axis.set_xlim(left=0.0)
    axis.grid(True, lw=0.4, alpha=0.6)
    axis.legend(fontsize="small", loc="lower right")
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


#: Width of the running window of the α envelope, in orbits.
ALPHA_ENVELOPE_ORBITS = 0.25


def _running_extremes(values: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Running minimum and maximum over a centred window of ``width`` samples (the ends padded)."""
    if width <= 1 or values.size == 0:
        return values, values
    half = width // 2
    padded = np.pad(values, (half, width - 1 - half), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, width)
    return windows.min(axis=1), windows.max(axis=1)


def plot_hysteresis(results_dir, file_name: str = "hysteresis.png") -> Path:
    """|ω|(t) and α(t) per case from ``detumbling.csv`` and ``hysteresis_cases.csv`` (paper Figs. 13, 14).

    Cases of different horizons (rods alone over many orbits, B-dot over a few) get a column each
    (longest first), the rate above the angle of attack, each case's settling window shaded. α is
    drawn as its envelope, the running minimum-maximum over a quarter orbit (the swings of α are
    shorter than the samples can follow at tens of °/s), its running maximum as a line. One legend
    below the panels.
    """
    results_dir = Path(results_dir)
    cases, series = read_detumbling(results_dir, "hysteresis_cases.csv")
    study = _study(results_dir)
    threshold = _threshold(study)
    labels = [str(label) for label in np.atleast_1d(cases["label"])]
    ends = [float(np.max(part["t_s"])) for part in series]
    horizons = sorted(set(ends), reverse=True)[:3]
    columns = len(horizons)
    figure = Figure(figsize=(6.0 * columns + 1.5, 8.6), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, columns, squeeze=False)
    orbital = np.atleast_1d(cases["orbital_rate_deg_s"])
    period_s = 360.0 / orbital[0] if orbital.size and np.isfinite(orbital[0]) and orbital[0] > 0 else np.nan
    handles = []
    for column, horizon in enumerate(horizons):
        rate_axis, alpha_axis = axes[0, column], axes[1, column]
        members = [i for i, end in enumerate(ends) if end == horizon or (column == columns - 1 and end < horizon)]
        for index in members:
            label = labels[index]
            color = _color(index, len(labels))
            part = series[index]
            many = bool(np.atleast_1d(cases["realisations"])[index] > 1)
            settle = cases["settling_angle_deg"][index]
            trim = cases["trim_angle_deg"][index] if "trim_angle_deg" in cases else np.nan
            residual = cases["residual_rate_deg_s"][index]
            window = cases["settling_window_s"][index]
            text = label
            if np.isfinite(settle):
                over = f" over the last {orbits_text(window, period_s)}" if np.isfinite(window) else ""
                trimmed = f"trim α = {trim:.1f}° (median), " if np.isfinite(trim) else ""
                text += f": {trimmed}α ≤ {settle:.1f}°, mean |ω| = {residual:.3g} °/s{over}"
            _draw_rate(rate_axis, part, label, color, many, text)
            handles.append(Line2D([], [], color=color, lw=1.6, label=text))
            alpha = part["alpha_q50_deg"] if many else part["alpha_deg"]
            t = part["t_s"]
            step = float(np.median(np.diff(t))) if t.size > 1 else 1.0
            width = int(round(ALPHA_ENVELOPE_ORBITS * period_s / step)) if np.isfinite(period_s) else 1
            low, high = _running_extremes(alpha, width)
            alpha_axis.fill_between(t, low, high, color=color, alpha=0.14, lw=0)
            alpha_axis.plot(t, high, color=color, lw=1.3)
            alpha_axis.plot(t, low, color=color, lw=0.7)
            if np.isfinite(trim):
                alpha_axis.axhline(trim, color=color, lw=0.9, ls=":")
            if np.isfinite(window) and t.size:
                end = float(t[-1])
                for axis in (rate_axis, alpha_axis):
                    axis.axvspan(max(0.0, end - window), end, color=color, alpha=0.08, lw=0)
        if threshold is not None:
            rate_axis.axhline(threshold, color="black", lw=0.8, ls="--")
        if orbital.size and np.isfinite(orbital[0]):
            rate_axis.axhline(orbital[0], color="0.4", lw=0.8, ls="-.")
        _rate_axis(rate_axis, True)
        alpha_axis.set_ylim(0.0, 180.0)
        alpha_axis.set_yticks(np.arange(0, 181, 30))
        alpha_axis.set_xlabel("time t [s]")
        for axis in (rate_axis, alpha_axis):
            axis.grid(True, which="both", lw=0.3, alpha=0.6)
    if threshold is not None:
        handles.append(Line2D([], [], color="black", lw=0.8, ls="--", label=f"rate threshold {threshold:g} °/s"))
    if orbital.size and np.isfinite(orbital[0]):
        handles.append(Line2D([], [], color="0.4", lw=0.8, ls="-.", label=f"orbital rate {orbital[0]:.3g} °/s"))
    quarter = f"{ALPHA_ENVELOPE_ORBITS:g} orbit" + (
        f" ({ALPHA_ENVELOPE_ORBITS * period_s:.0f} s)" if np.isfinite(period_s) else ""
    )
    handles.append(Patch(color="0.5", alpha=0.35, lw=0, label=f"α: running min-max over {quarter}"))
    handles.append(Line2D([], [], color="0.3", lw=0.9, ls=":", label="trim angle: median α in the shaded window"))
    figure.legend(handles=handles, loc="outside lower center", ncol=2, fontsize="small", frameon=False)
    axes[0, 0].set_ylabel("|ω| (inertial) [deg/s]")
    axes[1, 0].set_ylabel("angle of attack α [deg]")
    figure.suptitle("Hysteresis rods: angular rate and angle of attack (settling windows shaded)")
    path = results_dir / file_name
    figure.savefig(path, dpi=110)
    return path
