"""Joining a multi-host JAX job (``--cluster jax``, :mod:`aerostab.cluster.multihost`): the environment that
names the coordinator and the processes, the CPU devices per process, the GPUs SLURM gives a task, and
what can be checked of the coordinator before :func:`jax.distributed.initialize` (which ends the process
instead of raising). Importing this module imports no JAX."""

import os
import socket
import time

from aerostab.cluster.options import ClusterConnectionError, ClusterOptionError

#: The coordinator's ``HOST:PORT`` (JAX's own variable, read by :func:`jax.distributed.initialize`).
COORDINATOR_ENV = "JAX_COORDINATOR_ADDRESS"
#: The number of processes of the job, and this process's index (0 … N − 1): both or neither.
NUM_PROCESSES_ENV = "AEROSTAB_NUM_PROCESSES"
PROCESS_ID_ENV = "AEROSTAB_PROCESS_ID"
#: How long a process waits for the others to join [s].
INIT_TIMEOUT_ENV = "AEROSTAB_JAX_INIT_TIMEOUT_S"
DEFAULT_INIT_TIMEOUT_S = 300


def distributed_parameters(environ=None) -> dict:
    """The keywords of :func:`jax.distributed.initialize` that aerostab's variables give.

    ``num_processes`` and ``process_id`` from :data:`NUM_PROCESSES_ENV` and :data:`PROCESS_ID_ENV` (both or
    neither; neither: JAX detects them), ``initialization_timeout`` [s] from :data:`INIT_TIMEOUT_ENV`; a
    bad value raises :class:`ClusterOptionError` naming the variable.
    """
    environ = os.environ if environ is None else environ

    def integer(name, low):
        text = environ.get(name, "").strip()
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < low:
            raise ClusterOptionError(f"--cluster jax: {name} must be an integer >= {low}, got {text!r}")
        return value

    given = [name for name in (NUM_PROCESSES_ENV, PROCESS_ID_ENV) if environ.get(name, "").strip()]
    if len(given) == 1:
        missing = PROCESS_ID_ENV if given == [NUM_PROCESSES_ENV] else NUM_PROCESSES_ENV
        raise ClusterOptionError(f"--cluster jax: {given[0]} is set but {missing} is not; set both or neither")
    parameters = {"initialization_timeout": DEFAULT_INIT_TIMEOUT_S}
    if environ.get(INIT_TIMEOUT_ENV, "").strip():
        parameters["initialization_timeout"] = integer(INIT_TIMEOUT_ENV, 1)
    if given:
        count, index = integer(NUM_PROCESSES_ENV, 1), integer(PROCESS_ID_ENV, 0)
        if index >= count:
            raise ClusterOptionError(
                f"--cluster jax: {PROCESS_ID_ENV} must be below {NUM_PROCESSES_ENV} ({count}), got {index}"
            )
        parameters.update(num_processes=count, process_id=index)
    return parameters


def slurm_gpu_ids(environ=None) -> list[int] | None:
    """The GPUs of this process under ``srun --gpus-per-task``: every GPU it sees (``CUDA_VISIBLE_DEVICES``
    lists the task's own), where JAX's SLURM detection would take the GPU of its local rank, which such
    a task may not see. ``None`` elsewhere, or where ``JAX_LOCAL_DEVICE_IDS`` chooses."""
    environ = os.environ if environ is None else environ
    visible = [entry for entry in environ.get("CUDA_VISIBLE_DEVICES", "").split(",") if entry.strip()]
    if not environ.get("SLURM_GPUS_PER_TASK") or not visible or environ.get("JAX_LOCAL_DEVICE_IDS"):
        return None
    return list(range(len(visible)))


def cpu_devices_per_process(placements) -> int:
    """The CPU devices of every process: the smallest ``cores // sharing`` over ``placements``, the
    ``(where, cores)`` of each process, where ``sharing`` counts the processes of the same ``where``
    (host and CPU affinity)."""
    placements = list(placements)
    sharing = {}
    for where, _ in placements:
        sharing[where] = sharing.get(where, 0) + 1
    return max(1, min(int(cores) // sharing[where] for where, cores in placements))


def check_coordinator(address: str | None, process_id: int | None, timeout_s: float) -> None:
    """What can be checked of ``HOST:PORT`` before ``jax.distributed.initialize``, whose failures end the
    process instead of raising: process 0 must be able to listen on PORT (nothing else listening there),
    another process must reach it within ``timeout_s``. Nothing is checked where JAX detects the address.

    Raises:
        ClusterConnectionError: naming ``--cluster jax``, the address and what failed.
    """
    if not address or process_id is None:
        return
    host, _, port = address.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise ClusterConnectionError(f"--cluster jax: {COORDINATOR_ENV} must be HOST:PORT, got {address!r}")
    if process_id == 0:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                probe.bind(("", int(port)))
            except OSError as error:
                raise ClusterConnectionError(
                    f"--cluster jax: process 0 cannot listen on port {port} of {COORDINATOR_ENV}={address} "
                    f"({error.strerror or error}); choose a free port"
                ) from error
        return
    deadline = time.monotonic() + float(timeout_s)
    while True:
        try:
            socket.create_connection((host, int(port)), timeout=1.0).close()
            return
        except OSError as error:
            if time.monotonic() >= deadline:
                raise ClusterConnectionError(
                    f"--cluster jax: process {process_id} found no coordinator at {COORDINATOR_ENV}={address} "
                    f"within {timeout_s} s ({error.strerror or error}); is process 0 running, on that host and port?"
                ) from error
            time.sleep(0.2)
