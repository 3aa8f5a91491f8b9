"""The runs of the magnetic kinds: cases grouped by model, lanes chunked and sharded, chunks checkpointed
(:mod:`aerostab.study.kinds.magnetic`: the module notes)."""

import dataclasses
import functools
import math
import sys
import threading
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from aerostab import compilation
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
from aerostab.montecarlo.ensemble import Chunk, InProcess, lanes_per_chunk, realisation_mesh, shard_lanes
from aerostab.study.build import (
    build_controller,
    build_cyclogram,
    build_magnetometer,
    build_model,
    build_record_cyclogram,
    build_tip_off,
)
from aerostab.study.kinds.concurrent_runs import run_together, runs_at_once, stop_if_set
from aerostab.study.kinds.magnetic.checks import BYTES_PER_RECORD, CHUNK_MEMORY_BYTES, MAX_CHUNK_LANES
from aerostab.study.kinds.magnetic.sections import omega0_deg_s
from aerostab.study.kinds.magnetic.tables import CaseRun, detumbling_metrics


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
def initial_states(model, tip_off, seed, indices):
    """The states (n, 9) of realisations ``indices`` of ``tip_off`` (its own key stream per realisation,
    :func:`aerostab.montecarlo.dispersions.sample_batch`) and their drawn rates (n, 3) [rad/s]."""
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


def _run_chunk(mesh, model, y0s, keys, horizon_s, cyclogram, magnetometer, controller, steps, count: int) -> dict:
    """One chunk of lanes (padded to the compiled width) on ``mesh``: numpy records of its first ``count`` lanes."""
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


@dataclasses.dataclass(frozen=True, eq=False)
class DetumblingJob:
    """The lanes of a group of cases as a chunk job (picklable: an executor, ``--cluster`` too, ships it
    once per run, :class:`aerostab.montecarlo.ensemble.ChunkExecutor`). A chunk's indices are lanes
    (``case position · n_real + realisation``); each chunk runs as one batch of
    :func:`~aerostab.montecarlo.ensemble.lanes_per_chunk` lanes (whole vector registers per device).
    The noise keys travel as their raw data and implementation (``jax.random.key_data``)."""

    run_model: object
    magnetometer: object
    controller: object
    cyclogram: object
    steps: DetumblingSteps
    y0_all: np.ndarray
    key_data: np.ndarray
    key_impl: str
    horizon_s: float
    chunk_size: int
    n_real: int
    members: tuple

    def place(self, mesh):
        return mesh

    def batch_lanes(self, n_devices: int) -> int:
        return lanes_per_chunk(self.chunk_size, n_devices)

    def output_fields(self):
        return None  # the record count is known after the run: no fixed rows for --cluster jax

    def run_chunk(self, mesh, lanes: np.ndarray, width: int) -> dict:
        """The records of ``lanes`` (what a chunk file holds)."""
        lanes = np.asarray(lanes, dtype=np.int64)
        padded = np.concatenate([lanes, np.full(width - lanes.size, lanes[-1])])
        keys = jax.random.wrap_key_data(jnp.asarray(self.key_data[padded]), impl=self.key_impl)
        part = _run_chunk(
            mesh,
            self.run_model,
            jnp.asarray(self.y0_all[padded]),
            keys,
            self.horizon_s,
            self.cyclogram,
            self.magnetometer,
            self.controller,
            self.steps,
            lanes.size,
        )
        first = lanes % self.n_real == 0  # realisation 0 of a case: keep its energy and dipole records
        part["kinetic_energy_J"] = part["kinetic_energy_J"][first]
        part["dipole_A_m2"] = part["dipole_A_m2"][first]
        part["first_lanes"] = lanes[first]
        part["cases"] = np.asarray(self.members)[lanes // self.n_real]
        part["realisations"] = lanes % self.n_real
        return part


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

    job: DetumblingJob
    rates_deg_s: list[np.ndarray]
    directory: Path | None

    @property
    def members(self) -> tuple[int, ...]:
        return self.job.members

    @property
    def n_real(self) -> int:
        return self.job.n_real

    @property
    def n_lanes(self) -> int:
        return self.n_real * len(self.members)

    @property
    def bounds(self) -> list[tuple[int, int]]:
        chunk = self.job.chunk_size
        return [(start, min(start + chunk, self.n_lanes)) for start in range(0, self.n_lanes, chunk)]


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
        y0, rates = initial_states(model, build_tip_off(cases[index].study.initial), seed, indices)
        y0_parts.append(np.asarray(y0))
        rate_parts.append(np.rad2deg(np.asarray(rates)))
    y0_all = np.concatenate(y0_parts)
    keys_one = realisation_keys(seed, "sensor_noise", indices)
    key_data = np.concatenate([np.asarray(jax.random.key_data(keys_one))] * len(members))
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
    job = DetumblingJob(
        run_model=field_tabulated(model, horizon_s, y0_all),
        magnetometer=magnetometer,
        controller=controller,
        cyclogram=cyclogram,
        steps=steps,
        y0_all=y0_all,
        key_data=key_data,
        key_impl=str(jax.random.key_impl(keys_one)),
        horizon_s=horizon_s,
        chunk_size=chunk,
        n_real=n_real,
        members=tuple(members),
    )
    return _Group(job=job, rates_deg_s=rate_parts, directory=directory)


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
    n_failed, progress = [0], threading.Lock()

    def count(start, stop, part):
        with progress:  # the groups' threads share the bar
            n_failed[0] += int(np.count_nonzero(part["failed"]))
            bar.set_postfix(failed=n_failed[0], refresh=False)
            bar.update(stop - start)

    executor = context.executor or InProcess(realisation_mesh())

    def run_group(group, done, todo, stop_event) -> dict[int, dict]:
        """The group's chunks: loaded, or computed on the executor and saved as each arrives."""
        parts: dict[int, dict] = {}
        loaded, redo = load_finished_chunks(
            group.directory, done, lambda path, start, stop: _load_group_chunk(group, start, stop)
        )
        for (start, stop), part in loaded.items():
            parts[start] = part
            count(start, stop, part)
        chunks = [Chunk(start, stop, np.arange(start, stop)) for start, stop in sorted(todo + redo)]
        for chunk, part in executor.map_chunks(group.job, chunks) if chunks else ():
            parts[chunk.start] = part
            if group.directory is not None:
                save_chunk(group.directory, chunk.start, chunk.stop, np.arange(chunk.start, chunk.stop), part)
            count(chunk.start, chunk.stop, part)
            stop_if_set(stop_event)
        return parts

    # the groups at once on a cluster (their chunks interleave on the workers), else one after the other
    computed = run_together([functools.partial(run_group, *entry) for entry in plan], runs_at_once(context.executor))
    for (group, _, _), parts in zip(plan, computed, strict=True):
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
