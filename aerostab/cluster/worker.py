"""What a worker process of ``--cluster`` runs: the JAX set-up, then chunks of the ensemble.

A task is :func:`run_chunk_task` with the run's job as bytes (pickled on the driver, unpickled
here only after the set-up: unpickling a JAX array starts JAX's backends, and the CPU settings of
:func:`aerostab.jax_setup.configure_jax` must come before that). Per process:

- **The set-up, once**, before the first JAX operation: the driver's ``worker_setup`` (the CLI's
  ``configure_jax`` with this worker's share of the cores), as the worker starts for a local
  cluster (:func:`configure`, from a Dask worker plugin), else at its first task. Then the worker's backend signature
  (:func:`backend_signature`: 64-bit floats, ``XLA_FLAGS`` but for the device count, the JAX and
  jaxlib versions, the backend) must equal the driver's, or the task fails naming what differs:
  another XLA configuration would change the last bits.
- **The program, once per shape**: the job is unpickled and placed on this worker's mesh once per
  run (kept by the hash of its bytes, :data:`_JOBS_KEPT` runs), so every chunk of a run calls the
  same compiled programs of :mod:`aerostab.montecarlo.ensemble` with the same static arguments —
  only the first chunk of a process traces and compiles (each task reports the count it saw,
  :func:`compile_events`; the tests check that the second reports none).

The results do not depend on the worker's device count or lane count (the module notes of
:mod:`aerostab.montecarlo.ensemble`), so a worker with its own number of cores gives the same bits.
"""

import collections
import os
import pickle
import threading
import time

#: Runs (jobs) a worker keeps placed at once: the cases of a sweep run one after the other.
_JOBS_KEPT = 4

#: JAX monitoring events that mean a program was traced, compiled or loaded from the persistent cache.
COMPILE_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/backend_compile_duration",
    "/jax/compilation_cache/cache_hits",
)

_lock = threading.RLock()
_state = {"configured": None, "compile_events": 0}
_jobs: collections.OrderedDict = collections.OrderedDict()
_running: dict[int, tuple[int, int]] = {}


def backend_signature() -> dict:
    """What fixes the bits of a compiled chunk in this process: x64, XLA_FLAGS (less the device
    count, which changes no result), JAX and jaxlib versions, the default backend."""
    import jax
    import jaxlib

    flags = sorted(
        flag for flag in os.environ.get("XLA_FLAGS", "").split() if "xla_force_host_platform_device_count" not in flag
    )
    return {
        "x64": bool(jax.config.jax_enable_x64),
        "XLA_FLAGS": " ".join(flags),
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "backend": jax.default_backend(),
    }


def cpu_description() -> str:
    """The CPU's model name and widest vector extension (``/proc/cpuinfo``; ``unknown`` elsewhere): XLA
    compiles for the CPU it runs on, so chunks of another CPU model may differ in the last bits."""
    name, flags = "unknown", set()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as handle:
            for line in handle:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and name == "unknown":
                    name = value.strip()
                elif key.strip() == "flags" and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    widest = next((isa for isa in ("avx512f", "avx2", "avx", "sse2") if isa in flags), "no vector flags")
    return f"{name} ({widest})"


def _count_compile_event(name, *args, **kwargs):
    if name in COMPILE_EVENTS:
        _state["compile_events"] += 1


def compile_events() -> int:
    """Programs traced, compiled or loaded by this process since its set-up (JAX monitoring events)."""
    return int(_state["compile_events"])


def configure(worker_setup) -> dict:
    """Run ``worker_setup`` once in this process (the first call wins) and start counting compile events;
    returns this process's :func:`backend_signature`. A local cluster calls it as each worker starts."""
    with _lock:
        if _state["configured"] is None:
            if worker_setup is not None:
                worker_setup()
            import jax.monitoring

            jax.monitoring.register_event_listener(_count_compile_event)
            jax.monitoring.register_event_duration_secs_listener(_count_compile_event)
            _state["configured"] = backend_signature()
        return _state["configured"]


def check_backend(worker_setup, signature: dict) -> None:
    """Configure this process (``worker_setup``, once) and refuse to compute when its JAX configuration differs
    from the driver's ``signature`` (:func:`backend_signature`): its chunks would not give the same bits."""
    mine = configure(worker_setup)
    differences = [
        f"{key}: driver {value!r}, worker {theirs!r}"
        for key, value in signature.items()
        if value != (theirs := mine.get(key))
    ]
    if differences:
        raise RuntimeError(
            "this worker's JAX configuration differs from the driver's, so its chunks would not give the same bits "
            f"({'; '.join(differences)}); start the workers with the same aerostab, JAX and XLA_FLAGS, "
            "in fresh processes"
        )


def _placed_job(token: str, payload: bytes):
    from aerostab.montecarlo.ensemble import realisation_mesh

    if token not in _jobs:
        job = pickle.loads(payload)
        mesh = realisation_mesh()
        devices = int(mesh.devices.size)
        _jobs[token] = (job, job.place(mesh), job.batch_lanes(devices), devices)  # this worker's cache
        while len(_jobs) > _JOBS_KEPT:
            _jobs.popitem(last=False)
    _jobs.move_to_end(token)
    return _jobs[token]


def run_chunk_task(worker_setup, signature: dict, token: str, payload: bytes, chunk):
    """One chunk of the job pickled in ``payload`` (hash ``token``): ``(chunk, arrays, stats)``.

    ``stats``: the worker's ``pid``, ``devices`` and ``cpu`` (:func:`cpu_description`), the task's
    ``compute_s`` and ``compile_events`` (programs traced, compiled or loaded during the task; 0 for
    every chunk after a run's first).
    """
    with _lock:
        check_backend(worker_setup, signature)
        job, placed, lanes, devices = _placed_job(token, payload)
    from aerostab.montecarlo.ensemble import run_job_chunk

    before, started = compile_events(), time.perf_counter()
    _running[threading.get_ident()] = (int(chunk.start), int(chunk.stop))
    try:
        arrays = run_job_chunk(placed, job, chunk.indices, lanes)
    finally:
        _running.pop(threading.get_ident(), None)
    stats = {
        "pid": os.getpid(),
        "devices": devices,
        "compute_s": time.perf_counter() - started,
        "compile_events": compile_events() - before,
        "cpu": _cpu(),
    }
    return chunk, arrays, stats


def _cpu() -> str:
    if "cpu" not in _state:
        _state["cpu"] = cpu_description()
    return _state["cpu"]


def running_chunks() -> list[tuple[int, int]]:
    """``(start, stop)`` of the chunks this process is computing now (for the tests and the benchmark)."""
    return sorted(_running.values())


def process_memory() -> dict:
    """This worker's ``pid`` and resident memory [bytes] (``/proc/self/statm``; 0 where there is none)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as handle:
            rss = int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        rss = 0
    return {"pid": os.getpid(), "rss_bytes": rss}
