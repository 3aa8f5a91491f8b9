"""What the magnetic study kinds (``bdot``, ``hysteresis``) share: their sections and the detumbling runs.

Sections (besides the common ``spacecraft``, ``orbit``, ``environment``, ``initial``):

- ``control``: ``mode`` (``bdot`` or ``none``) and ``bdot: {gain, dt_measure_s, dt_compute_s,
  dt_control_s, dt_delay_s, max_current_A, coil_area_m2, saturation}`` — the B-dot law (24), (25)
  and its cyclogram (docs/models.md#magnetic-control). With ``mode: none`` no coils act; the cyclogram's period
  then only sets the interval of the records (:func:`aerostab.detumbling.simulate_detumbling`).
- ``magnetometer``: range, resolution, noise, bias, sample interval, the coils' field at the
  sensor and its decay (:class:`aerostab.control.Magnetometer`; defaults from the paper).
- ``rods``: the hysteresis rods that ``environment.torques: [..., hysteresis_rods]`` adds
  (:func:`aerostab.study.build.build_rods`).
- ``simulation``: ``horizon_s`` and ``output_step_s`` (the integration steps are those of
  :class:`aerostab.detumbling.DetumblingSteps`, chosen by the engine's step-size study).
- ``montecarlo``: realisations per case (default 1), seed, chunk size.
- ``detumbling``: the rate threshold of the damping time (and, for ``hysteresis``, the window
  of the settling angle and residual rate).

**Damping time.** The time after which the inertial rate ``|ω|`` stays below
``detumbling.rate_threshold_deg_s`` until the horizon (:func:`aerostab.control.metrics.damping_time_s`
on the per-cycle records), null if it does not. Default threshold 2 °/s: an order of magnitude
below the 10…90 °/s that B-dot must remove, above the noise floor that the derivative estimate
leaves at the default cyclogram (σ_B = 1500 nT), and of the order of the rate at which the
aerodynamic moment takes over (SamSat-QB50 at 330 km captures from about 1.2 °/s about a
transverse axis, ``sqrt(4|a|)`` with ``a = m0·a_nk``). **Spin-up**: ``spun_up``
(:func:`aerostab.control.metrics.spun_up`): the rate ends (or climbs) above the initial rate by the
margin documented there.

**Realisations.** Realisation ``i`` of a case draws its tip-off with
``realisation_key(seed, "tip_off", i)`` and its magnetometer noise with
``realisation_key(seed, "sensor_noise", i)`` (:mod:`aerostab.montecarlo.dispersions`), so any
realisation can be replayed alone. Cases that differ only in their ``initial`` section (the
initial rate) share a model, a controller and a cyclogram: their realisations run together in
``vmap`` chunks of ``montecarlo.chunk_size`` lanes (padded to a whole chunk, so every chunk reuses
one compiled function). With several realisations a case reports the median damping time (a
realisation that never damps counts as +∞, so the median is null when half or more never damp),
the median final rate, ``spun_up`` if any realisation spun up, and the distribution
(quantiles, the damped and spun-up fractions).

**Checkpoints** (``aerostab run … --resume``). Each finished chunk of a group is saved in the
run's checkpoint folder, ``group_<k>/chunk_<start>_<stop>.npz`` (its lanes, their case and
realisation indices, and the records), beside a ``manifest.json`` that holds the inputs the
records depend on (:func:`checkpoint_inputs`), their hash and a hash of the built model,
controller, cyclogram and initial states (:mod:`aerostab.montecarlo.checkpoints`).
A resumed run loads the finished chunks and computes only the others; a manifest that does not
match is refused (:func:`aerostab.montecarlo.checkpoints.resume_refused`: a StudyError, exit 2) naming
the dotted keys that differ. A chunk file that cannot be read (truncated, corrupt) is computed
again, with a warning that names it. Without ``--resume`` a run starts over. The missing chunks
run exactly as in an uninterrupted run (the same lanes, padding and chunk size, the latter taken
from the manifest), so a resumed run gives the same bits.
"""

import dataclasses
import math
import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from aerostab import compilation
from aerostab.control import metrics
from aerostab.detumbling import DetumblingSteps, simulate_detumbling
from aerostab.dynamics import STATE_SIZE, initial_state
from aerostab.environment.field_table import DEFAULT_FIELD_TABLE_STEP_S, field_table_along_orbit
from aerostab.montecarlo.checkpoints import (
    chunk_path,
    dotted_inputs,
    finished_chunks,
    inputs_fingerprint,
    load_chunk,
    load_finished_chunks,
    model_fingerprint,
    prepare_checkpoints,
    resume_refused,
    save_chunk,
)
from aerostab.montecarlo.dispersions import realisation_keys, sample_batch
from aerostab.montecarlo.ensemble import lanes_per_chunk, realisation_mesh, shard_lanes
from aerostab.study.build import (
    build_controller,
    build_cyclogram,
    build_magnetometer,
    build_model,
    build_record_cyclogram,
    build_tip_off,
)
from aerostab.study.kinds.base import KindOutputs
from aerostab.study.kinds.magnetic_sections import BYTES_PER_RECORD, CHUNK_MEMORY_BYTES, MAX_CHUNK_LANES, omega0_deg_s
from aerostab.study.kinds.values import finite_or_none, nan_if_none

#: Quantiles of the damping-time distribution in summary.json.
DAMPING_QUANTILES = ("0.05", "0.25", "0.5", "0.75", "0.95")


# --------------------------------------------------------------------------------------------
# Running the cases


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


def _simulate_lanes(mesh, model, y0s, keys, horizon_s, cyclogram, magnetometer, controller, steps):
    """Every lane's detumbling, the lanes sharded over the devices of ``mesh`` (one loop per device)."""

    def lanes(shared, lane_inputs):
        model, cyclogram, magnetometer, controller = shared

        def one(y0, key):
            return simulate_detumbling(
                model,
                y0,
                horizon_s,
                cyclogram=cyclogram,
                magnetometer=magnetometer,
                controller=controller,
                key=key,
                steps=steps,
            )

        return jax.vmap(one)(*lane_inputs)

    return shard_lanes(mesh, (model, cyclogram, magnetometer, controller), (y0s, keys), lanes)


#: One compiled function per static structure (cyclogram sample count, horizon, lanes per chunk).
_SIMULATE_LANES = compilation.filter_jit(_simulate_lanes)


def field_tabulated(model, horizon_s: float, y0_all) -> object:
    """``model`` with its field tabulated along the orbit once for all lanes
    (:func:`aerostab.environment.field_table.field_table_along_orbit`) where every lane shares the orbit:
    no decay, one start argument of latitude. Otherwise ``model`` as it is (the Taylor expansion per
    control cycle, :func:`aerostab.detumbling.simulate_detumbling`)."""
    environment = model.environment
    u0 = np.asarray(y0_all)[:, 8]
    if environment.magnetic_field is None or environment.orbit.decay or np.ptp(u0) != 0.0:
        return model
    table = field_table_along_orbit(environment, horizon_s, DEFAULT_FIELD_TABLE_STEP_S, float(u0[0]))
    return eqx.tree_at(lambda m: m.environment.magnetic_field, model, table)


@eqx.filter_jit
def _initial_states(model, tip_off, seed, indices):
    alpha0, plane, rates = sample_batch(tip_off, seed, indices)
    frame = tip_off.frame

    def one(alpha, plane_angle, rate):
        return initial_state(model, alpha, rate, rates_frame=frame, plane_angle_rad=plane_angle)

    return jax.vmap(one)(alpha0, plane, rates), rates


def _group_key(study) -> str:
    """Cases with equal keys share the model, controller and cyclogram: they differ only in ``initial``."""
    return study.model_dump_json(exclude={"initial"})


def chunk_lanes(montecarlo, n_lanes: int, n_records: int) -> int:
    """Lanes per chunk: ``montecarlo.chunk_size``, or as many as :data:`CHUNK_MEMORY_BYTES` allows."""
    if montecarlo.chunk_size is not None:
        return max(1, min(int(montecarlo.chunk_size), n_lanes))
    by_memory = CHUNK_MEMORY_BYTES // max(1, n_records * BYTES_PER_RECORD)
    return int(max(1, min(by_memory, MAX_CHUNK_LANES, n_lanes)))


def _run_chunk(model, y0s, keys, horizon_s, cyclogram, magnetometer, controller, steps, count: int) -> dict:
    """One chunk of lanes (padded to the compiled width): numpy records of its first ``count`` lanes."""
    mesh = realisation_mesh()
    result = jax.device_get(
        _SIMULATE_LANES(mesh, model, y0s, keys, horizon_s, cyclogram, magnetometer, controller, steps)
    )
    keep = slice(0, count)
    return dict(
        time_s=np.asarray(result.time_s, dtype=float)[0],
        rate_deg_s=np.asarray(result.rate_deg_s, dtype=float)[keep],
        alpha_deg=np.asarray(result.alpha_deg, dtype=float)[keep],
        final_state=np.asarray(result.final_state, dtype=float)[keep],
        failed=np.asarray(result.failed, dtype=bool)[keep].reshape(-1),
        kinetic_energy_J=np.asarray(result.kinetic_energy_J, dtype=float)[keep],
        dipole_A_m2=np.asarray(result.dipole_A_m2, dtype=float)[keep],
    )


# --------------------------------------------------------------------------------------------
# Checkpoints


#: Format of a group's checkpoint manifest (bump when the chunk files change).
CHECKPOINT_FORMAT = "aerostab-detumbling-checkpoint/1"


def checkpoint_inputs(cases, members) -> dict:
    """The resolved inputs that the records of a group of cases depend on, by dotted key (JSON values).

    Every key of the group's first case except the header's ``name`` and ``description``, the
    ``detumbling`` section (it only judges the records), ``montecarlo.chunk_size`` (the manifest
    holds the chunking on its own) and, with coils, ``simulation.output_step_s`` (then only the
    spacing of the CSV rows; without coils it is the record interval and counts); then per case
    ``cases.<i>.label`` and ``cases.<i>.initial.…``, ``i`` the case's index in the study.
    """
    first = cases[members[0]].study
    inputs = dotted_inputs(first.model_dump(mode="json", exclude={"name", "description", "detumbling", "initial"}))
    inputs.pop("montecarlo.chunk_size", None)
    if first.control.mode != "none":
        inputs.pop("simulation.output_step_s", None)
    for index in members:
        case = cases[index]
        inputs[f"cases.{index}.label"] = case.label
        inputs.update(dotted_inputs(case.study.initial.model_dump(mode="json"), f"cases.{index}.initial."))
    return inputs


def _chunk_shapes(count: int, n_first: int) -> dict[str, tuple]:
    """Shapes of a chunk file's arrays (``None``: the record count, not known before the first chunk)."""
    return dict(
        time_s=(None,),
        rate_deg_s=(count, None),
        alpha_deg=(count, None),
        final_state=(count, STATE_SIZE),
        failed=(count,),
        cases=(count,),
        realisations=(count,),
        first_lanes=(n_first,),
        kinetic_energy_J=(n_first, None),
        dipole_A_m2=(n_first, None, 3),
    )


# --------------------------------------------------------------------------------------------
# The run


@dataclasses.dataclass
class _Group:
    """Cases that share a model, controller and cyclogram: their lanes run in the same chunks."""

    members: list[int]
    model: object
    run_model: object
    magnetometer: object
    controller: object
    cyclogram: object
    steps: DetumblingSteps
    n_real: int
    y0_all: jnp.ndarray
    keys_all: jnp.ndarray
    rates_deg_s: list[np.ndarray]
    horizon_s: float
    chunk: int
    directory: Path | None

    @property
    def n_lanes(self) -> int:
        return self.n_real * len(self.members)

    @property
    def bounds(self) -> list[tuple[int, int]]:
        return [(start, min(start + self.chunk, self.n_lanes)) for start in range(0, self.n_lanes, self.chunk)]


def _prepare_group(cases, members, position: int, context, kind_name: str) -> _Group:
    """Model, controller, initial states and keys of a group; its checkpoint folder checked or started."""
    first = cases[members[0]].study
    model = build_model(first)
    magnetometer = build_magnetometer(first.magnetometer)
    controller = build_controller(first.control)
    if controller is None:
        cyclogram = build_record_cyclogram(first.simulation.output_step_s, first.magnetometer.sample_interval_s)
    else:
        cyclogram = build_cyclogram(first.control, first.magnetometer)
    steps = DetumblingSteps(max_step_s=float(first.simulation.max_step_s))
    seed = int(first.montecarlo.seed)
    n_real = int(first.montecarlo.realisations)
    indices = jnp.arange(n_real)
    y0_parts, rate_parts = [], []
    for index in members:  # the cases of a group share the model: only their tip-offs differ
        y0, rates = _initial_states(model, build_tip_off(cases[index].study.initial), seed, indices)
        y0_parts.append(np.asarray(y0))
        rate_parts.append(np.rad2deg(np.asarray(rates)))
    y0_all = np.concatenate(y0_parts)
    keys_one = realisation_keys(seed, "sensor_noise", indices)
    keys_all = jnp.concatenate([keys_one] * len(members))
    horizon_s = float(first.simulation.horizon_s)
    period = float(np.asarray(cyclogram.period_s))
    n_lanes = n_real * len(members)
    chunk = chunk_lanes(first.montecarlo, n_lanes, int(math.ceil(horizon_s / period)) + 2)
    directory = None
    if context.checkpoint_dir is not None:
        directory = Path(context.checkpoint_dir) / f"group_{position}"
        inputs = checkpoint_inputs(cases, members)
        manifest = dict(
            format=CHECKPOINT_FORMAT,
            kind=kind_name,
            lanes=n_lanes,
            chunk_size=chunk,
            inputs=inputs,
            fingerprint=inputs_fingerprint(inputs),
            model_fingerprint=model_fingerprint(model, magnetometer, controller, cyclogram, steps, horizon_s, y0_all),
        )
        manifest = prepare_checkpoints(directory, manifest, context.resume, first.montecarlo.chunk_size)
        chunk = int(manifest["chunk_size"])
    return _Group(
        members=list(members),
        model=model,
        run_model=field_tabulated(model, horizon_s, y0_all),
        magnetometer=magnetometer,
        controller=controller,
        cyclogram=cyclogram,
        steps=steps,
        n_real=n_real,
        y0_all=jnp.asarray(y0_all),
        keys_all=keys_all,
        rates_deg_s=rate_parts,
        horizon_s=horizon_s,
        chunk=chunk,
        directory=directory,
    )


def _compute_chunk(group: _Group, start: int, stop: int) -> dict:
    """The records of lanes ``start … stop − 1`` of a group (what a chunk file holds)."""
    lanes = np.arange(start, stop)
    # as in the ensemble: whole vector registers on every device (no lane in a loop's scalar tail)
    width = lanes_per_chunk(group.chunk, int(realisation_mesh().devices.size))
    padded = np.concatenate([lanes, np.full(width - lanes.size, lanes[-1])])
    part = _run_chunk(
        group.run_model,
        group.y0_all[padded],
        group.keys_all[padded],
        group.horizon_s,
        group.cyclogram,
        group.magnetometer,
        group.controller,
        group.steps,
        lanes.size,
    )
    first = lanes % group.n_real == 0  # realisation 0 of a case: keep its energy and dipole records
    part["kinetic_energy_J"] = part["kinetic_energy_J"][first]
    part["dipole_A_m2"] = part["dipole_A_m2"][first]
    part["first_lanes"] = lanes[first]
    part["cases"] = np.asarray(group.members)[lanes // group.n_real]
    part["realisations"] = lanes % group.n_real
    return part


def _load_group_chunk(group: _Group, start: int, stop: int) -> dict:
    lanes = np.arange(start, stop)
    shapes = _chunk_shapes(lanes.size, int(np.count_nonzero(lanes % group.n_real == 0)))
    path = chunk_path(group.directory, start, stop)
    part = load_chunk(path, lanes, shapes)
    n_records = part["time_s"].size
    if any(part[name].shape[1] != n_records for name in ("rate_deg_s", "alpha_deg", "kinetic_energy_J", "dipole_A_m2")):
        message = f"--resume: checkpoint {path}: its records do not match its {n_records} record times"
        raise resume_refused([f"{message}; remove it, or run without --resume to start over"])
    return part


def run_detumbling_cases(cases, context, kind_name: str) -> list[CaseRun]:
    """Simulate every realisation of every case (grouped and chunked, see the module docstring).

    With ``context.checkpoint_dir`` each finished chunk of a group is saved in
    ``<checkpoint_dir>/group_<k>/`` (:mod:`aerostab.montecarlo.checkpoints`' chunk files and
    manifest; the manifest holds :func:`checkpoint_inputs`, their hash and a hash of the built
    model, controller, cyclogram and initial states); ``context.resume`` loads the finished
    chunks and computes only the others (and those whose file cannot be read), or refuses
    (:func:`~aerostab.montecarlo.checkpoints.resume_refused`) naming the inputs that differ.
    """
    grouped: dict[str, list[int]] = {}
    for index, case in enumerate(cases):
        grouped.setdefault(_group_key(case.study), []).append(index)
    groups = [
        _prepare_group(cases, members, position, context, kind_name)
        for position, members in enumerate(grouped.values())
    ]
    runs: list[CaseRun | None] = [None] * len(cases)
    plan = [(group, *finished_chunks(group.directory, group.bounds, context.resume)) for group in groups]
    bar = tqdm(
        total=sum(group.n_lanes for group in groups),
        desc=kind_name,
        unit="run",
        file=sys.stderr,
        disable=None if context.progress is None else not context.progress,
    )
    n_failed = 0
    for group, done, todo in plan:
        parts: dict[int, dict] = {}
        loaded, redo = load_finished_chunks(
            group.directory, done, lambda path, start, stop, group=group: _load_group_chunk(group, start, stop)
        )
        for (start, stop), part in loaded.items():
            parts[start] = part
            n_failed += int(np.count_nonzero(part["failed"]))
            bar.set_postfix(failed=n_failed, refresh=False)
            bar.update(stop - start)
        for start, stop in sorted(todo + redo):
            parts[start] = _compute_chunk(group, start, stop)
            if group.directory is not None:
                save_chunk(group.directory, start, stop, np.arange(start, stop), parts[start])
            n_failed += int(np.count_nonzero(parts[start]["failed"]))
            bar.set_postfix(failed=n_failed, refresh=False)
            bar.update(stop - start)
        ordered = [parts[start] for start in sorted(parts)]
        time_s = ordered[0]["time_s"]
        if not all(np.array_equal(part["time_s"], time_s) for part in ordered):
            message = f"--resume: checkpoints in {group.directory} have other record times than this run"
            raise resume_refused([f"{message}; run without --resume to start over"])
        stacked = {name: np.concatenate([part[name] for part in ordered]) for name in ordered[0] if name != "time_s"}
        first_records = {
            int(lane // group.n_real): (energy, dipole)
            for lane, energy, dipole in zip(
                stacked["first_lanes"], stacked["kinetic_energy_J"], stacked["dipole_A_m2"], strict=True
            )
        }
        for position, index in enumerate(group.members):
            rows = slice(position * group.n_real, (position + 1) * group.n_real)
            case = cases[index]
            energy, dipole = first_records[position]
            run = CaseRun(
                label=case.label,
                study=case.study,
                omega0_deg_s=omega0_deg_s(case.study.initial),
                time_s=time_s,
                rate_deg_s=stacked["rate_deg_s"][rows],
                alpha_deg=stacked["alpha_deg"][rows],
                kinetic_energy_J=energy,
                dipole_A_m2=dipole,
                final_state=stacked["final_state"][rows],
                failed=stacked["failed"][rows],
                initial_rates_deg_s=group.rates_deg_s[position],
            )
            judged = detumbling_metrics(
                time_s,
                run.rate_deg_s,
                case.study.detumbling.rate_threshold_deg_s,
                failed=run.failed,
                spin_up_margin_deg_s=case.study.detumbling.spin_up_margin_deg_s,
            )
            run.damping_time_s = judged["damping_time_s"]
            run.spun_up = judged["spun_up"]
            run.final_rate_deg_s = judged["final_rate_deg_s"]
            runs[index] = run
    bar.close()
    return runs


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
    for name in ("dt_measure_s", "dt_compute_s", "dt_control_s", "dt_delay_s", "gain"):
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
