"""How one case of the ``resonance_map`` kind runs: chunks of envelopes per roll rate, checkpointed, then
judged (:mod:`aerostab.study.kinds.resonance_map` says what is measured)."""

import functools
import math
from pathlib import Path

import numpy as np

from aerostab.montecarlo.checkpoints import (
    check_resumable,
    dotted_inputs,
    finished_chunks,
    load_chunk,
    load_finished_chunks,
    prepare_checkpoints,
    save_chunk,
)
from aerostab.montecarlo.statistics import clopper_pearson
from aerostab.resonance_detection import first_envelope_jump, first_exceedance
from aerostab.study.kinds.concurrent_runs import run_together, runs_at_once, stop_if_set
from aerostab.study.kinds.resonance import (
    altitude_grid,
    critical_altitudes,
    critical_rate_curves,
    curves_table,
    orbit_period_s,
)
from aerostab.study.kinds.resonance_map import CHECKPOINT_FORMAT, chunk_size
from aerostab.study.kinds.values import finite_or_none
from aerostab.study.schema import grid_values

_FIELDS = ("alpha_max_rad", "altitude_m", "failed", "initial_rates_rad_s")


def roll_rates_of(study) -> np.ndarray:
    """The grid of roll rates [°/s] (:func:`~aerostab.study.schema.grid_values`: 0.3, not 0.1 + 2·0.1)."""
    return grid_values(study.resonance_map.roll_rates_deg_s)


def windows_of(study) -> tuple[int, float]:
    """``(count, length [s])`` of the equal windows of at most ``resonance_map.window_s`` that cover the horizon."""
    horizon = float(study.simulation.horizon_s)
    count = max(1, math.ceil(horizon / study.resonance_map.window_s - 1e-9))
    return count, horizon / count


def check_map_resumable(cases, context) -> None:
    """With ``--resume``: refuse at once, naming the keys, if any case's checkpoint is of other values."""
    if context.resume:
        for index, case in enumerate(cases):
            check_resumable(Path(context.checkpoint_dir) / str(index), case.study.model_dump(mode="json"))


def _chunk_bounds(n: int, chunk: int, n_rolls: int) -> list[tuple[int, int]]:
    """Positions ``j·n + i`` (roll rate j, realisation i), cut into chunks that do not straddle roll rates."""
    return [(j * n + a, j * n + min(a + chunk, n)) for j in range(n_rolls) for a in range(0, n, chunk)]


def _envelopes(case, index: int, context, bar) -> dict[str, np.ndarray]:
    """Every roll rate's envelopes: arrays ``(roll rates, realisations, …)``, from checkpoints or computed.

    Each roll rate is a run of :class:`~aerostab.montecarlo.envelopes.EnvelopeJob` chunks on the
    executor (``--cluster``, else this process); on a cluster several roll rates run at once
    (:mod:`aerostab.study.kinds.concurrent_runs`). Every chunk is checkpointed as it arrives."""
    import equinox as eqx
    import jax.numpy as jnp

    from aerostab.montecarlo.ensemble import Chunk, InProcess, realisation_mesh
    from aerostab.montecarlo.envelopes import EnvelopeJob
    from aerostab.study.build import build_integrator, build_model, build_tip_off

    study = case.study
    rolls = roll_rates_of(study)
    n, chunk = int(study.montecarlo.realisations), chunk_size(study)
    n_windows, window_s = windows_of(study)
    folder = Path(context.checkpoint_dir) / str(index)
    manifest = {
        "format": CHECKPOINT_FORMAT,
        "chunk_size": chunk,
        "inputs": dotted_inputs(study.model_dump(mode="json")),
    }
    prepare_checkpoints(folder, manifest, context.resume, chunk)
    bounds = _chunk_bounds(n, chunk, len(rolls))
    shapes = dict(
        alpha_max_rad=(None, n_windows), altitude_m=(None, n_windows), failed=(None,), initial_rates_rad_s=(None, 3)
    )
    out = {
        "alpha_max_rad": np.full((len(rolls), n, n_windows), np.nan),
        "altitude_m": np.full((len(rolls), n, n_windows), np.nan),
        "failed": np.zeros((len(rolls), n), dtype=bool),
        "initial_rates_rad_s": np.zeros((len(rolls), n, 3)),
    }

    def store(start, stop, part):
        j, a = divmod(start, n)
        for name in _FIELDS:
            out[name][j, a : a + (stop - start)] = part[name]

    done, todo = finished_chunks(folder, bounds, context.resume)
    parts, redo = load_finished_chunks(
        folder, done, lambda path, start, stop: load_chunk(path, np.arange(start, stop), shapes)
    )
    for (start, stop), part in parts.items():
        store(start, stop, part)
        bar.update(1)

    remaining: dict[int, list] = {}
    for start, stop in sorted(todo + redo):
        j, a = divmod(start, n)
        remaining.setdefault(j, []).append(Chunk(start, stop, np.arange(a, a + stop - start, dtype=np.int64)))
    if not remaining:
        return out
    model, integrator = build_model(study), build_integrator(study.simulation)
    tip_off = build_tip_off(study.initial)
    executor = context.executor or InProcess(realisation_mesh())

    def run_roll_rate(j, stop_event):
        rolled = eqx.tree_at(lambda t: t.rates.roll_rad_s, tip_off, jnp.asarray(np.deg2rad(rolls[j])))
        job = EnvelopeJob(
            model=model,
            tip_off=rolled,
            seed=int(study.montecarlo.seed),
            chunk_size=chunk,
            horizon_s=window_s * n_windows,
            integrator=integrator,
            window_s=window_s,
            n_windows=n_windows,
        )
        for computed, part in executor.map_chunks(job, remaining[j]):
            save_chunk(folder, computed.start, computed.stop, np.arange(computed.start, computed.stop), part)
            store(computed.start, computed.stop, part)
            bar.update(1)
            stop_if_set(stop_event)

    run_together([functools.partial(run_roll_rate, j) for j in sorted(remaining)], runs_at_once(context.executor))
    return out


def _quantiles(values) -> dict:
    if values.size == 0:
        return {"p05": None, "p50": None, "p95": None}
    p05, p50, p95 = np.quantile(values, [0.05, 0.5, 0.95])
    return {"p05": float(p05), "p50": float(p50), "p95": float(p95)}


def _fraction(hits, valid) -> tuple[float | None, list]:
    k, m = int(np.count_nonzero(hits & valid)), int(np.count_nonzero(valid))
    if m == 0:
        return None, [None, None]
    return k / m, list(clopper_pearson(k, m))


def run_map_case(case, index: int, context, bar) -> dict:
    """One case: its envelopes, judged per realisation and per roll rate; the rows of its tables."""
    study = case.study
    section = study.resonance_map
    rolls = roll_rates_of(study)
    envelopes = _envelopes(case, index, context, bar)
    n_windows, window_s = windows_of(study)
    lag = max(1, round(section.window_orbits * orbit_period_s(study.orbit) / window_s))
    start_km = float(study.orbit.altitude_km)

    envelope_deg = np.rad2deg(envelopes["alpha_max_rad"])
    altitude_km = envelopes["altitude_m"] / 1e3
    # the altitude at the start of each window (the first starts at the orbit's altitude)
    window_start_km = np.concatenate([np.full((*altitude_km.shape[:2], 1), start_km), altitude_km[..., :-1]], axis=-1)
    finite_altitudes = altitude_km[np.isfinite(altitude_km)]
    low_km = float(np.min(finite_altitudes)) if finite_altitudes.size else start_km
    grid = altitude_grid(low_km, start_km, section.altitude_step_km)
    curves = critical_rate_curves(study, grid)
    at_start = critical_rate_curves(study, np.array([start_km]))

    rows, entries, per_realisation = [], [], {key: [] for key in _REALISATION_COLUMNS}
    for j, roll in enumerate(rolls):
        failed = envelopes["failed"][j]
        valid = ~failed
        jump_window = first_envelope_jump(envelope_deg[j], lag, section.threshold_deg)
        exceed_window = first_exceedance(envelope_deg[j], section.alpha_star_deg)
        lanes = np.arange(len(failed))
        jump_km = np.where(jump_window >= 0, window_start_km[j, lanes, np.maximum(jump_window, 0)], np.nan)
        exceed_km = np.where(exceed_window >= 0, window_start_km[j, lanes, np.maximum(exceed_window, 0)], np.nan)
        jump_fraction, jump_ci = _fraction(jump_window >= 0, valid)
        down_to = -np.inf if section.clear_down_to_km is None else section.clear_down_to_km
        jump_above, _ = _fraction(np.nan_to_num(jump_km, nan=-np.inf) >= down_to, valid)
        exceed_fraction, exceed_ci = _fraction(exceed_window >= 0, valid)
        jumped = jump_km[valid & np.isfinite(jump_km)]
        quantiles = _quantiles(jumped)
        crossings = critical_altitudes(curves, grid, float(roll))  # the curves of the band, computed once
        entries.append(
            dict(
                roll_rate_deg_s=float(roll),
                exceed_fraction=exceed_fraction,
                exceed_ci=exceed_ci,
                jump_fraction=jump_fraction,
                jump_ci=jump_ci,
                jump_fraction_above_clear_km=jump_above,
                jump_altitude_km=quantiles,
                critical_altitudes_km=crossings,
                failed=int(np.count_nonzero(failed)),
            )
        )
        rows.append(
            dict(
                roll_rate_deg_s=float(roll),
                realisations=len(failed),
                failed=int(np.count_nonzero(failed)),
                exceed_fraction=_nan(exceed_fraction),
                exceed_ci_low=_nan(exceed_ci[0]),
                exceed_ci_high=_nan(exceed_ci[1]),
                jump_fraction=_nan(jump_fraction),
                jump_ci_low=_nan(jump_ci[0]),
                jump_ci_high=_nan(jump_ci[1]),
                **{f"jump_altitude_{key}_km": _nan(value) for key, value in quantiles.items()},
                **{f"critical_altitude_{name}_km": max(km, default=np.nan) for name, km in crossings.items()},
            )
        )
        final_km = np.array([_last_finite(row) for row in altitude_km[j]])
        rates_deg_s = np.rad2deg(envelopes["initial_rates_rad_s"][j])
        with np.errstate(all="ignore"):
            envelope_max = np.where(np.all(np.isnan(envelope_deg[j]), axis=1), np.nan, np.nanmax(envelope_deg[j], 1))
        for key, values in zip(
            _REALISATION_COLUMNS,
            (
                np.full(len(failed), case.label, dtype=object),
                np.full(len(failed), float(roll)),
                lanes,
                rates_deg_s[:, 1],
                rates_deg_s[:, 2],
                envelope_max,
                exceed_km,
                jump_km,
                final_km,
                failed,
            ),
            strict=True,
        ):
            per_realisation[key].append(values)

    clear = None
    for entry in sorted(entries, key=lambda e: e["roll_rate_deg_s"]):
        fraction = entry["jump_fraction_above_clear_km"]
        if fraction is None or fraction > section.clear_fraction:
            break
        clear = entry["roll_rate_deg_s"]
    rates_at_start = [float(v[0]) for v in at_start.values() if np.isfinite(v[0])]
    finals = np.array([_last_finite(row) for row in altitude_km.reshape(-1, n_windows)])
    summary = dict(
        label=case.label,
        alpha_star_deg=float(section.alpha_star_deg),
        threshold_deg=float(section.threshold_deg),
        window_orbits=float(section.window_orbits),
        realisations_per_roll_rate=int(study.montecarlo.realisations),
        window_s=float(window_s),
        start_altitude_km=start_km,
        final_altitude_km=finite_or_none(np.nanmedian(finals)) if np.any(np.isfinite(finals)) else None,
        largest_clear_roll_rate_deg_s=clear,
        clear_fraction=float(section.clear_fraction),
        clear_down_to_km=section.clear_down_to_km,
        closed_form_clear_below_deg_s=min(rates_at_start, default=None),
        roll_rates=entries,
    )
    return dict(
        summary=summary,
        rows=rows,
        realisations={key: np.concatenate(values) for key, values in per_realisation.items()},
        curves=curves_table(case.label, grid, curves),
    )


_REALISATION_COLUMNS = (
    "label",
    "roll_rate_deg_s",
    "index",
    "initial_wy_deg_s",
    "initial_wz_deg_s",
    "envelope_max_deg",
    "exceed_altitude_km",
    "jump_altitude_km",
    "final_altitude_km",
    "failed",
)


def _nan(value):
    return np.nan if value is None else float(value)


def _last_finite(values) -> float:
    finite = np.flatnonzero(np.isfinite(values))
    return float(values[finite[-1]]) if finite.size else np.nan
