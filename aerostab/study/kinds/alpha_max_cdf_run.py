"""Running kind ``alpha_max_cdf`` (:mod:`aerostab.study.kinds.alpha_max_cdf`): each case's ensemble in
its chunk store, the cases at once on a cluster, the statistics from one sorted α_max array per case,
and ``samples.npz`` written window by window (the driver's memory stays bounded at 10⁷ realisations).
"""

import functools
import math

import numpy as np

from aerostab.montecarlo.statistics import (
    dkw_band,
    probability_below,
    quantiles_with_ci,
    sup_distance_below,
    tumbling_fraction,
)
from aerostab.study.kinds.alpha_max_cdf import (
    CURVE_GRID_DEG,
    DKW_CONFIDENCE,
    QUANTILES,
    analytic_law,
    case_fingerprint,
)
from aerostab.study.kinds.base import KindOutputs, RunContext
from aerostab.study.kinds.concurrent_runs import run_together, runs_at_once, stop_if_set
from aerostab.study.kinds.values import finite_or_none, nan_if_none


def run_cases(cases, context: RunContext) -> list[dict]:
    """Every case's ensemble: one after the other, or, on an executor that takes several runs at once
    (a Dask cluster), up to that many cases together (:mod:`aerostab.study.kinds.concurrent_runs`), so
    that a sweep of small cases keeps every worker busy. Each case stores its own chunks."""
    runs = [functools.partial(_run_case, index, case, context) for index, case in enumerate(cases)]
    return run_together(runs, runs_at_once(context.executor))


def _run_case(index, case, context: RunContext, stop=None) -> dict:
    """The case's ensemble, kept in its checkpoint's chunk files (read back a field at a time), and its law."""
    from aerostab.montecarlo.driver import run_ensemble_stored
    from aerostab.study.build import build_integrator, build_model, build_tip_off

    study = case.study
    model = build_model(study)
    simulation, montecarlo = study.simulation, study.montecarlo
    integrator = build_integrator(simulation)
    store = run_ensemble_stored(
        model,
        build_tip_off(study.initial),
        int(montecarlo.seed),
        int(montecarlo.realisations),
        float(simulation.horizon_s),
        integrator,
        chunk_size=montecarlo.chunk_size,
        checkpoint_dir=context.checkpoint_dir / str(index),
        resume=context.resume,
        fingerprint=case_fingerprint(study),
        progress=context.progress,
        executor=context.executor,
        on_chunk=None if stop is None else lambda start, stop_position: stop_if_set(stop),
        progress_label=case.label if stop is not None else "realisations",
    )
    return dict(store=store, law=analytic_law(study))


def _sorted_finished_alpha_max_deg(store) -> tuple[np.ndarray, np.ndarray]:
    """α_max [deg] of the realisations of ``store`` that did not fail, sorted, and the failed flags.

    One array of α_max in memory (8 bytes per realisation, converted and sorted in place) beside
    the flags: the statistics of 10⁷ realisations fit in a driver of under 1 GiB."""
    failed = store.field("failed")
    alpha = store.field("alpha_max_rad")
    if failed.any():
        alpha = alpha[~failed]
    np.rad2deg(alpha, out=alpha)
    alpha.sort()
    return alpha, failed


def _padded_rows(stores, name, longest, *, degrees=False, nan_where_failed=False):
    """A :class:`~aerostab.results.StreamedArray` [n_cases, longest, …] of field ``name`` of each store,
    window by window in realisation order: converted from radians with ``degrees``, NaN where a
    realisation failed with ``nan_where_failed``, and past a shorter case's end NaN (False for flags)."""
    from aerostab.montecarlo.chunk_store import FIELDS
    from aerostab.results import StreamedArray

    shape, dtype = FIELDS[name]
    fill = False if dtype == np.bool_ else np.nan

    def blocks():
        for store in stores:
            failed = store.windows("failed") if nan_where_failed else None
            for _, rows in store.windows(name):
                if degrees:
                    rows = np.rad2deg(rows)
                if failed is not None:
                    rows[next(failed)[1]] = np.nan
                yield rows
            if longest > store.n_realisations:
                yield np.full((longest - store.n_realisations, *shape), fill, dtype=dtype)

    return StreamedArray(shape=(len(stores), longest, *shape), dtype=np.dtype(dtype), blocks=blocks)


def _case_statistics(label, run, study) -> tuple[dict, dict]:
    """(summary entry, curve columns) of one case (its α_max read from the store, then let go)."""
    analytic = study.analytic
    alpha_deg, failed = _sorted_finished_alpha_max_deg(run["store"])
    law = run["law"]
    n = int(alpha_deg.size)
    entry = dict(
        label=label,
        realisations=int(failed.size),
        failed=int(np.count_nonzero(failed)),
        analytic_law=analytic.law,
    )
    grid = CURVE_GRID_DEG
    analytic_curve = law["cdf"](np.deg2rad(grid)) if law is not None else np.full(grid.shape, np.nan)
    if n:
        quantiles = quantiles_with_ci(alpha_deg, probabilities=[float(p) for p in QUANTILES])
        entry["alpha_max_deg_quantiles"] = {p: quantiles[float(p)][0] for p in QUANTILES}
        entry["alpha_max_deg_quantile_ci"] = {
            p: [finite_or_none(quantiles[float(p)][1]), finite_or_none(quantiles[float(p)][2])] for p in QUANTILES
        }
        alpha_rad = np.deg2rad(alpha_deg)  # sorted as well
        # A spatial turn-over reaches 179.x°, never exactly 180°: with upper = π those realisations
        # would count as "below 180°" and the distance would be the tumbling fraction again, so
        # the comparison is on α < the tumbling threshold (tumblers then stay only in the denominator).
        threshold = math.radians(analytic.tumbling_threshold_deg)
        entry["ks_distance"] = sup_distance_below(alpha_rad, law["cdf"], upper=threshold) if law is not None else None
        fraction, low, high = tumbling_fraction(alpha_rad, threshold_rad=threshold)
        entry["tumbling_fraction"], entry["tumbling_fraction_ci"] = fraction, [low, high]
        p, low, high = probability_below(alpha_deg, analytic.alpha_star_deg)
        entry["p_below"] = dict(alpha_deg=analytic.alpha_star_deg, p=p, ci_low=low, ci_high=high)
        empirical = np.searchsorted(alpha_deg, grid, side="right") / n  # alpha_deg is sorted
        epsilon = dkw_band(n, DKW_CONFIDENCE)
    else:
        entry["alpha_max_deg_quantiles"] = dict.fromkeys(QUANTILES)
        entry["alpha_max_deg_quantile_ci"] = {p: [None, None] for p in QUANTILES}
        entry["ks_distance"] = None
        entry["tumbling_fraction"], entry["tumbling_fraction_ci"] = None, [None, None]
        entry["p_below"] = dict(alpha_deg=analytic.alpha_star_deg, p=None, ci_low=None, ci_high=None)
        empirical, epsilon = np.full(grid.shape, np.nan), np.nan
    entry["analytic_tumbling_fraction"] = 1.0 - float(law["cdf"](np.asarray([math.pi]))[0]) if law is not None else None
    entry["analytic"] = {k: v for k, v in (law or {}).items() if k != "cdf"}
    curves = dict(
        label=np.full(grid.shape, label, dtype=object),
        alpha_deg=grid,
        analytic_cdf=analytic_curve,
        empirical_cdf=empirical,
        dkw_low=np.clip(empirical - epsilon, 0.0, 1.0),
        dkw_high=np.clip(empirical + epsilon, 0.0, 1.0),
    )
    return entry, curves


def kind_outputs(labels, per_case, studies, final_dir) -> KindOutputs:
    from aerostab.results import SavedArrays

    entries, curves = [], []
    for label, run, study in zip(labels, per_case, studies, strict=True):
        entry, curve = _case_statistics(label, run, study)
        entries.append(entry)
        curves.append(curve)
    curves_table = {name: np.concatenate([c[name] for c in curves]) for name in curves[0]}
    cases_table = dict(
        label=np.array(labels, dtype=object),
        realisations=np.array([e["realisations"] for e in entries]),
        failed=np.array([e["failed"] for e in entries]),
        **{
            f"q{p.split('.')[1].ljust(2, '0')}_deg": np.array(
                [nan_if_none(e["alpha_max_deg_quantiles"][p]) for e in entries]
            )
            for p in QUANTILES
        },
        ks_distance=np.array([nan_if_none(e["ks_distance"]) for e in entries]),
        tumbling_fraction=np.array([nan_if_none(e["tumbling_fraction"]) for e in entries]),
        analytic_tumbling_fraction=np.array([nan_if_none(e["analytic_tumbling_fraction"]) for e in entries]),
        alpha_star_deg=np.array([e["p_below"]["alpha_deg"] for e in entries]),
        p_below=np.array([nan_if_none(e["p_below"]["p"]) for e in entries]),
        p_below_ci_low=np.array([nan_if_none(e["p_below"]["ci_low"]) for e in entries]),
        p_below_ci_high=np.array([nan_if_none(e["p_below"]["ci_high"]) for e in entries]),
        a_per_s2=np.array([nan_if_none(e["analytic"].get("a_per_s2")) for e in entries]),
        c_per_s2=np.array([nan_if_none(e["analytic"].get("c_per_s2")) for e in entries]),
        sigma_deg_s=np.array([nan_if_none(e["analytic"].get("sigma_deg_s")) for e in entries]),
        rate_max_deg_s=np.array([nan_if_none(e["analytic"].get("rate_max_deg_s")) for e in entries]),
    )
    stores = [run["store"] for run in per_case]
    longest = max(store.n_realisations for store in stores)
    samples = dict(
        alpha_max_deg=_padded_rows(stores, "alpha_max_rad", longest, degrees=True, nan_where_failed=True),
        case_labels=np.array(labels),
        initial_rates_deg_s=_padded_rows(stores, "initial_rates_rad_s", longest, degrees=True),
        failed=_padded_rows(stores, "failed", longest),
    )
    return KindOutputs(
        summary=dict(n_cases=len(entries), cases=entries),
        tables={"alpha_max_cdf_cases.csv": cases_table, "alpha_max_cdf_curves.csv": curves_table},
        arrays=SavedArrays(final_dir / "samples.npz", tuple(samples)),  # read from the file: n may be 10⁷
        npz={"samples.npz": samples},
        seeds={label: int(study.montecarlo.seed) for label, study in zip(labels, studies, strict=True)},
    )
