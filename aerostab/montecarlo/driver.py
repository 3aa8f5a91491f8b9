"""The driver of an ensemble run: checkpoints, the executor, progress, and where the results go.

:func:`run_ensemble` and :func:`run_ensemble_stored` run realisations ``0 … n − 1`` of a tip-off
dispersion through the chunks of :mod:`aerostab.montecarlo.ensemble` (its module notes give the
chunking, sharding and bit-identity rules). Both plan the run the same way (chunk size, schedule,
checkpoint manifest), hand the chunks still to compute to an executor (:class:`~aerostab.montecarlo.ensemble.InProcess`
or a cluster of :mod:`aerostab.cluster`) and store each chunk as it arrives: its checkpoint file, the
progress bar, the failure count. They differ only in what they keep:

- :func:`run_ensemble` also copies every chunk into arrays of n rows and returns an
  :class:`EnsembleResult` (145 bytes per realisation: up to some 10⁶ realisations);
- :func:`run_ensemble_stored` keeps nothing but the chunk files and returns an
  :class:`~aerostab.montecarlo.chunk_store.EnsembleStore` over them, read a field or a window at a
  time: the driver's memory stays bounded at 10⁷ realisations and beyond (the schedule, 16 bytes
  per realisation, and a few chunks).

Checkpoints (:mod:`aerostab.montecarlo.checkpoints`): a chunk file per finished chunk beside a
manifest of seed, size, chunk size, schedule, the caller's ``fingerprint`` (the study's values by
dotted key, when given as a mapping) and a hash of model, dispersion, horizon and integrator.
``resume=True`` keeps the finished chunks and computes only the others; a manifest that does not
match is refused, naming what differs. A realisation whose state becomes non-finite has
``failed = True`` and NaN α_max; it is counted, shown on the progress bar and reported by a
:class:`RuntimeWarning`, never dropped.
"""

import dataclasses
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from aerostab.dynamics import AttitudeModel
from aerostab.montecarlo.checkpoints import (
    dotted_inputs,
    finished_chunks,
    inputs_fingerprint,
    load_chunk,
    load_finished_chunks,
    model_fingerprint,
    prepare_checkpoints,
    save_chunk,
)
from aerostab.montecarlo.chunk_store import FIELDS, EnsembleStore
from aerostab.montecarlo.dispersions import TipOff
from aerostab.montecarlo.ensemble import (
    DEFAULT_MAX_CHUNK_SIZE,
    DEFAULT_MEMORY_BUDGET_BYTES,
    SCHEDULE,
    Chunk,
    ChunkExecutor,
    ChunkJob,
    InProcess,
    allocate_fields,
    check_inputs,
    choose_chunk_size,
    realisation_mesh,
    schedule,
    schedule_window,
)
from aerostab.simulate import Integrator

_CHECKPOINT_FORMAT = "aerostab-ensemble-checkpoint/2"


@dataclasses.dataclass(frozen=True, eq=False)
class EnsembleResult:
    """Per-realisation results (numpy, row ``i`` = realisation ``i``) and how they were made.

    Attributes:
        alpha_max_rad: maximum spatial angle of attack over the horizon [rad] (NaN if failed).
        alpha_max_time_s: time of that maximum [s] (NaN if failed).
        final_state: state vector at the horizon (9,) (see :mod:`aerostab.dynamics`).
        initial_rates_rad_s: the sampled tip-off rates (3,) [rad/s], relative to ``rates_frame``.
        alpha0_rad, plane_angle_rad: the sampled initial tilt and its plane [rad].
        failed: the state became non-finite.
        crossings, unlocated_crossings: integrator counters (:class:`~aerostab.simulate.SimulationResult`).
        seed, rates_frame, horizon_s: what was run.
        chunk_size: realisations per chunk; ``n_devices``: this process's devices, for which the chunk size
            was chosen (in process the chunks are sharded over them; on ``--cluster`` each worker
            shards over its own, and the results do not depend on it).
        computed_chunks, loaded_chunks: ``(start, stop)`` of the chunks computed in this call
            and of those loaded from checkpoints (positions in the schedule's order).
        wall_time_s: wall time of the call.
    """

    alpha_max_rad: np.ndarray
    alpha_max_time_s: np.ndarray
    final_state: np.ndarray
    initial_rates_rad_s: np.ndarray
    alpha0_rad: np.ndarray
    plane_angle_rad: np.ndarray
    failed: np.ndarray
    crossings: np.ndarray
    unlocated_crossings: np.ndarray
    seed: int
    rates_frame: str
    horizon_s: float
    chunk_size: int
    n_devices: int
    computed_chunks: tuple[tuple[int, int], ...] = ()
    loaded_chunks: tuple[tuple[int, int], ...] = ()
    wall_time_s: float = 0.0

    @property
    def n_realisations(self) -> int:
        return int(self.alpha_max_rad.shape[0])

    @property
    def n_failed(self) -> int:
        """Number of failed realisations (non-finite state)."""
        return int(np.count_nonzero(self.failed))

    @property
    def failed_indices(self) -> np.ndarray:
        return np.flatnonzero(self.failed)

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-realisation arrays by name (e.g. for ``np.savez``)."""
        return {name: getattr(self, name) for name in FIELDS}


def _load_chunk(path: Path, indices: np.ndarray) -> dict[str, np.ndarray]:
    count = len(indices)
    return load_chunk(path, indices, {name: (count, *shape) for name, (shape, _) in FIELDS.items()})


def _manifest(model, tip_off, seed, n, chunk, horizon_s, integrator, fingerprint) -> dict:
    """The checkpoint manifest of a run; a ``fingerprint`` mapping is stored by dotted key beside its hash."""
    inputs = dotted_inputs(fingerprint) if isinstance(fingerprint, Mapping) else None
    return {
        "format": _CHECKPOINT_FORMAT,
        "seed": int(seed),
        "n_realisations": n,
        "chunk_size": chunk,
        "schedule": SCHEDULE,
        "fingerprint": fingerprint if inputs is None else inputs_fingerprint(inputs),
        "model_fingerprint": model_fingerprint(model, tip_off, float(horizon_s), integrator),
        **({"inputs": inputs} if inputs is not None else {}),
    }


@dataclasses.dataclass
class _Run:
    """A planned run: its size, chunks, schedule and checkpoint folder; filled in as chunks arrive."""

    n: int
    chunk: int
    n_devices: int
    directory: Path | None
    order: np.ndarray
    bounds: list[tuple[int, int]]
    job: ChunkJob
    mesh: object
    started: float
    computed: list = dataclasses.field(default_factory=list)
    loaded: list = dataclasses.field(default_factory=list)
    n_failed: int = 0


def _plan(model, tip_off, seed, n_realisations, horizon_s, integrator, options) -> _Run:
    started = time.perf_counter()
    check_inputs(model, tip_off, horizon_s, integrator)
    n = int(n_realisations)
    if n < 1 or n > 2**32:
        raise ValueError(f"n_realisations must be between 1 and 2**32, got {n_realisations}")
    chunk_size = options["chunk_size"]
    if chunk_size is not None and int(chunk_size) < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size}")
    mesh = realisation_mesh(options["devices"])
    n_devices = int(mesh.devices.size)
    chosen = None if chunk_size is None else int(chunk_size)
    chunk = chosen or choose_chunk_size(
        n, n_devices, options["memory_budget_bytes"], max_chunk_size=options["max_chunk_size"]
    )
    directory = None if options["checkpoint_dir"] is None else Path(options["checkpoint_dir"])
    if directory is not None:
        manifest = _manifest(model, tip_off, seed, n, chunk, horizon_s, integrator, options["fingerprint"])
        chunk = int(prepare_checkpoints(directory, manifest, options["resume"], chosen)["chunk_size"])
    return _Run(
        n=n,
        chunk=chunk,
        n_devices=n_devices,
        directory=directory,
        order=schedule(tip_off, seed, n, chunk),
        bounds=[(start, min(start + chunk, n)) for start in range(0, n, chunk)],
        job=ChunkJob(model, tip_off, int(seed), chunk, float(horizon_s), integrator, options["lanes_per_device"]),
        mesh=mesh,
        started=started,
    )


def _execute(run: _Run, options, keep: Callable[[np.ndarray, dict], None] | None) -> None:
    """Load the finished chunks (with ``resume``), compute the others and store each as it arrives:
    its checkpoint file, the progress bar, ``keep(indices, arrays)`` when given (``run`` is updated)."""
    order, directory = run.order, run.directory

    def load(path, start, stop):
        part = _load_chunk(path, order[start:stop])
        if keep is not None:
            keep(order[start:stop], part)
        return int(np.count_nonzero(part["failed"]))

    done, todo = finished_chunks(directory, run.bounds, options["resume"])
    failures, redo = load_finished_chunks(directory, done, load)
    run.loaded.extend(failures)
    run.n_failed = sum(failures.values())
    todo = sorted(todo + redo)

    progress = options["progress"]
    show = sys.stderr.isatty() if progress is None else bool(progress)
    with tqdm(
        total=len(run.bounds),
        initial=len(run.loaded),
        unit="chunk",
        desc=options["progress_label"],
        file=sys.stderr,
        disable=not show,
    ) as bar:
        bar.set_postfix(failed=run.n_failed, refresh=False)
        chunks = [Chunk(start, stop, order[start:stop]) for start, stop in todo]
        finishing = (options["executor"] or InProcess(run.mesh)).map_chunks(run.job, chunks)

        def stored(start, stop, part):  # the chunk's file is complete (or there is no folder)
            run.computed.append((start, stop))
            run.n_failed += int(np.count_nonzero(part["failed"]))
            bar.set_postfix(failed=run.n_failed, refresh=False)
            bar.update(1)
            if options["on_chunk"] is not None:
                options["on_chunk"](start, stop)

        def save(start, stop, indices, part):  # save_chunk looked up here: the tests replace it
            if directory is not None:
                save_chunk(directory, start, stop, indices, part)

        # A chunk's file is written by a second thread while the next chunk computes (both release
        # the GIL): at a tenth of an orbit the writing was 28 % of the driver's time. At most one
        # file is in writing; the chunk counts as stored once it is written, and leaving the block
        # (an error, Ctrl-C) waits for it: nothing computed is lost.
        writing = None  # (future, start, stop, part) of the chunk whose file is being written
        with ThreadPoolExecutor(1, thread_name_prefix="aerostab-chunk-files") as writer:
            try:
                for (start, stop, indices), part in finishing:
                    if keep is not None:
                        keep(indices, part)
                    if writing is not None:
                        writing[0].result()
                        stored(*writing[1:])
                    writing = (writer.submit(save, start, stop, indices, part), start, stop, part)
                if writing is not None:
                    writing[0].result()
                    stored(*writing[1:])
            finally:  # an error or Ctrl-C here: the executor stops the chunks not yet done
                getattr(finishing, "close", lambda: None)()
        if len(run.computed) != len(chunks):  # an executor that lost chunks must not leave rows unset
            missing = sorted(set(todo) - set(run.computed))
            raise RuntimeError(
                f"the executor returned {len(run.computed)} of {len(chunks)} chunks; missing {missing[:5]}"
            )


def _warn_failed(n_failed: int, n: int, failed_indices: Callable[[], np.ndarray]) -> None:
    if n_failed:
        shown = failed_indices()[:10]
        more = ", …" if n_failed > 10 else ""
        warnings.warn(
            f"{n_failed} of {n} realisations failed (non-finite state; NaN alpha_max): indices "
            f"{', '.join(str(i) for i in shown)}{more}",
            RuntimeWarning,
            stacklevel=3,
        )


def run_ensemble(
    model: AttitudeModel,
    tip_off: TipOff,
    seed: int,
    n_realisations: int,
    horizon_s: float,
    integrator: Integrator = Integrator(),
    *,
    chunk_size: int | None = None,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET_BYTES,
    max_chunk_size: int = DEFAULT_MAX_CHUNK_SIZE,
    checkpoint_dir=None,
    resume: bool = False,
    fingerprint: str | None = None,
    progress: bool | None = True,
    devices: Sequence | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    executor: ChunkExecutor | None = None,
    progress_label: str = "realisations",
    lanes_per_device: int | None = None,
) -> EnsembleResult:
    """Run realisations ``0 … n_realisations − 1`` of the tip-off dispersion ``tip_off``, in memory.

    Args:
        model: the attitude model (spacecraft, environment, torques).
        tip_off: the initial-condition dispersion, ``sample(key) -> (α0, plane angle, ω0 (3,))``
            with rates relative to ``tip_off.rates.frame``.
        seed: the study seed; realisation ``i`` uses ``realisation_key(seed, "tip_off", i)``.
        n_realisations: ensemble size.
        horizon_s: simulated time [s] (static: fixes the scan length).
        integrator: integrator settings (static).
        chunk_size: realisations per chunk; default from ``memory_budget_bytes`` (per device)
            and ``max_chunk_size`` (:func:`~aerostab.montecarlo.ensemble.choose_chunk_size`), or,
            when resuming, the chunk size of the checkpoints. Results do not depend on it.
        checkpoint_dir: folder for finished chunks and the manifest (none: no checkpoints).
        resume: load the finished chunks of ``checkpoint_dir`` and compute only the others.
        fingerprint: identity of the study, stored in the manifest and checked on resume: a
            string, or the study's values as a JSON-able mapping (``study.model_dump(mode="json")``),
            stored by dotted key beside its hash so that a refused resume names the keys that differ.
        progress: tqdm bar over the chunks on stderr (``None``: only on a terminal), named
            ``progress_label``.
        devices: devices to shard the chunks over (default: all local devices).
        on_chunk: called with ``(start, stop)`` after each computed chunk is stored.
        lanes_per_device: the most lanes a device integrates at once (a chunk wider than that runs in
            batches); default :data:`~aerostab.montecarlo.lanes.CPU_LANES_PER_DEVICE` on a CPU, no cap on a GPU;
            0: the whole chunk at once.
        executor: runs the chunks still to compute (:class:`~aerostab.montecarlo.ensemble.ChunkExecutor`,
            e.g. a cluster of :mod:`aerostab.cluster`); default ``InProcess`` on ``devices``. Results
            do not depend on it.

    Returns:
        :class:`EnsembleResult` with every realisation, failed ones flagged (a
        :class:`RuntimeWarning` names how many failed).
    """
    options = dict(locals())
    run = _plan(model, tip_off, seed, n_realisations, horizon_s, integrator, options)
    out = allocate_fields(run.n)

    def keep(indices, part):
        for name, values in part.items():
            out[name][indices] = values

    _execute(run, options, keep)
    result = EnsembleResult(
        **out,
        seed=int(seed),
        rates_frame=str(tip_off.rates.frame),
        horizon_s=float(horizon_s),
        chunk_size=run.chunk,
        n_devices=run.n_devices,
        computed_chunks=tuple(run.computed),
        loaded_chunks=tuple(run.loaded),
        wall_time_s=time.perf_counter() - run.started,
    )
    _warn_failed(result.n_failed, run.n, lambda: result.failed_indices)
    return result


def run_ensemble_stored(
    model: AttitudeModel,
    tip_off: TipOff,
    seed: int,
    n_realisations: int,
    horizon_s: float,
    integrator: Integrator = Integrator(),
    *,
    checkpoint_dir,
    chunk_size: int | None = None,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET_BYTES,
    max_chunk_size: int = DEFAULT_MAX_CHUNK_SIZE,
    resume: bool = False,
    fingerprint: str | None = None,
    progress: bool | None = True,
    devices: Sequence | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    executor: ChunkExecutor | None = None,
    progress_label: str = "realisations",
    lanes_per_device: int | None = None,
) -> EnsembleStore:
    """:func:`run_ensemble` keeping the results only in the chunk files of ``checkpoint_dir`` (required).

    The same chunks, checkpoints and bits as :func:`run_ensemble`; the driver holds no array of n
    rows beyond the schedule. Read the results with :meth:`EnsembleStore.field` or
    :meth:`EnsembleStore.windows` before the folder is removed.
    """
    if checkpoint_dir is None:
        raise ValueError("run_ensemble_stored needs a checkpoint_dir: its chunk files are the results")
    options = dict(locals())
    run = _plan(model, tip_off, seed, n_realisations, horizon_s, integrator, options)
    _execute(run, options, keep=None)
    store = EnsembleStore(
        directory=run.directory,
        n_realisations=run.n,
        chunk_size=run.chunk,
        window=schedule_window(run.n, run.chunk),
        bounds=tuple(run.bounds),
        n_failed=run.n_failed,
        seed=int(seed),
        rates_frame=str(tip_off.rates.frame),
        horizon_s=float(horizon_s),
        n_devices=run.n_devices,
        computed_chunks=tuple(run.computed),
        loaded_chunks=tuple(run.loaded),
        wall_time_s=time.perf_counter() - run.started,
    )
    _warn_failed(store.n_failed, run.n, lambda: store.failed_indices)
    return store
