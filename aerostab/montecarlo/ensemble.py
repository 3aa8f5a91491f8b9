"""Monte Carlo ensembles: ``vmap`` inside memory-bounded chunks, sharded over the local devices,
with checkpoints that a run resumes from (SPEC §8, §10).

Realisation ``i`` of a study with ``seed`` is a pure function of ``(seed, i)``:

1. ``key_i = realisation_key(seed, "tip_off", i)`` (:mod:`aerostab.montecarlo.dispersions`);
2. ``(α0, plane angle, ω0) = tip_off.sample(key_i)``;
3. ``y0 = initial_state(model, α0, ω0, rates_frame=tip_off.rates.frame, plane_angle_rad=plane)``;
4. :func:`aerostab.simulate.simulate` over the horizon without history: the integrator keeps
   only running reductions (α_max and its time, crossing counters, the state), so the memory
   of a realisation does not grow with the horizon.

Chunking. The realisations ``0 … n−1`` are put in the order of :func:`schedule` (sorted by
tip-off rate, so that a chunk holds lanes of similar work) and cut into chunks of
``chunk_size``; the same two compiled programs (below) run every chunk. Their batch has a fixed
number of lanes (the chunk size rounded up to whole vector registers on every device), and a short chunk (the
last one) is padded with repeats of its last index whose results are dropped, so nothing ever
recompiles. Each lane of the ``vmap`` is the same scalar program (the integrator lets every lane
choose its own step lengths, no lane waits for another), so the result of realisation ``i`` does
not depend on the chunk it is in, on the chunk size or on the device count — bit for bit, which
the tests check for several chunk sizes and for 1 and 2 devices.

Sharding. A chunk runs as two programs over a 1-D :class:`jax.sharding.Mesh` of
:func:`jax.local_devices` (axis ``"realisations"``), each traced and compiled once:

1. the initial states are drawn on the mesh's first device (:func:`_draw_initial_states`, a small
   single-device program);
2. the padded states are laid out with ``NamedSharding(mesh, PartitionSpec("realisations"))`` and
   integrated by one ``shard_map`` program (:func:`_integrate_sharded`): every device steps its
   own lanes in its own loop, with the model replicated and no communication.

Why two. The integration is elementwise per lane and gives the same bits in any chunk and on 1 or
N devices. The draw does not: inside a partitioned program XLA groups its arithmetic (the norm of
the orbital frame's axes, a cross product) into other loops, and where LLVM contracts a multiply
and an add into one FMA depends on that grouping (measured: 1 ulp of ``y0`` on 2 CPU devices).
Drawn by one single-device program, the states are the same whatever the mesh. Measured on the
2-core VM (2 CPU devices, the benchmark problem): the first chunk took 3.6 s (tracing and
compiling both programs) where a single-device program per device, called from a thread per
device, took 9.4 s (two compilations), and the chunks ran 25 % faster.
On the CPU, :func:`aerostab.compilation.configure_cpu_backend` makes one device per core (the CLI
calls it), which is how the ensemble uses every core. The lanes per device are padded to a
multiple of :data:`LANE_MULTIPLE`, so that no lane falls into the scalar tail of a vectorised loop.

Memory. Without a given ``chunk_size``, the chunk size is ``memory_budget_bytes`` (per device)
over :data:`BYTES_PER_REALISATION`, capped by ``max_chunk_size`` (so that checkpoints and the
progress bar stay frequent) and by ``n`` (no padding beyond the ensemble), and rounded down
to a multiple of the device count. The per-realisation estimate counts float64 words (see
:data:`BYTES_PER_REALISATION`); XLA's own memory analysis of the compiled chunk on CPU reports
about 0.7 kB per lane (temporaries + outputs), well inside it. The model, the atmosphere table
and the per-realisation results on the host (``n × 20`` words) come on top and do not grow with
the chunk.

Checkpoints (``checkpoint_dir``). Each finished chunk is written as
``chunk_<start>_<stop>.npz`` (positions in the schedule; the file holds the realisation
indices with the results; a temporary file, then ``os.replace``: a file that exists is
complete), next to ``manifest.json`` (seed, ``n_realisations``, chunk size, schedule, the caller's
``fingerprint`` of the study and a hash of the model, dispersion, horizon and integrator; a
fingerprint given as a mapping, the study's values, is stored by dotted key as ``inputs`` beside
its hash). ``resume=True`` loads the finished chunks and computes only the missing ones; a
manifest that does not match the run is refused (:func:`resume_refused`: one line per study key
that differs, or per manifest entry) instead of mixing results. A chunk file that cannot be read
(truncated, corrupt) is only a cache: a warning names it and its chunk is computed again, which
gives the same bits. ``resume=False`` starts over (old chunk files of the folder are removed). The
folder helpers (:func:`prepare_checkpoints`, :func:`save_chunk`, :func:`load_chunk`,
:func:`finished_chunks`, :func:`load_finished_chunks`) serve the other chunked runners too (the
magnetic study kinds).

Failures. A realisation whose state becomes non-finite (e.g. a decaying orbit that leaves the
atmosphere's altitude range, or a non-finite tip-off) has ``failed = True`` and NaN α_max; it
stays in the arrays, is counted in :attr:`EnsembleResult.n_failed`, shown on the progress bar
and reported by a :class:`RuntimeWarning` — never dropped.
"""

import dataclasses
import functools
import hashlib
import json
import os
import re
import sys
import time
import warnings
import zipfile
import zlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec
from tqdm import tqdm

from aerostab import compilation
from aerostab.dynamics import STATE_SIZE, AttitudeModel, initial_state
from aerostab.montecarlo.dispersions import TipOff, realisation_key, sample_batch
from aerostab.precision import require_x64
from aerostab.simulate import Integrator, simulate

#: Name of the mesh axis the realisations are sharded over.
REALISATION_AXIS = "realisations"

#: Default memory budget of one chunk, per device [bytes].
DEFAULT_MEMORY_BUDGET_BYTES = 512 * 2**20

#: Default cap on the chunk size: keeps checkpoints and progress updates frequent. On a GPU,
#: where wide batches pay, pass a larger ``max_chunk_size``.
DEFAULT_MAX_CHUNK_SIZE = 4096

#: Estimate of the device memory of one realisation inside a compiled chunk [bytes]: float64
#: words live at once per lane — scan carry (t, y (9), previous step (t, cos α, d cos α/dt),
#: best (cos α, t), two counters): 17; one RK4 step (y, four stages, the stage point, the new
#: y): 7 × 9 = 63; one right-hand side (DCM, environment sample, torques) and its JVP tangent
#: for dê/dt: 2 × 48 = 96; the Hermite minimum: 16; key, index and outputs: 22 — 214 words,
#: times 4 for buffers that XLA materialises across the batch between fusions.
BYTES_PER_REALISATION = 8 * 4 * (17 + 63 + 96 + 16 + 22)

_MANIFEST = "manifest.json"
_CHECKPOINT_FORMAT = "aerostab-ensemble-checkpoint/2"
_CHUNK_FILE = re.compile(r"^chunk_(\d+)_(\d+)\.npz$")

#: Per-realisation arrays of an :class:`EnsembleResult`: name → (trailing shape, dtype).
FIELDS = {
    "alpha_max_rad": ((), np.float64),
    "alpha_max_time_s": ((), np.float64),
    "final_state": ((STATE_SIZE,), np.float64),
    "initial_rates_rad_s": ((3,), np.float64),
    "alpha0_rad": ((), np.float64),
    "plane_angle_rad": ((), np.float64),
    "failed": ((), np.bool_),
    "crossings": ((), np.int64),
    "unlocated_crossings": ((), np.int64),
}


class CheckpointMismatchError(RuntimeError):
    """A checkpoint folder holds chunks of a different run (seed, size, chunking or model).

    Raised as the error of :func:`resume_refused`, which is also a
    :class:`~aerostab.study.StudyError` (``aerostab run --resume`` exits 2 listing what differs).
    """


class UnreadableChunkError(CheckpointMismatchError):
    """A chunk file cannot be read (truncated, corrupt): :func:`load_finished_chunks` has it computed again."""


@functools.cache
def _resume_refused_type() -> type:
    # made on first use: aerostab.study, where StudyError lives, imports this module
    from aerostab.study.errors import StudyError

    class ResumeRefusedError(StudyError, CheckpointMismatchError):
        """A checkpoint that ``--resume`` cannot continue: a CheckpointMismatchError and a StudyError."""

    ResumeRefusedError.__module__ = __name__
    return ResumeRefusedError


def resume_refused(issues: list[str]) -> CheckpointMismatchError:
    """The error that refuses to resume from a checkpoint: ``issues``, one line per problem.

    A :class:`CheckpointMismatchError` that is also a :class:`~aerostab.study.StudyError`: the
    study (or an option) asks for a run that the checkpoint does not hold, so ``aerostab run
    --resume`` prints each line, exits 2 and keeps the checkpoint.
    """
    return _resume_refused_type()(issues)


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
        chunk_size: realisations per chunk; ``n_devices``: devices the chunks were sharded over.
        computed_chunks, loaded_chunks: ``(start, stop)`` of the chunks computed in this call
            and of those loaded from checkpoints (positions in :func:`schedule`'s order).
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


# --------------------------------------------------------------------------------------------
# The compiled chunk


def _draw_initial_states(model, tip_off, seed, indices):
    """``(y0, rates, α0, plane angle)`` of realisations ``indices``: one program on one device."""
    rates_frame = tip_off.rates.frame

    def draw(index):
        alpha0, plane_angle, rates = tip_off.sample(realisation_key(seed, "tip_off", index))
        y0 = initial_state(model, alpha0, rates, rates_frame=rates_frame, plane_angle_rad=plane_angle)
        rates = jnp.broadcast_to(jnp.asarray(rates, dtype=float), (3,))
        return y0, rates, jnp.asarray(alpha0, dtype=float), jnp.asarray(plane_angle, dtype=float)

    # Initial states lane by lane (lax.map, a loop), not vmapped: initial_state multiplies 3×3
    # matrices, which under vmap become one GEMM over all lanes whose rounding depends on the
    # lane count and position (measured: 1 ulp), so results would depend on the chunk size. The
    # integration itself is elementwise (aerostab.components) and gives the same bits in every lane.
    return jax.lax.map(draw, indices)


def _integrate(model, y0, horizon_s, integrator):
    """Running reductions of the motions from the initial states ``y0`` (lanes, 9): a dict of arrays."""
    # no gradients flow through an ensemble: step until the horizon without a fixed step budget,
    # so that no lane ever runs out of steps for its face crossings (Integrator.until_horizon)
    stepping = dataclasses.replace(integrator, until_horizon=True)

    def one(y0):
        result = simulate(model, y0, horizon_s, stepping)
        return dict(
            alpha_max_rad=result.alpha_max_rad,
            alpha_max_time_s=result.alpha_max_time_s,
            final_state=result.final_state,
            failed=result.failed | ~jnp.isfinite(result.alpha_max_rad),
            crossings=result.crossings,
            unlocated_crossings=result.unlocated_crossings,
        )

    return jax.vmap(one)(y0)


def _integrate_sharded(mesh, model, y0, horizon_s, integrator):
    """:func:`_integrate` with the lanes sharded over ``mesh`` (``shard_map``: each device integrates
    its own lanes in its own loop, no communication; the model is replicated)."""
    dynamic, static = eqx.partition(model, eqx.is_array)

    def local(dynamic, y0):
        return _integrate(eqx.combine(dynamic, static), y0, horizon_s, integrator)

    lanes = PartitionSpec(REALISATION_AXIS)
    return jax.shard_map(local, mesh=mesh, in_specs=(PartitionSpec(), lanes), out_specs=lanes, check_vma=False)(
        dynamic, y0
    )


#: The two compiled programs of a chunk: values (model parameters, seed, indices, states) are
#: traced; the lane count, mesh, horizon and integrator are static — one trace and one
#: compilation of each serve every chunk.
_draw_initial_states_jit = compilation.filter_jit(_draw_initial_states)
_integrate_sharded_jit = compilation.filter_jit(_integrate_sharded)


# --------------------------------------------------------------------------------------------
# Chunk size and devices


def choose_chunk_size(
    n_realisations: int,
    n_devices: int = 1,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET_BYTES,
    *,
    bytes_per_realisation: int = BYTES_PER_REALISATION,
    max_chunk_size: int = DEFAULT_MAX_CHUNK_SIZE,
) -> int:
    """Chunk size from a per-device memory budget, a multiple of ``n_devices`` (at least ``n_devices``).

    ``min(budget / bytes_per_realisation · n_devices, max_chunk_size, n rounded up)``, rounded
    down to a multiple of the device count.
    """
    if n_devices < 1 or n_realisations < 1:
        raise ValueError(f"need n_realisations >= 1 and n_devices >= 1, got {n_realisations}, {n_devices}")
    by_memory = (int(memory_budget_bytes) // int(bytes_per_realisation)) * n_devices
    whole_ensemble = -(-n_realisations // n_devices) * n_devices
    size = min(by_memory, int(max_chunk_size), whole_ensemble)
    return max(n_devices, size // n_devices * n_devices)


def realisation_mesh(devices: Sequence | None = None) -> Mesh:
    """1-D mesh over ``devices`` (default: all local devices), axis :data:`REALISATION_AXIS`."""
    devices = list(jax.local_devices() if devices is None else devices)
    if not devices:
        raise ValueError("no devices to run the ensemble on")
    return Mesh(np.asarray(devices, dtype=object), (REALISATION_AXIS,))


#: Lanes per device are a multiple of this: XLA's CPU loops run the lanes that do not fill a
#: vector register (up to 8 float64 with AVX-512) as scalar code, whose rounding differs from the
#: vector code's (measured: 1 ulp of the final state, e.g. for the 9th lane of a 9-lane batch).
#: With whole registers only, every lane runs the same instructions wherever it sits.
LANE_MULTIPLE = 8


def whole_vector_lanes(lanes: int) -> int:
    """``lanes`` rounded up to a multiple of :data:`LANE_MULTIPLE`: the batch width to compile for
    one device (the padding lanes repeat a realisation and are dropped)."""
    return -(-int(lanes) // LANE_MULTIPLE) * LANE_MULTIPLE


def _lanes(chunk_size: int, n_devices: int) -> int:
    """Lanes of the compiled batch: :func:`whole_vector_lanes` of each device's share of the chunk."""
    return whole_vector_lanes(-(-chunk_size // n_devices)) * n_devices


class _Placed(NamedTuple):
    """The inputs of a run placed once: the draw's on the mesh's first device, the model for the
    integration replicated over the mesh (static parts untouched)."""

    draw: tuple
    model: AttitudeModel
    mesh: Mesh


def _place(model, tip_off, seed, mesh: Mesh) -> _Placed:
    first = mesh.devices.flat[0]
    draw_inputs = (model, tip_off, np.asarray(seed, dtype=np.int64))
    dynamic, static = eqx.partition(draw_inputs, eqx.is_array)
    model_dynamic, model_static = eqx.partition(model, eqx.is_array)
    replicated = jax.device_put(model_dynamic, NamedSharding(mesh, PartitionSpec()))
    return _Placed(
        draw=eqx.combine(jax.device_put(dynamic, first), static),
        model=eqx.combine(replicated, model_static),
        mesh=mesh,
    )


def _run_lanes(placed: _Placed, indices: np.ndarray, lanes: int, horizon_s, integrator):
    """One chunk: ``indices`` padded to ``lanes``; numpy results, padding dropped.

    Two programs, each compiled once: the initial states are drawn on the mesh's first device
    (:func:`_draw_initial_states`), then laid out with ``NamedSharding(mesh,
    PartitionSpec("realisations"))`` and integrated by one ``shard_map`` program in which every
    device steps its own lanes (:func:`_integrate_sharded`).
    """
    count = len(indices)
    padded = np.concatenate([indices, np.full(lanes - count, indices[-1], dtype=indices.dtype)])
    model, tip_off, seed = placed.draw
    first = placed.mesh.devices.flat[0]
    y0, rates, alpha0, plane_angle = _draw_initial_states_jit(model, tip_off, seed, jax.device_put(padded, first))
    y0 = jax.device_put(y0, NamedSharding(placed.mesh, PartitionSpec(REALISATION_AXIS)))
    outputs = _integrate_sharded_jit(placed.mesh, placed.model, y0, float(horizon_s), integrator)
    outputs = dict(outputs, initial_rates_rad_s=rates, alpha0_rad=alpha0, plane_angle_rad=plane_angle)
    return {name: np.asarray(outputs[name])[:count].astype(dtype) for name, (_, dtype) in FIELDS.items()}


def _allocate(n: int) -> dict[str, np.ndarray]:
    return {name: np.empty((n, *shape), dtype=dtype) for name, (shape, dtype) in FIELDS.items()}


def _check_inputs(model, tip_off, horizon_s, integrator):
    require_x64()
    if not isinstance(model, AttitudeModel):
        raise TypeError(f"model must be an AttitudeModel, got {type(model).__name__}")
    if not hasattr(tip_off, "sample") or not hasattr(getattr(tip_off, "rates", None), "frame"):
        raise TypeError(f"tip_off must be a TipOff (sample(key), rates.frame), got {type(tip_off).__name__}")
    if not isinstance(integrator, Integrator):
        raise TypeError(f"integrator must be an Integrator, got {type(integrator).__name__}")
    if not np.isfinite(horizon_s) or horizon_s <= 0:
        raise ValueError(f"horizon_s must be positive, got {horizon_s}")


def run_realisations(
    model: AttitudeModel,
    tip_off: TipOff,
    seed: int,
    indices,
    horizon_s: float,
    integrator: Integrator = Integrator(),
    *,
    chunk_size: int | None = None,
    devices: Sequence | None = None,
) -> dict[str, np.ndarray]:
    """Results of the given realisation ``indices`` only (replay), by the ensemble's own program.

    Row ``j`` equals row ``indices[j]`` of :func:`run_ensemble` for the same seed, bit for bit,
    whatever the chunk size or the device count (the lanes fill whole vector registers, see the
    module notes), within one process configuration (:mod:`aerostab.compilation`: XLA's fusion
    settings change the last bits).
    """
    _check_inputs(model, tip_off, horizon_s, integrator)
    indices = np.asarray(indices, dtype=np.int64).reshape(-1)
    if indices.size == 0 or np.any(indices < 0) or np.any(indices >= 2**32):
        raise ValueError("indices must be a non-empty list of integers in [0, 2**32)")
    mesh = realisation_mesh(devices)
    n_devices = mesh.devices.size
    chunk = choose_chunk_size(max(len(indices), 2 * n_devices), n_devices) if chunk_size is None else int(chunk_size)
    lanes = _lanes(chunk, n_devices)
    placed = _place(model, tip_off, seed, mesh)
    out = _allocate(len(indices))
    for start in range(0, len(indices), chunk):
        part = _run_lanes(placed, indices[start : start + chunk], lanes, horizon_s, integrator)
        for name, values in part.items():
            out[name][start : start + len(values)] = values
    return out


# --------------------------------------------------------------------------------------------
# Schedule: which realisations share a chunk


#: Realisations ordered together (a multiple of the chunk size is used): bounds the host memory
#: of the schedule for any ensemble size.
SCHEDULE_WINDOW = 2**20

#: Name of the schedule, stored in the checkpoint manifest.
SCHEDULE = "by-tip-off-rate/1"


#: Realisations per call of the schedule's sampler (one compiled shape for every run).
_SAMPLE_BLOCK = 4096


@eqx.filter_jit
def _tip_off_rate_magnitudes(tip_off, seed, indices):
    return jnp.linalg.norm(sample_batch(tip_off, seed, indices)[2], axis=-1)


def schedule(tip_off: TipOff, seed: int, n_realisations: int, chunk_size: int) -> np.ndarray:
    """Order in which realisations ``0 … n−1`` are run: chunk ``k`` is ``order[k·c:(k+1)·c]``.

    Within windows of :data:`SCHEDULE_WINDOW` realisations (rounded to whole chunks) the
    realisations are sorted by the magnitude of their tip-off rate. The integrator's ``while_loop``
    runs a chunk for as many steps as its busiest lane needs, and a lane's step count grows with
    its rate (each face crossing costs a step; measured correlation 0.9 between |ω0| and the
    crossing count): sorted chunks hold lanes of similar work, so fewer lanes idle (measured on
    the benchmark case at h = 12 s: 32 % idle lane-steps unsorted, 13 % sorted, chunks of 512).
    A lane's result does not depend on the other lanes of its batch, so the order changes no
    result, only the time; it is a pure function of ``(tip_off, seed, n, chunk_size)``, so a
    resumed run finds the same chunks.
    """
    n, chunk = int(n_realisations), int(chunk_size)
    window = min(max(chunk, SCHEDULE_WINDOW // chunk * chunk), -(-n // chunk) * chunk)
    rates = np.empty(n)
    seed_array = np.asarray(seed, dtype=np.int64)
    for start in range(0, n, _SAMPLE_BLOCK):
        # blocks of one fixed size (the last one padded): the sampler compiles once per process
        # (and tip-off law), whatever n and the chunk size
        block = np.arange(start, start + _SAMPLE_BLOCK, dtype=np.int64)
        stop = min(start + _SAMPLE_BLOCK, n)
        rates[start:stop] = np.asarray(_tip_off_rate_magnitudes(tip_off, seed_array, block))[: stop - start]
    order = np.empty(n, dtype=np.int64)
    for start in range(0, n, window):
        stop = min(start + window, n)
        order[start:stop] = start + np.argsort(rates[start:stop], kind="stable")
    return order


# --------------------------------------------------------------------------------------------
# Checkpoints


def model_fingerprint(*trees) -> str:
    """SHA-256 of pytrees: their structure (classes, static fields) and every array leaf's bytes."""
    digest = hashlib.sha256()
    for tree in trees:
        leaves, treedef = jax.tree_util.tree_flatten(tree)
        digest.update(str(treedef).encode())
        for leaf in leaves:
            if eqx.is_array(leaf) or isinstance(leaf, np.generic):
                array = np.asarray(leaf)
                digest.update(f"{array.dtype}{array.shape}".encode())
                digest.update(np.ascontiguousarray(array).tobytes())
            else:
                digest.update(repr(leaf).encode())
    return digest.hexdigest()


def _atomic_write_bytes(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


# The helpers below are shared with the other chunked runners (the magnetic study kinds): a
# folder of ``chunk_<start>_<stop>.npz`` files (positions in the runner's own order) beside a
# ``manifest.json`` that identifies the run.


def chunk_path(directory: Path, start: int, stop: int) -> Path:
    """``directory/chunk_<start>_<stop>.npz``: the checkpoint of positions ``start … stop − 1``."""
    return Path(directory) / f"chunk_{start}_{stop}.npz"


def save_chunk(directory: Path, start: int, stop: int, indices: np.ndarray, arrays: dict[str, np.ndarray]) -> None:
    """Write a finished chunk: its ``indices`` and ``arrays`` (a temporary file, then ``os.replace``)."""
    _atomic_write_bytes(chunk_path(directory, start, stop), lambda handle: np.savez(handle, indices=indices, **arrays))


def load_chunk(path: Path, indices: np.ndarray, shapes: dict[str, tuple]) -> dict[str, np.ndarray]:
    """The arrays ``shapes`` names from a chunk file, checked: the chunk must hold ``indices``.

    ``shapes`` maps each array name to its expected shape (``None`` for a length not known in
    advance). Raises :class:`CheckpointMismatchError` for an unreadable or foreign chunk.
    """
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError("not an .npz archive")
        with data:
            arrays = {name: data[name] for name in shapes}
            saved_indices = data["indices"]
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile, zlib.error) as error:
        message = f"checkpoint {path} is unreadable or incomplete ({type(error).__name__}: {error})"
        raise UnreadableChunkError(message) from error
    start_over = "remove it, or run without --resume to start over"
    if not np.array_equal(saved_indices, indices):
        raise resume_refused(
            [f"--resume: checkpoint {path} holds other realisations than this run's schedule; {start_over}"]
        )
    for name, shape in shapes.items():
        actual = arrays[name].shape
        fits = len(actual) == len(shape) and all(w is None or g == w for g, w in zip(actual, shape, strict=True))
        if not fits:
            expected = tuple("any" if want is None else want for want in shape)
            raise resume_refused(
                [f"--resume: checkpoint {path}: {name} has shape {actual}, expected {expected}; {start_over}"]
            )
    return arrays


def load_finished_chunks(directory: Path, done, load: Callable) -> tuple[dict, list]:
    """``({(start, stop): arrays}, redo)``: the finished chunks ``done``, read by ``load(path, start, stop)``.

    A chunk file that cannot be read (truncated or corrupt, :class:`UnreadableChunkError`) is only
    a cache: a :class:`RuntimeWarning` names it, and its ``(start, stop)`` is in ``redo``, for the
    caller to compute again as an uninterrupted run does (so the results keep their bits; the new
    file replaces the bad one).
    """
    parts, redo = {}, []
    for start, stop in done:
        try:
            parts[(start, stop)] = load(chunk_path(directory, start, stop), start, stop)
        except UnreadableChunkError as error:
            warnings.warn(f"{error}; computing that chunk again", RuntimeWarning, stacklevel=2)
            redo.append((start, stop))
    return parts, redo


def _load_chunk(path: Path, indices: np.ndarray) -> dict[str, np.ndarray]:
    count = len(indices)
    return load_chunk(path, indices, {name: (count, *shape) for name, (shape, _) in FIELDS.items()})


_MISSING = object()


def _shown(value) -> str:
    from aerostab.study.errors import format_value  # see _resume_refused_type

    return "nothing" if value is _MISSING else format_value(value)


def dotted_inputs(mapping: Mapping, prefix: str = "") -> dict:
    """A nested mapping by dotted key, in JSON values (as a manifest reads back): ``{"orbit.altitude_km": 330.0}``."""
    flat = {}
    for key, value in mapping.items():
        if isinstance(value, Mapping) and value:
            flat.update(dotted_inputs(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return json.loads(json.dumps(flat))


def _input_differences(saved_inputs: dict, inputs: dict) -> tuple[list[str], list[tuple]]:
    """Lines ``key: the checkpoint was made with A, got B`` for the dotted keys whose values differ, and the pairs."""
    lines, pairs = [], []
    for key in {**dict.fromkeys(inputs), **dict.fromkeys(saved_inputs)}:  # this run's keys first
        mine, theirs = inputs.get(key, _MISSING), saved_inputs.get(key, _MISSING)
        if mine != theirs:
            lines.append(f"{key}: the checkpoint was made with {_shown(theirs)}, got {_shown(mine)}")
            pairs.append((theirs, mine))
    return lines, pairs


def manifest_differences(saved: dict, manifest: dict) -> list[str]:
    """One line per difference between a checkpoint's manifest (``saved``) and this run's.

    With ``inputs`` on both sides (the study's values by dotted key) and different hashes
    (``fingerprint``), each key whose value differs: ``orbit.altitude_km: the checkpoint was made
    with 400, got 380``. Then the other entries that differ, ``--resume: the checkpoint's seed is
    11, this run's 12``, leaving out those that an input's difference explains (the same two
    values) and, when inputs differ, the hashes (they differ with them).
    """
    lines: list[str] = []
    explained = []
    inputs, saved_inputs = manifest.get("inputs"), saved.get("inputs")
    if (
        isinstance(inputs, dict)
        and isinstance(saved_inputs, dict)
        and saved.get("fingerprint") != manifest.get("fingerprint")
    ):
        lines, explained = _input_differences(saved_inputs, inputs)
    inputs_differ = bool(lines)
    for key in {**dict.fromkeys(manifest), **dict.fromkeys(saved)}:
        mine, theirs = manifest.get(key, _MISSING), saved.get(key, _MISSING)
        if key == "inputs" or mine == theirs or (theirs, mine) in explained:
            continue
        if inputs_differ and key in ("fingerprint", "model_fingerprint"):
            continue
        if key == "model_fingerprint":
            lines.append(
                "--resume: the checkpoint was made with another model, dispersion or integrator (its model_fingerprint "
                "differs): by another version of aerostab or of its data"
            )
        else:
            lines.append(f"--resume: the checkpoint's {key} is {_shown(theirs)}, this run's {_shown(mine)}")
    return lines


def check_resumable(directory: Path, study_values: Mapping) -> None:
    """Refuse at once (:func:`resume_refused`) to resume from ``directory`` with other study values.

    For a study of several cases, each with its own checkpoint folder: called for every case
    before any runs, so that a changed later case is reported before an earlier one is computed.
    Only the saved ``inputs`` are compared (the rest, :func:`prepare_checkpoints` checks when the
    case runs); a folder without a manifest, or a manifest without inputs, passes.
    """
    path = Path(directory) / _MANIFEST
    try:
        saved = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    saved_inputs = saved.get("inputs") if isinstance(saved, dict) else None
    if not isinstance(saved_inputs, dict):
        return
    lines, _ = _input_differences(saved_inputs, dotted_inputs(study_values))
    if lines:
        head = (
            f"--resume: the checkpoints in {directory} belong to a different run; resume with the same study "
            "and options, or run without --resume to start over"
        )
        raise resume_refused([head, *lines])


def prepare_checkpoints(directory: Path, manifest: dict, resume: bool, chunk_size: int | None) -> dict:
    """Check or (re)start a checkpoint folder; returns the manifest in force.

    With ``resume`` and a ``manifest.json`` in ``directory``: the saved manifest must match
    ``manifest`` (JSON-able; a ``chunk_size`` of the saved one is adopted when the caller did
    not choose one, ``chunk_size=None``), else :func:`resume_refused` lists what differs
    (:func:`manifest_differences`: the study's dotted keys where the manifest holds ``inputs``).
    Otherwise the folder starts over: its chunk files are removed and ``manifest`` is written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / _MANIFEST
    if resume and path.exists():
        try:
            saved = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(saved, dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as error:
            message = (
                f"--resume: {path} is unreadable ({error}); run without --resume (or remove {directory}) to start over"
            )
            raise resume_refused([message]) from error
        saved_chunk = saved.get("chunk_size")
        if chunk_size is None and isinstance(saved_chunk, int) and saved_chunk > 0:
            # resume with the chunking the checkpoints were made with
            manifest = {**manifest, "chunk_size": saved_chunk}
        differences = manifest_differences(saved, manifest)
        if differences:
            head = (
                f"--resume: the checkpoints in {directory} belong to a different run; resume with the same study "
                "and options, or run without --resume to start over"
            )
            raise resume_refused([head, *differences])
        return manifest
    for stale in directory.iterdir():
        if _CHUNK_FILE.match(stale.name):
            stale.unlink()
    _atomic_write_bytes(path, lambda handle: handle.write((json.dumps(manifest, indent=2) + "\n").encode()))
    return manifest


def finished_chunks(directory: Path | None, bounds, resume: bool) -> tuple[list, list]:
    """``(done, todo)``: the ``(start, stop)`` of ``bounds`` whose chunk file exists (only with
    ``resume`` and a folder), and the others, in order."""
    done, todo = [], []
    for start, stop in bounds:
        if resume and directory is not None and chunk_path(directory, start, stop).exists():
            done.append((start, stop))
        else:
            todo.append((start, stop))
    return done, todo


# --------------------------------------------------------------------------------------------
# The ensemble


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
) -> EnsembleResult:
    """Run realisations ``0 … n_realisations − 1`` of the tip-off dispersion ``tip_off`` (SPEC §8).

    Args:
        model: the attitude model (spacecraft, environment, torques).
        tip_off: the initial-condition dispersion, ``sample(key) -> (α0, plane angle, ω0 (3,))``
            with rates relative to ``tip_off.rates.frame``.
        seed: the study seed; realisation ``i`` uses ``realisation_key(seed, "tip_off", i)``.
        n_realisations: ensemble size.
        horizon_s: simulated time [s] (static: fixes the scan length).
        integrator: integrator settings (static).
        chunk_size: realisations per chunk; default from ``memory_budget_bytes`` (per device)
            and ``max_chunk_size`` (:func:`choose_chunk_size`), or, when resuming, the chunk
            size of the checkpoints. Results do not depend on it.
        checkpoint_dir: folder for finished chunks and the manifest (none: no checkpoints).
        resume: load the finished chunks of ``checkpoint_dir`` and compute only the others.
        fingerprint: identity of the study, stored in the manifest and checked on resume,
            together with a hash of model, dispersion, horizon and integrator: a string (e.g. a
            hash of the resolved study file), or the study's values as a JSON-able mapping (e.g.
            ``study.model_dump(mode="json")``), stored by dotted key beside its hash, so that a
            resume with another study names the keys that differ.
        progress: tqdm bar over the chunks on stderr (``None``: only on a terminal).
        devices: devices to shard the chunks over (default: all local devices).
        on_chunk: called with ``(start, stop)`` after each computed chunk is stored.

    Returns:
        :class:`EnsembleResult` with every realisation, failed ones flagged (a
        :class:`RuntimeWarning` names how many failed).
    """
    started = time.perf_counter()
    _check_inputs(model, tip_off, horizon_s, integrator)
    n = int(n_realisations)
    if n < 1 or n > 2**32:
        raise ValueError(f"n_realisations must be between 1 and 2**32, got {n_realisations}")
    if chunk_size is not None and int(chunk_size) < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size}")
    mesh = realisation_mesh(devices)
    n_devices = int(mesh.devices.size)
    chosen = None if chunk_size is None else int(chunk_size)

    directory = None if checkpoint_dir is None else Path(checkpoint_dir)
    if directory is not None:
        inputs = dotted_inputs(fingerprint) if isinstance(fingerprint, Mapping) else None
        if inputs is not None:
            fingerprint = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]
        manifest = {
            "format": _CHECKPOINT_FORMAT,
            "seed": int(seed),
            "n_realisations": n,
            "chunk_size": chosen or choose_chunk_size(n, n_devices, memory_budget_bytes, max_chunk_size=max_chunk_size),
            "schedule": SCHEDULE,
            "fingerprint": fingerprint,
            "model_fingerprint": model_fingerprint(model, tip_off, float(horizon_s), integrator),
            **({"inputs": inputs} if inputs is not None else {}),
        }
        manifest = prepare_checkpoints(directory, manifest, resume, chosen)
        chunk = int(manifest["chunk_size"])
    else:
        chunk = chosen or choose_chunk_size(n, n_devices, memory_budget_bytes, max_chunk_size=max_chunk_size)

    lanes = _lanes(chunk, n_devices)
    placed = _place(model, tip_off, seed, mesh)
    out = _allocate(n)
    computed, loaded = [], []
    order = schedule(tip_off, seed, n, chunk)
    bounds = [(start, min(start + chunk, n)) for start in range(0, n, chunk)]
    done, todo = finished_chunks(directory, bounds, resume)
    parts, redo = load_finished_chunks(directory, done, lambda path, start, stop: _load_chunk(path, order[start:stop]))
    for (start, stop), part in parts.items():
        for name, values in part.items():
            out[name][order[start:stop]] = values
        loaded.append((start, stop))
    todo = sorted(todo + redo)

    show = sys.stderr.isatty() if progress is None else bool(progress)
    with tqdm(
        total=len(bounds), initial=len(loaded), unit="chunk", desc="realisations", file=sys.stderr, disable=not show
    ) as bar:
        n_failed = sum(int(np.count_nonzero(out["failed"][order[a:b]])) for a, b in loaded)
        bar.set_postfix(failed=n_failed, refresh=False)
        for start, stop in todo:
            indices = order[start:stop]
            part = _run_lanes(placed, indices, lanes, horizon_s, integrator)
            if directory is not None:
                save_chunk(directory, start, stop, indices, part)
            for name, values in part.items():
                out[name][indices] = values
            computed.append((start, stop))
            n_failed += int(np.count_nonzero(part["failed"]))
            bar.set_postfix(failed=n_failed, refresh=False)
            bar.update(1)
            if on_chunk is not None:
                on_chunk(start, stop)

    result = EnsembleResult(
        **out,
        seed=int(seed),
        rates_frame=str(tip_off.rates.frame),
        horizon_s=float(horizon_s),
        chunk_size=chunk,
        n_devices=n_devices,
        computed_chunks=tuple(computed),
        loaded_chunks=tuple(loaded),
        wall_time_s=time.perf_counter() - started,
    )
    if result.n_failed:
        first = ", ".join(str(i) for i in result.failed_indices[:10])
        more = ", …" if result.n_failed > 10 else ""
        warnings.warn(
            f"{result.n_failed} of {n} realisations failed (non-finite state; NaN alpha_max): indices {first}{more}",
            RuntimeWarning,
            stacklevel=2,
        )
    return result
