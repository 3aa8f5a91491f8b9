"""Monte Carlo ensembles: ``vmap`` inside memory-bounded chunks, sharded over the local devices
(docs/models.md#monte-carlo-conventions).

Realisation ``i`` of a study with ``seed`` is a pure function of ``(seed, i)``: its tip-off
``(α0, plane angle, ω0)`` is drawn with ``realisation_key(seed, "tip_off", i)``
(:mod:`aerostab.montecarlo.dispersions`), its initial state is
:func:`aerostab.dynamics.initial_state`, and :func:`aerostab.simulate.simulate` integrates it over
the horizon keeping only running reductions (α_max and its time, crossing counters, the state), so
a realisation's memory does not grow with the horizon.

Chunking. The realisations are put in :func:`schedule`'s order (by tip-off rate, so that a chunk
holds lanes of similar work) and cut into chunks of ``chunk_size``, each run in batches of a fixed
lane count (each device's share rounded up to whole vector registers, :data:`LANE_MULTIPLE`, and
capped by the cache, below); a short batch is padded with repeats of its last index, whose results
are dropped, so nothing recompiles. Every lane is the same scalar program choosing its own steps, so the result of
realisation ``i`` does not depend on its chunk, the chunk size or the device count, bit for bit
(the tests check several chunk sizes and 1 and 2 devices).

Sharding. A chunk runs as two programs over a 1-D :class:`jax.sharding.Mesh` of
:func:`jax.local_devices` (axis ``"realisations"``), each compiled once: the initial states are
drawn on the mesh's first device (:func:`_draw_initial_states`), then integrated by one
``shard_map`` program (:func:`_integrate_sharded`) in which every device steps its own lanes, the
model replicated, no communication. The draw is kept on one device because inside a partitioned
program XLA groups its arithmetic differently and LLVM's FMA contraction follows (measured: 1 ulp
of ``y0`` on 2 CPU devices). Measured on the 2-core VM (2 CPU devices): the first chunk took 3.6 s
(tracing and compiling both) against 9.4 s for a program per device called from threads, and the
chunks ran 25 % faster. On the CPU, :func:`aerostab.compilation.configure_cpu_backend` makes one
device per core (the CLI calls it).

Memory and caches. Without a given ``chunk_size`` the chunk is ``memory_budget_bytes`` (per device)
over :data:`BYTES_PER_REALISATION`, capped by ``max_chunk_size`` (4096: frequent checkpoints and
progress) and by ``n``, rounded down to a multiple of the device count. A chunk runs in batches of
at most the lanes per device measured fastest on the CPU (:func:`job_batch_lanes`,
:func:`aerostab.montecarlo.lanes.default_lanes_per_device`, ``benchmarks/results/chunk_sweep.md``),
one compiled program for every batch. XLA's memory analysis of the compiled batch on CPU reports
about 0.7 kB per lane, well inside the estimate.

The run (:mod:`aerostab.montecarlo.driver`: ``run_ensemble``, ``run_ensemble_stored``) plans the
chunks, keeps the checkpoints and hands the chunks still to compute to an executor
(:class:`ChunkExecutor`): it gets the run's :class:`ChunkJob` (everything a chunk needs but its
indices) and the :class:`Chunk` list, and yields each chunk's results as it finishes, in any order.
The default, :class:`InProcess`, runs them one after the other on this process's mesh;
:mod:`aerostab.cluster` runs them as tasks on a cluster. The driver stores every chunk as it
arrives, so the results do not depend on the executor or the order.

Failures. A realisation whose state becomes non-finite (e.g. an orbit decaying out of the
atmosphere's altitude range) has ``failed = True`` and NaN α_max (the driver counts and reports it).
"""

import dataclasses
from collections.abc import Iterator, Sequence
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from aerostab import compilation
from aerostab.dynamics import AttitudeModel, initial_state
from aerostab.montecarlo.chunk_store import FIELDS
from aerostab.montecarlo.dispersions import TipOff, realisation_key, sample_batch
from aerostab.montecarlo.lanes import (  # noqa: F401 - re-exported: the ensemble's lane rules
    LANE_MULTIPLE,
    batch_lanes,
    default_lanes_per_device,
    lanes_per_chunk,
    whole_vector_lanes,
)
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


def shard_lanes(mesh, shared, lanes, lane_function):
    """``lane_function(shared, lanes)`` with the leading (lane) axis of every array of ``lanes`` (a pytree)
    sharded over ``mesh`` (``shard_map``: each device integrates its own lanes in its own loop, no
    communication) and ``shared`` (the model and whatever else every lane uses) replicated. Call it
    inside a compiled function; ``lane_function`` returns a pytree of per-lane arrays."""
    dynamic, static = eqx.partition(shared, eqx.is_array)

    def local(dynamic, lanes):
        return lane_function(eqx.combine(dynamic, static), lanes)

    spec = PartitionSpec(REALISATION_AXIS)
    return jax.shard_map(local, mesh=mesh, in_specs=(PartitionSpec(), spec), out_specs=spec, check_vma=False)(
        dynamic, lanes
    )


def _integrate_sharded(mesh, model, y0, horizon_s, integrator):
    """:func:`_integrate` with the lanes sharded over ``mesh`` (:func:`shard_lanes`)."""
    return shard_lanes(mesh, model, y0, lambda model, y0: _integrate(model, y0, horizon_s, integrator))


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

    ``min(budget / bytes_per_realisation · n_devices, max_chunk_size, n rounded up)``, rounded down to
    a multiple of the device count. The cache does not bound the chunk but its batches
    (:func:`job_batch_lanes`).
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


class _Placed(NamedTuple):
    """The inputs of a run placed once: the draw's on the mesh's first device, the model for the
    integration replicated over the mesh (static parts untouched)."""

    draw: tuple
    model: AttitudeModel
    mesh: Mesh


def place(model, tip_off, seed, mesh: Mesh) -> _Placed:
    """The inputs of a run placed once on ``mesh`` (:class:`_Placed`)."""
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


def initial_lanes(placed: _Placed, indices: np.ndarray, lanes: int):
    """``(y0, rates, α0, plane angle)`` of realisations ``indices`` padded to ``lanes`` (the last one
    repeated), drawn on the mesh's first device; ``y0`` sharded over the mesh's lanes."""
    padded = np.concatenate([indices, np.full(lanes - len(indices), indices[-1], dtype=indices.dtype)])
    model, tip_off, seed = placed.draw
    first = placed.mesh.devices.flat[0]
    y0, rates, alpha0, plane_angle = _draw_initial_states_jit(model, tip_off, seed, jax.device_put(padded, first))
    y0 = jax.device_put(y0, NamedSharding(placed.mesh, PartitionSpec(REALISATION_AXIS)))
    return y0, rates, alpha0, plane_angle


def _run_batch(placed: _Placed, indices: np.ndarray, lanes: int, horizon_s, integrator):
    """One batch: ``indices`` padded to ``lanes``, drawn on one device, integrated sharded (the module
    notes); numpy results, padding dropped."""
    count = len(indices)
    y0, rates, alpha0, plane_angle = initial_lanes(placed, indices, lanes)
    outputs = _integrate_sharded_jit(placed.mesh, placed.model, y0, float(horizon_s), integrator)
    outputs = dict(outputs, initial_rates_rad_s=rates, alpha0_rad=alpha0, plane_angle_rad=plane_angle)
    return {name: np.asarray(outputs[name])[:count].astype(dtype) for name, (_, dtype) in FIELDS.items()}


def _run_lanes(placed: _Placed, indices: np.ndarray, lanes: int, horizon_s, integrator):
    """One chunk: ``indices`` in batches of ``lanes`` (one compiled program for all), results concatenated."""
    if len(indices) <= lanes:
        return _run_batch(placed, indices, lanes, horizon_s, integrator)
    starts = range(0, len(indices), lanes)
    parts = [_run_batch(placed, indices[k : k + lanes], lanes, horizon_s, integrator) for k in starts]
    return {name: np.concatenate([part[name] for part in parts]) for name in FIELDS}


@dataclasses.dataclass(frozen=True, eq=False)
class ChunkJob:
    """What every chunk of a run computes with, besides its indices (picklable: an executor ships it
    to its workers once per run). ``chunk_size`` is the run's; each executor chooses its own batch
    from it and ``lanes_per_device`` (:func:`job_batch_lanes` of its devices), which changes no result."""

    model: AttitudeModel
    tip_off: TipOff
    seed: int
    chunk_size: int
    horizon_s: float
    integrator: Integrator
    #: Lanes per device of a batch: ``None``, the default of the backend of the process that computes
    #: (:func:`~aerostab.montecarlo.lanes.default_lanes_per_device`); 0, the whole chunk at once.
    lanes_per_device: int | None = None

    # What an executor calls (a job of another kind, e.g. :class:`aerostab.montecarlo.envelopes.EnvelopeJob`
    # or the magnetic kinds' DetumblingJob, has the same four): place, batch_lanes, run_chunk, output_fields.

    def place(self, mesh: Mesh) -> _Placed:
        """The run's inputs placed once on ``mesh`` (an executor keeps them for every chunk)."""
        return place(self.model, self.tip_off, self.seed, mesh)

    def batch_lanes(self, n_devices: int) -> int:
        """The batch of this run's chunks on ``n_devices`` devices of this process (:func:`job_batch_lanes`)."""
        return job_batch_lanes(self, n_devices)

    def output_fields(self) -> dict[str, tuple[tuple, type]] | None:
        """Name → (shape per realisation, dtype) of what a chunk returns: :data:`FIELDS` here; ``None`` for a
        job whose arrays have shapes known only after the run (multi-host rows need them in advance)."""
        return FIELDS

    def run_chunk(self, placed: _Placed, indices: np.ndarray, lanes: int) -> dict[str, np.ndarray]:
        """The arrays of :meth:`output_fields` of realisations ``indices``, in batches of ``lanes`` on ``placed``."""
        return _run_lanes(placed, indices, lanes, self.horizon_s, self.integrator)


def job_batch_lanes(job: ChunkJob, n_devices: int) -> int:
    """The batch of ``job``'s chunks on ``n_devices`` devices of this process
    (:func:`~aerostab.montecarlo.lanes.batch_lanes`)."""
    return _batch_lanes_here(job.chunk_size, n_devices, job.lanes_per_device)


def _batch_lanes_here(chunk_size: int, n_devices: int, lanes_per_device: int | None = None) -> int:
    """:func:`~aerostab.montecarlo.lanes.batch_lanes` with ``None`` resolved to this process's backend default."""
    if lanes_per_device is None:
        lanes_per_device = default_lanes_per_device(jax.default_backend())
    return batch_lanes(chunk_size, n_devices, lanes_per_device)


class Chunk(NamedTuple):
    """A chunk to compute: positions ``start … stop − 1`` of the schedule, realisations ``indices``."""

    start: int
    stop: int
    indices: np.ndarray


def run_job_chunk(placed: _Placed, job: ChunkJob, indices: np.ndarray, lanes: int) -> dict[str, np.ndarray]:
    """The results of one chunk of ``job`` (numpy arrays of its :meth:`~ChunkJob.output_fields`), on
    ``placed``'s mesh: what every executor calls (the cluster tests slow it down in the workers)."""
    return job.run_chunk(placed, indices, lanes)


class ChunkExecutor:
    """What runs a run's chunks: ``map_chunks(job, chunks)`` yields ``(chunk, arrays)`` for every
    :class:`Chunk` of ``chunks`` as it finishes (any order; ``arrays`` as :func:`run_job_chunk`
    returns them). Closing the iterator early (an error, Ctrl-C) stops the chunks not yet yielded."""

    def map_chunks(self, job: ChunkJob, chunks: Sequence[Chunk]) -> Iterator[tuple[Chunk, dict[str, np.ndarray]]]:
        raise NotImplementedError


class InProcess(ChunkExecutor):
    """The chunks one after the other in this process, sharded over ``mesh`` (the default executor)."""

    def __init__(self, mesh: Mesh):
        self.mesh = mesh

    def map_chunks(self, job, chunks):
        placed = job.place(self.mesh)
        lanes = job.batch_lanes(int(self.mesh.devices.size))
        for chunk in chunks:
            yield chunk, run_job_chunk(placed, job, chunk.indices, lanes)


def allocate_fields(n: int) -> dict[str, np.ndarray]:
    return {name: np.empty((n, *shape), dtype=dtype) for name, (shape, dtype) in FIELDS.items()}


def check_inputs(model, tip_off, horizon_s, integrator):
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
    check_inputs(model, tip_off, horizon_s, integrator)
    indices = np.asarray(indices, dtype=np.int64).reshape(-1)
    if indices.size == 0 or np.any(indices < 0) or np.any(indices >= 2**32):
        raise ValueError("indices must be a non-empty list of integers in [0, 2**32)")
    mesh = realisation_mesh(devices)
    n_devices = mesh.devices.size
    chunk = choose_chunk_size(max(len(indices), 2 * n_devices), n_devices) if chunk_size is None else int(chunk_size)
    lanes = _batch_lanes_here(chunk, n_devices)
    placed = place(model, tip_off, seed, mesh)
    out = allocate_fields(len(indices))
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


def schedule_window(n_realisations: int, chunk_size: int) -> int:
    """Positions per window of :func:`schedule`: :data:`SCHEDULE_WINDOW` rounded down to whole chunks
    (at least one chunk, at most the padded ensemble). Positions ``w·W … (w+1)·W − 1`` of the schedule
    hold realisations ``w·W … (w+1)·W − 1`` exactly, in another order."""
    n, chunk = int(n_realisations), int(chunk_size)
    return min(max(chunk, SCHEDULE_WINDOW // chunk * chunk), -(-n // chunk) * chunk)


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
    window = schedule_window(n, chunk)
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
