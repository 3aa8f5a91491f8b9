"""The metrics, tables and summary entries of the magnetic kinds' runs (:mod:`aerostab.study.kinds.magnetic`)."""

import dataclasses

import numpy as np

from aerostab.control import metrics
from aerostab.study.kinds.base import KindOutputs
from aerostab.study.kinds.values import finite_or_none, nan_if_none

#: Quantiles of the damping-time distribution in summary.json.
DAMPING_QUANTILES = ("0.05", "0.25", "0.5", "0.75", "0.95")


@dataclasses.dataclass
class CaseRun:
    """The records of one case's realisations (numpy), and its metrics.

    Attributes:
        label, study: the case.
        omega0_deg_s: |ω0| the case starts from (None for a random magnitude).
        time_s: record times (n_records,) [s] (cycle starts).
        rate_deg_s, alpha_deg: |ω| (inertial) and α (n_realisations, n_records).
        kinetic_energy_J, dipole_A_m2: realisation 0 only, (n_records,) and (n_records, 3).
        final_state: (n_realisations, 9). failed: (n_realisations,).
        initial_rates_deg_s: the drawn ω0 (n_realisations, 3), body axes, relative to the rates frame.
        damping_time_s: (n_realisations,), NaN where the rate never stays below the threshold.
        spun_up: (n_realisations,). final_rate_deg_s: (n_realisations,).
    """

    label: str
    study: object
    omega0_deg_s: float | None
    time_s: np.ndarray
    rate_deg_s: np.ndarray
    alpha_deg: np.ndarray
    kinetic_energy_J: np.ndarray
    dipole_A_m2: np.ndarray
    final_state: np.ndarray
    failed: np.ndarray
    initial_rates_deg_s: np.ndarray
    damping_time_s: np.ndarray = None
    spun_up: np.ndarray = None
    final_rate_deg_s: np.ndarray = None


def detumbling_metrics(
    time_s, rate_deg_s, threshold_deg_s, failed=None, spin_up_margin_deg_s=0.0
) -> dict[str, np.ndarray]:
    """Damping time [s] (NaN: never), spun-up flag and final rate [°/s] per realisation.

    ``rate_deg_s`` is (n_records,) or (n_realisations, n_records); a failed realisation gets NaN
    and ``spun_up = False``. The definitions are :func:`aerostab.control.metrics.damping_time_s`
    and :func:`aerostab.control.metrics.spun_up`.
    """
    time_s = np.asarray(time_s, dtype=float)
    rate = np.atleast_2d(np.asarray(rate_deg_s, dtype=float))
    failed = np.zeros(rate.shape[0], dtype=bool) if failed is None else np.asarray(failed, dtype=bool).reshape(-1)
    failed = failed | ~np.all(np.isfinite(rate), axis=1)
    safe = np.where(failed[:, None], 0.0, rate)
    damping = np.asarray(metrics.damping_time_s(time_s, safe, threshold_deg_s), dtype=float).reshape(-1)
    spun = np.asarray(metrics.spun_up(safe, absolute_margin_deg_s=spin_up_margin_deg_s), dtype=bool).reshape(-1)
    return dict(
        damping_time_s=np.where(failed, np.nan, damping),
        spun_up=np.where(failed, False, spun),
        final_rate_deg_s=np.where(failed, np.nan, rate[:, -1]),
        failed=failed,
    )


def damping_distribution(damping_time_s, failed) -> dict:
    """Quantiles of the damping time over the realisations that did not fail, never-damped counted as +∞.

    Returns ``damping_time_s`` (the median, None if half or more never damp),
    ``damping_time_s_quantiles`` {"0.05", …, "0.95"} (None where the quantile falls among the
    never-damped), ``damped_fraction``.
    """
    values = np.asarray(damping_time_s, dtype=float)[~np.asarray(failed, dtype=bool)]
    if values.size == 0:
        return dict(
            damping_time_s=None, damping_time_s_quantiles=dict.fromkeys(DAMPING_QUANTILES), damped_fraction=None
        )
    values = np.where(np.isnan(values), np.inf, values)
    quantiles = {p: finite_or_none(np.quantile(values, float(p), method="inverted_cdf")) for p in DAMPING_QUANTILES}
    return dict(
        damping_time_s=quantiles["0.5"],
        damping_time_s_quantiles=quantiles,
        damped_fraction=float(np.mean(np.isfinite(values))),
    )


# --------------------------------------------------------------------------------------------
# Outputs shared by the kinds


def output_indices(time_s, output_step_s: float) -> np.ndarray:
    """Indices of the records nearest after 0, Δ, 2Δ, … (and the last record)."""
    time_s = np.asarray(time_s, dtype=float)
    grid = np.arange(0.0, time_s[-1] + 1e-9, float(output_step_s))
    indices = np.searchsorted(time_s, grid - 1e-9 * max(1.0, float(output_step_s)))
    indices = np.clip(indices, 0, time_s.size - 1)
    return np.unique(np.append(indices, time_s.size - 1))


def time_series_table(runs: list[CaseRun]) -> dict[str, np.ndarray]:
    """detumbling.csv: per case the records at the output spacing (see OUTPUTS_DOC of the kinds).

    Each row names its case by ``case_index``, the index of the case in the study (the row of
    detumbling_cases.csv, :func:`cases_table`, that holds its label and parameters): a sweep's
    labels are long, and written on every row they made most of the file.
    """
    parts = []
    for index, run in enumerate(runs):
        rows = output_indices(run.time_s, run.study.simulation.output_step_s)
        ok = ~run.failed
        rate = run.rate_deg_s[ok][:, rows] if ok.any() else np.full((1, rows.size), np.nan)
        alpha = run.alpha_deg[ok][:, rows] if ok.any() else np.full((1, rows.size), np.nan)
        quantile = lambda values, q: np.quantile(values, q, axis=0)  # noqa: E731
        parts.append(
            dict(
                case_index=np.full(rows.size, index, dtype=np.int64),
                t_s=run.time_s[rows],
                rate_deg_s=run.rate_deg_s[0, rows],
                rate_q05_deg_s=quantile(rate, 0.05),
                rate_q50_deg_s=quantile(rate, 0.5),
                rate_q95_deg_s=quantile(rate, 0.95),
                alpha_deg=run.alpha_deg[0, rows],
                alpha_q50_deg=quantile(alpha, 0.5),
                kinetic_energy_J=run.kinetic_energy_J[rows],
                dipole_x_A_m2=run.dipole_A_m2[rows, 0],
                dipole_y_A_m2=run.dipole_A_m2[rows, 1],
                dipole_z_A_m2=run.dipole_A_m2[rows, 2],
            )
        )
    return {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}


def samples(runs: list[CaseRun]) -> dict[str, np.ndarray]:
    """samples.npz: per-realisation results, [n_cases, n_realisations] (NaN-padded where cases differ)."""
    longest = max(run.rate_deg_s.shape[0] for run in runs)
    n = len(runs)
    damping = np.full((n, longest), np.nan)
    final = np.full((n, longest), np.nan)
    spun = np.zeros((n, longest), dtype=bool)
    failed = np.zeros((n, longest), dtype=bool)
    rates = np.full((n, longest, 3), np.nan)
    for i, run in enumerate(runs):
        m = run.rate_deg_s.shape[0]
        damping[i, :m], final[i, :m], spun[i, :m] = run.damping_time_s, run.final_rate_deg_s, run.spun_up
        failed[i, :m], rates[i, :m] = run.failed, run.initial_rates_deg_s
    return dict(
        case_labels=np.array([run.label for run in runs]),
        damping_time_s=damping,
        final_rate_deg_s=final,
        spun_up=spun,
        failed=failed,
        initial_rates_deg_s=rates,
    )


def case_entry(run: CaseRun) -> dict:
    """The summary entry shared by both kinds: the keys of a ``bdot`` case and more."""
    study = run.study
    bdot = study.control.bdot
    ok = ~run.failed
    distribution = damping_distribution(run.damping_time_s, run.failed)
    return dict(
        label=run.label,
        omega0_deg_s=run.omega0_deg_s,
        dt_measure_s=bdot.dt_measure_s,
        dt_control_s=bdot.dt_control_s,
        damping_time_s=distribution["damping_time_s"],
        final_rate_deg_s=finite_or_none(np.median(run.final_rate_deg_s[ok])) if ok.any() else None,
        spun_up=bool(np.any(run.spun_up[ok])),
        control=study.control.mode,
        rods="hysteresis_rods" in study.environment.torques,
        dt_compute_s=bdot.dt_compute_s,
        dt_delay_s=bdot.dt_delay_s,
        gain=bdot.gain,
        dipole_limit_A_m2=bdot.max_current_A * bdot.coil_area_m2,
        realisations=int(run.rate_deg_s.shape[0]),
        failed=int(np.sum(run.failed)),
        initial_rate_deg_s=finite_or_none(np.median(run.rate_deg_s[ok, 0])) if ok.any() else None,
        max_rate_deg_s=finite_or_none(np.max(run.rate_deg_s[ok])) if ok.any() else None,
        spun_up_fraction=float(np.mean(run.spun_up[ok])) if ok.any() else None,
        damped_fraction=distribution["damped_fraction"],
        damping_time_s_quantiles=distribution["damping_time_s_quantiles"],
    )


def cases_table(entries: list[dict]) -> dict[str, np.ndarray]:
    """Columns of detumbling_cases.csv: one row per case, ``case_index`` (its index in the study, the key of
    the rows of detumbling.csv), ``label``, the case's parameters and its summary numbers."""
    columns = dict(
        case_index=np.arange(len(entries), dtype=np.int64),
        label=np.array([e["label"] for e in entries], dtype=object),
        omega0_deg_s=np.array([nan_if_none(e["omega0_deg_s"]) for e in entries], dtype=float),
    )
    for name in ("dt_measure_s", "dt_compute_s", "dt_control_s", "dt_delay_s", "gain", "dipole_limit_A_m2"):
        columns[name] = np.array([e[name] for e in entries], dtype=float)
    columns["control"] = np.array([e["control"] for e in entries], dtype=object)
    columns["rods"] = np.array([e["rods"] for e in entries], dtype=bool)
    columns["realisations"] = np.array([e["realisations"] for e in entries])
    columns["failed"] = np.array([e["failed"] for e in entries])
    for name in ("damping_time_s", "final_rate_deg_s", "initial_rate_deg_s", "max_rate_deg_s"):
        columns[name] = np.array([nan_if_none(e[name]) for e in entries], dtype=float)
    columns["spun_up"] = np.array([e["spun_up"] for e in entries], dtype=bool)
    columns["spun_up_fraction"] = np.array([nan_if_none(e["spun_up_fraction"]) for e in entries], dtype=float)
    columns["damped_fraction"] = np.array([nan_if_none(e["damped_fraction"]) for e in entries], dtype=float)
    for p in DAMPING_QUANTILES:
        name = f"damping_q{p.split('.')[1].ljust(2, '0')}_s"
        columns[name] = np.array([nan_if_none(e["damping_time_s_quantiles"][p]) for e in entries], dtype=float)
    return columns


def detumbling_outputs(cases, runs: list[CaseRun], entries: list[dict], tables: dict, **summary) -> KindOutputs:
    """What both kinds return: the summary counts and entries (then the kind's ``summary`` keys), the
    kind's ``tables`` followed by detumbling_cases.csv and detumbling.csv, samples.npz and the seeds."""
    sampled = samples(runs)
    return KindOutputs(
        summary=dict(
            n_cases=len(entries),
            rate_threshold_deg_s=cases[0].study.detumbling.rate_threshold_deg_s,
            damped_cases=sum(e["damping_time_s"] is not None for e in entries),
            spun_up_cases=sum(e["spun_up"] for e in entries),
            cases=entries,
            **summary,
        ),
        tables={**tables, "detumbling_cases.csv": cases_table(entries), "detumbling.csv": time_series_table(runs)},
        arrays=dict(sampled),
        npz={"samples.npz": sampled},
        seeds={case.label: int(case.study.montecarlo.seed) for case in cases},
    )
