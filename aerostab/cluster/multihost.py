"""Multi-host JAX (``--cluster jax``): every process of a job runs the same command; process 0
drives the study, every process integrates its share of the Monte Carlo chunks (docs/cluster.md).

Joining (:meth:`MultiHost.start`, before the first JAX operation): gloo CPU collectives, then
:func:`jax.distributed.initialize` with the coordinator ``JAX_COORDINATOR_ADDRESS`` and
``AEROSTAB_NUM_PROCESSES`` / ``AEROSTAB_PROCESS_ID``, or what JAX detects (srun, mpirun), waiting up
to ``AEROSTAB_JAX_INIT_TIMEOUT_S`` (300 s) for all. Then the CLI's JAX set-up
(:func:`aerostab.jax_setup.configure_jax`). CPU devices: ``cores // processes with this host and CPU
affinity``, the smallest over the job (JAX's collectives need the same local device count
everywhere); on a GPU, the GPU(s) JAX gives the process.

Roles. Process 0 runs :func:`aerostab.run_study` with this executor and alone reads the study and
writes results and checkpoints. The others :meth:`~MultiHost.serve` and write nothing.

A run (:meth:`MultiHost.map_chunks`): process 0 broadcasts the pickled job and chunk list
(``broadcast_one_to_all``: length, then bytes as padded uint8). In round ``r`` process ``k``
computes chunk ``r·P + k`` on its local mesh (placed once per run: one compilation per shape and
process); one ``process_allgather`` of fixed-size byte rows (each chunk's arrays padded to the chunk
size, :mod:`aerostab.cluster.multihost_rows`) brings the round to process 0, which yields it: its
memory holds one round beyond the ensemble's arrays. An error in any process travels in its row and
ends the run everywhere (process 0 raises it); an error or Ctrl-C on process 0 between rounds sends
an "abort" row. SIGINT/SIGTERM on process 0 wait for the end of a collective; workers ignore them
(srun signals every task). :meth:`MultiHost.close` broadcasts "stop" and shuts the runtime down; the
workers exit 0.

Waits. Between runs a worker polls the coordinator's key-value store (:data:`IDLE_POLL_S` at a
time), not a collective, so process 0 may run a kind without chunks for hours; inside a run a
collective waits at most one chunk's compute time. A process that dies ends the others (JAX's
coordination service aborts them).

Limits: the chunked runs (the ensembles of alpha_max_cdf and design verification, the envelopes of
resonance_map; each job's ``output_fields`` give its rows) only: a job without fixed output shapes
(the magnetic kinds' records) runs on process 0 alone; a round is as slow as
its slowest chunk; tested with 2 CPU processes on one host (loopback), never on a SLURM or GPU
cluster. The job's environment and the checks before joining are :mod:`aerostab.cluster.multihost_join`. Uses
``jax._src.distributed.global_state`` (as ``jax.experimental.multihost_utils`` does) for the
process index and the key-value store. Importing this module imports no JAX.
"""

import hashlib
import os
import pickle
import signal
import socket
import sys
import threading
import time

from aerostab.cluster.multihost_join import (  # noqa: F401 - re-exported: the job's environment
    COORDINATOR_ENV,
    DEFAULT_INIT_TIMEOUT_S,
    INIT_TIMEOUT_ENV,
    NUM_PROCESSES_ENV,
    PROCESS_ID_ENV,
    check_coordinator,
    cpu_devices_per_process,
    distributed_parameters,
    slurm_gpu_ids,
)
from aerostab.cluster.multihost_rows import ABORT, DONE, FAILED, HEADER_WORDS, IDLE, layout_of, pack, unpack
from aerostab.cluster.options import ClusterConnectionError

#: A worker's wait for process 0's next message, one key-value look-up at a time [s].
IDLE_POLL_S = 60
#: After this long joining the job, a process says on stderr what it waits for [s].
JOIN_NOTICE_S = 10

_PREFIX = "aerostab/multihost"
_RUN, _STOP = 1, 2  # messages of process 0
_MIN_MESSAGE_BYTES = 4096  # a message's bytes are padded to a power of two: a few compiled shapes only


def _first_line(error) -> str:
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0] if text else ''}"


class _HeldSignals:
    """SIGINT and SIGTERM held back while process 0 is inside a collective and delivered after it
    (:meth:`deliver`), so that an interrupt never leaves a collective half done: the workers then
    wait where process 0 knows. Only in the main thread (where Python runs signal handlers)."""

    def __init__(self):
        self.caught = None
        self.previous = {}

    def _catch(self, signum, frame):
        self.caught = self.caught or signum

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.previous = {sig: signal.signal(sig, self._catch) for sig in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        return False

    def deliver(self) -> None:
        """Run the handler of the signal caught meanwhile, if any (SIGINT's raises KeyboardInterrupt)."""
        signum, self.caught = self.caught, None
        if signum is None:
            return
        handler = self.previous.get(signum, signal.SIG_DFL)
        if callable(handler):
            handler(signum, None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(signum)


class _Run:
    """One run as every process sees it: its job, chunks and this process's share of each round."""

    def __init__(self, host, job, layout, chunks, error=None):
        self.host, self.job, self.chunks, self.error = host, job, list(chunks), error
        self.layout = layout  # layout_of(job), known without unpickling the job
        self.rounds = -(-len(self.chunks) // host.process_count)
        self._placed = None

    def row(self, r: int):
        """This process's row of round ``r``: its chunk computed, nothing (no chunk left), or its error."""
        from aerostab.cluster.worker import compile_events

        layout = self.layout
        if self.error is not None:
            return pack(FAILED, layout, text=self._describe(self.error))
        position = r * self.host.process_count + self.host.process_index
        if position >= len(self.chunks):
            return pack(IDLE, layout)
        chunk = self.chunks[position]
        try:
            from aerostab.montecarlo.ensemble import realisation_mesh, run_job_chunk

            before, started = compile_events(), time.perf_counter()
            if self._placed is None:
                mesh = realisation_mesh()
                self._placed = (self.job.place(mesh), self.job.batch_lanes(int(mesh.devices.size)))  # kept per run
            placed, lanes = self._placed
            arrays = run_job_chunk(placed, self.job, chunk.indices, lanes)
        except Exception as error:  # noqa: BLE001 - it travels to process 0, which raises it
            self.error = error
            return pack(FAILED, layout, text=self._describe(error))
        self.host.chunks_computed += 1
        return pack(
            DONE,
            layout,
            arrays,
            count=len(chunk.indices),
            compute_s=time.perf_counter() - started,
            compile_events=compile_events() - before,
        )

    def _describe(self, error) -> str:
        return f"process {self.host.process_index}: {type(error).__name__}: {error}"


class MultiHost:  # a ChunkExecutor (duck-typed: importing this module imports no JAX)
    """This process's part of a multi-host JAX job (``--cluster jax``).

    :meth:`start` joins the job. Then process 0 (:attr:`is_driver`) passes this object as ``executor``
    to :func:`aerostab.run_study` and every other process calls :meth:`serve`::

        with open_cluster("jax") as cluster:
            if cluster.start().is_driver:
                aerostab.run_study("study.yaml", executor=cluster)
            else:
                cluster.serve()

    Args:
        option: the parsed ``--cluster jax`` (kept for the CLI).
        setup: called with ``cpu_devices=`` once, after ``jax.distributed.initialize`` and before the
            first JAX operation; default :func:`aerostab.jax_setup.configure_jax`.

    Attributes:
        tasks: on process 0, ``(start, stop, stats)`` of every chunk received, in arrival order:
            the ``process`` that computed it, its ``compute_s`` and ``compile_events`` (programs traced,
            compiled or loaded while it ran: 0 for every chunk of a process after its first).
        chunks_computed: chunks this process computed.
    """

    #: Runs (cases of a sweep) that may call :meth:`map_chunks` at once: one, since every process must
    #: enter the same collectives in the same order (alpha_max_cdf then runs its cases one by one).
    concurrent_runs = 1

    def __init__(self, option=None, setup=None):
        self.option = option
        self.setup = setup
        self.tasks: list[tuple[int, int, dict]] = []
        self.chunks_computed = 0
        self.runs = 0
        self.process_index: int | None = None
        self.process_count: int | None = None
        self.n_devices: int | None = None
        self.join_s: float | None = None
        self._messages = 0
        self._ready = False  # joined and set up: the workers serve
        self._stopped = False

    # ---------------------------------------------------------------- life cycle

    @property
    def joined(self) -> bool:
        return self.process_index is not None

    @property
    def started(self) -> bool:
        """Whether a run's chunks went through this executor (the CLI's "ran in this process" note)."""
        return self.runs > 0

    @property
    def is_driver(self) -> bool:
        """Whether this is process 0 (after :meth:`start`)."""
        if not self.joined:
            raise RuntimeError("--cluster jax: call start() first (it joins the job)")
        return self.process_index == 0

    def start(self) -> "MultiHost":
        """Join the job (once): ``jax.distributed.initialize``, this process's CPU devices, the JAX set-up.

        Raises:
            ClusterOptionError: a bad aerostab variable (:func:`distributed_parameters`).
            ClusterConnectionError: the environment names no coordinator or process count, the
                processes did not all join in time, JAX had already started, or the processes ended
                up with different device counts.
        """
        if self.joined:
            return self
        started = time.perf_counter()
        parameters = distributed_parameters()
        timeout = parameters["initialization_timeout"]
        check_coordinator(os.environ.get(COORDINATOR_ENV), parameters.get("process_id"), timeout)
        import jax

        from aerostab.cluster import worker
        from aerostab.compilation import usable_cores

        jax.config.update("jax_cpu_collectives_implementation", "gloo")
        if (gpus := slurm_gpu_ids()) is not None:
            parameters["local_device_ids"] = gpus
        where = os.environ.get(COORDINATOR_ENV) or "(detected)"
        notice = threading.Timer(
            JOIN_NOTICE_S,
            lambda: print(
                f"aerostab: --cluster jax: waiting for every process of the job to join (coordinator {where}, "
                f"up to {timeout} s; JAX ends the processes if one is missing then)",
                file=sys.stderr,
                flush=True,
            ),
        )
        notice.daemon = True
        notice.start()
        try:
            jax.distributed.initialize(**parameters)
        except ValueError as error:  # JAX: "coordinator_address should be defined" and the like
            raise ClusterConnectionError(
                f"--cluster jax: the environment does not say how to join the job ({error}); set "
                f"{COORDINATOR_ENV}=HOST:PORT, {NUM_PROCESSES_ENV} and {PROCESS_ID_ENV} in every process, or start "
                "them with srun (SLURM) or mpirun (Open MPI)"
            ) from error
        except RuntimeError as error:  # JAX already started, initialised twice (a timeout ends the process)
            raise ClusterConnectionError(f"--cluster jax: could not join the job ({_first_line(error)})") from error
        finally:
            notice.cancel()
        state = self._state()
        self.process_index, self.process_count = int(state.process_id), int(state.num_processes)
        placements = self._exchange("placement", f"{usable_cores()}|{socket.gethostname()}|{_affinity()}", timeout)
        cores_and_where = (text.partition("|") for text in placements)
        cpu_devices = cpu_devices_per_process((where, int(cores)) for cores, _, where in cores_and_where)
        setup = self.setup
        if setup is None:
            from aerostab.jax_setup import configure_jax as setup
        worker.configure(lambda: setup(cpu_devices=cpu_devices))
        self.n_devices = jax.local_device_count()
        devices = self._exchange("devices", f"{jax.default_backend()}:{self.n_devices}", timeout)
        if len(set(devices)) > 1:
            raise ClusterConnectionError(
                "--cluster jax: the processes have different devices (backend:count by process: "
                f"{', '.join(devices)}); JAX's collectives need the same number in every process"
            )
        self.join_s = time.perf_counter() - started
        self._ready = True
        return self

    @staticmethod
    def _state():
        from jax._src import distributed

        return distributed.global_state

    def _exchange(self, what: str, mine: str, timeout_s: int) -> list[str]:
        """Every process's ``mine`` by process index, through the coordinator's key-value store."""
        client = self._state().client
        client.key_value_set(f"{_PREFIX}/{what}/{self.process_index:06d}", mine)
        client.wait_at_barrier(f"{_PREFIX}/{what}", int(timeout_s) * 1000)
        return [value for _, value in sorted(client.key_value_dir_get(f"{_PREFIX}/{what}/"))]

    def close(self) -> None:
        """Process 0: broadcast "stop" to the workers. Every process: shut the distributed runtime down."""
        if not self.joined or self._stopped:
            return
        self._stopped = True
        import jax

        try:
            if self.process_index == 0 and self._ready:
                self._send(_STOP)
        finally:
            jax.distributed.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def describe(self) -> str:
        """One line on what this process did (the CLI prints it on stderr at the end)."""
        where = f"process {self.process_index} of {self.process_count} ({_count(self.n_devices, 'device')})"
        where += f", joined in {self.join_s:.1f} s"
        if self.process_index != 0:
            return f"aerostab: --cluster jax: {where}: computed {_count(self.chunks_computed, 'chunk')}"
        by_process = {}
        for _, _, stats in self.tasks:
            by_process[stats["process"]] = by_process.get(stats["process"], 0) + 1
        shares = ", ".join(f"process {k}: {count}" for k, count in sorted(by_process.items()))
        later = sum(stats["compile_events"] for _, _, stats in self.tasks if not stats["first"])
        done = f"{_count(len(self.tasks), 'chunk')} in {_count(self.runs, 'run')} ({shares})"
        return f"aerostab: --cluster jax: {where}: {done}; compile events after each process's first chunk: {later}"

    # ---------------------------------------------------------------- messages (process 0 → all)

    def _send(self, command: int, payload: bytes = b"") -> None:
        import numpy as np
        from jax.experimental.multihost_utils import broadcast_one_to_all

        held = _HeldSignals()
        with held:
            self._state().client.key_value_set(f"{_PREFIX}/message/{self._messages:09d}", str(command))
            self._messages += 1
            broadcast_one_to_all(np.array([command, len(payload)], dtype=np.int64))
            if payload:
                padded = np.zeros(_padded(len(payload)), dtype=np.uint8)
                padded[: len(payload)] = np.frombuffer(payload, dtype=np.uint8)
                broadcast_one_to_all(padded)
        held.deliver()

    def _receive(self) -> tuple[int, bytes]:
        import jax
        import numpy as np
        from jax.experimental.multihost_utils import broadcast_one_to_all

        key = f"{_PREFIX}/message/{self._messages:09d}"
        self._messages += 1
        while True:  # not inside a collective: process 0 may take hours before its next message
            try:
                self._state().client.blocking_key_value_get(key, IDLE_POLL_S * 1000)
                break
            except jax.errors.JaxRuntimeError as error:
                if "DEADLINE_EXCEEDED" not in str(error):
                    raise
        command, length = (int(word) for word in broadcast_one_to_all(np.zeros(2, dtype=np.int64)))
        if not length:
            return command, b""
        return command, bytes(broadcast_one_to_all(np.zeros(_padded(length), dtype=np.uint8))[:length])

    # ---------------------------------------------------------------- runs

    def map_chunks(self, job, chunks):
        """Process 0: the chunks computed in rounds over every process (the module notes), yielded by round."""
        from jax.experimental.multihost_utils import process_allgather

        from aerostab.cluster.worker import backend_signature

        if not self.start().is_driver:
            raise RuntimeError("--cluster jax: only process 0 runs the study; the others serve()")
        chunks = list(chunks)
        if not chunks:
            return
        if job.output_fields() is None:  # arrays of shapes known only after the run: no fixed rows, here alone
            from aerostab.montecarlo.ensemble import InProcess, realisation_mesh

            yield from InProcess(realisation_mesh()).map_chunks(job, chunks)
            return
        self.runs += 1
        listed = [(int(chunk.start), int(chunk.stop), chunk.indices) for chunk in chunks]
        # the job pickled apart: a worker that cannot unpickle it still knows the rows' size and count
        packed = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
        layout = layout_of(job)
        message = (backend_signature(), layout, packed, listed)
        self._send(_RUN, pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))
        run = _Run(self, job, layout, chunks)
        waiting = 0  # the round whose gather the workers join next (None: they left the run)
        seen, held = set(), _HeldSignals()
        try:
            for r in range(run.rounds):
                row = run.row(r)
                waiting = None  # inside the collective (an error there leaves the workers' state unknown)
                with held:  # Ctrl-C waits for the collective's end
                    rows = process_allgather(row)
                waiting = r + 1 if r + 1 < run.rounds else None
                held.deliver()
                decoded = [unpack(rows[k], layout) for k in range(self.process_count)]
                failures = [text for header, _, text in decoded if header["status"] == FAILED]
                if failures:
                    waiting = None
                    if run.error is not None:
                        raise run.error
                    raise RuntimeError(f"--cluster jax: {failures[0]}")
                for k, (header, arrays, _) in enumerate(decoded):
                    if header["status"] != DONE:
                        continue
                    chunk = chunks[r * self.process_count + k]
                    stats = {"process": k, "first": k not in seen, "compute_s": header["compute_s"]}
                    stats["compile_events"] = header["compile_events"]
                    self.tasks.append((int(chunk.start), int(chunk.stop), stats))
                    seen.add(k)
                    yield chunk, arrays
        finally:
            if waiting is not None:  # stopped between rounds (an error, Ctrl-C): the workers end the run too
                with held:
                    process_allgather(pack(ABORT, layout))
                held.deliver()

    def serve(self) -> int:
        """A worker (process index > 0): compute its chunks of every run until process 0 says "stop";
        returns the exit status (0). Writes nothing; SIGINT and SIGTERM are ignored meanwhile."""
        from aerostab.cluster.worker import check_backend

        if self.start().is_driver:
            raise RuntimeError("--cluster jax: process 0 drives the study; serve() is for the other processes")
        previous = {}
        if threading.current_thread() is threading.main_thread():  # where Python handles signals
            previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            while True:
                command, payload = self._receive()
                if command == _STOP:
                    break
                signature, layout, packed, listed = pickle.loads(payload)
                job = error = None
                try:
                    check_backend(None, signature)  # configured at start(): compares only
                    job = pickle.loads(packed)
                except Exception as failure:  # noqa: BLE001 - it travels to process 0 in this run's rows
                    error = failure
                self.runs += 1
                self._work(_Run(self, job, layout, _chunks(listed), error))
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        print(self.describe(), file=sys.stderr)
        return 0

    def _work(self, run: _Run) -> None:
        import numpy as np
        from jax.experimental.multihost_utils import process_allgather

        for r in range(run.rounds):
            rows = process_allgather(run.row(r))
            statuses = rows[:, : 8 * HEADER_WORDS].copy().view(np.int64)[:, 0]
            if np.isin(statuses, (FAILED, ABORT)).any():
                return


def _chunks(listed):
    from aerostab.montecarlo.ensemble import Chunk

    return [Chunk(start, stop, indices) for start, stop, indices in listed]


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _padded(length: int) -> int:
    return max(_MIN_MESSAGE_BYTES, 1 << (int(length) - 1).bit_length())


def _affinity() -> str:
    """A digest of this process's CPU affinity (processes with the same one share those cores)."""
    try:
        cores = sorted(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return "all"
    return hashlib.sha256(",".join(map(str, cores)).encode()).hexdigest()[:16]
