"""The ensemble's chunks as tasks of a Dask cluster: :class:`DaskCluster`, a ``ChunkExecutor``.

``map_chunks`` pickles the run's job once, submits one task per chunk
(:func:`aerostab.cluster.worker.run_chunk_task`) and yields each chunk as its task finishes. At most
:attr:`DaskCluster.in_flight_per_worker` tasks per worker thread are submitted ahead, so the
results wait on the driver, not on the workers, and the driver holds a few chunks only (it
stores each chunk as it comes, :mod:`aerostab.montecarlo.driver`). Up to
:attr:`DaskCluster.concurrent_runs` ensembles (the cases of a sweep) may call ``map_chunks`` at once
from threads of the driver; their tasks interleave on the workers. A worker that dies mid-task
(killed, out of memory) is replaced by its nanny and the scheduler runs the task again elsewhere, up to Dask's
``distributed.scheduler.allowed-failures`` times (3): the chunk is a pure function of its
indices, so the retry gives the same bits. An error raised inside a task (a bug, a worker of
another configuration) is not retried: it stops the run. A worker on another CPU model than the
driver's gives a :class:`RuntimeWarning` (XLA compiles for the CPU it runs on: the last bits may differ).

The cluster is started (``local:N``: a :class:`distributed.LocalCluster` of N worker processes
with one thread each, each worker taking ``cores // N`` CPU devices and configuring JAX as it
starts, :mod:`aerostab.cluster.dask_plugin`) or connected to (an address) on first use, so a
study kind that runs nothing on it costs nothing; :meth:`close` (or the ``with`` block) shuts a
local cluster down and only disconnects from an external one.
"""

import hashlib
import itertools
import logging
import pickle
import warnings

from aerostab.cluster.options import ClusterConnectionError, ClusterOption


def default_worker_setup(option: ClusterOption):
    """The CLI's JAX set-up (:func:`aerostab.jax_setup.configure_jax`: a worker configures exactly as ``aerostab
    run`` does) with ``cores // N`` CPU devices per worker of ``local:N``, one per core elsewhere."""
    import functools

    from aerostab.compilation import usable_cores
    from aerostab.jax_setup import configure_jax  # the CLI's own function, so that the workers match it

    devices = max(1, usable_cores() // option.n_workers) if option.is_local else None
    return functools.partial(configure_jax, cpu_devices=devices)


def _chunk_key(token: str, chunk) -> str:
    return f"aerostab-chunk-{token[:16]}-{int(chunk.start)}-{int(chunk.stop)}"


class DaskCluster:  # a ChunkExecutor (duck-typed: importing this module imports neither Dask nor JAX)
    """Runs chunks on the Dask cluster of ``option`` (``local:N`` or a scheduler address).

    Args:
        option: the parsed ``--cluster`` (:func:`aerostab.cluster.parse_cluster_option`).
        worker_setup: called once in each worker process before its first JAX operation (picklable);
            ``None``: the CLI's own :func:`aerostab.jax_setup.configure_jax`, with ``cores // N`` CPU devices
            for ``local:N`` and one per core of the worker's machine for an address.
        in_flight_per_worker: tasks submitted ahead per worker thread.

    Attributes:
        tasks: ``(start, stop, stats)`` of every chunk this object received, in arrival order
            (:func:`~aerostab.cluster.worker.run_chunk_task`'s stats: pid, devices, compute time,
            compile events).
    """

    #: How long to try to reach the scheduler of an address [s].
    connect_timeout_s = 20

    #: Ensembles (cases of a sweep) that may run on this cluster at once, each from its own driver
    #: thread (``alpha_max_cdf``): a case's last chunks then share the workers with the next case's first.
    concurrent_runs = 4

    def __init__(self, option: ClusterOption, worker_setup=None, *, in_flight_per_worker: int = 2):
        self.option = option
        self.worker_setup = worker_setup
        self.in_flight_per_worker = int(in_flight_per_worker)
        self.tasks: list[tuple[int, int, dict]] = []
        self._cluster = None
        self._client = None

    # ---------------------------------------------------------------- life cycle

    @property
    def started(self) -> bool:
        return self._client is not None

    @property
    def client(self):
        """The :class:`distributed.Client` (the cluster is started or connected to here, once)."""
        if self._client is None:
            self._start()
        return self._client

    @property
    def address(self) -> str:
        """The scheduler's address (starts a local cluster)."""
        return self.client.scheduler.address

    def _start(self) -> None:
        if self.worker_setup is None:
            self.worker_setup = default_worker_setup(self.option)
        try:
            from distributed import Client, LocalCluster
        except ImportError as error:
            raise ClusterConnectionError(
                f"--cluster {self.option.text}: needs Dask distributed (pip install 'aerostab[cluster]')"
            ) from error
        try:
            if self.option.is_local:
                self._cluster = LocalCluster(
                    n_workers=self.option.n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",  # any free port: a fixed one may be taken
                    silence_logs=logging.ERROR,
                )
                self._client = Client(self._cluster)
                from aerostab.cluster.dask_plugin import ConfigureJax

                self._client.register_plugin(ConfigureJax(self.worker_setup))
            else:
                self._client = Client(self.option.address, timeout=f"{self.connect_timeout_s}s")
        except (OSError, TimeoutError) as error:
            self.close()
            what = "could not start a local cluster" if self.option.is_local else "could not reach a Dask scheduler"
            raise ClusterConnectionError(
                f"--cluster {self.option.text}: {what} ({type(error).__name__}: {error})"
            ) from error

    def close(self) -> None:
        """Disconnect, and shut a local cluster's workers and scheduler down."""
        client, cluster, self._client, self._cluster = self._client, self._cluster, None, None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def worker_pids(self) -> dict[str, int]:
        """Process id of each worker by address."""
        import os

        return self.client.run(os.getpid)

    # ---------------------------------------------------------------- chunks

    def map_chunks(self, job, chunks):
        from distributed import as_completed

        from aerostab.cluster.worker import backend_signature, cpu_description, run_chunk_task

        chunks = list(chunks)
        if not chunks:
            return
        client = self.client
        payload = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
        token = hashlib.sha256(payload).hexdigest()
        signature = backend_signature()
        ahead = max(2, self.in_flight_per_worker * max(1, sum(client.nthreads().values())))

        def submit(chunk):
            return client.submit(
                run_chunk_task, self.worker_setup, signature, token, payload, chunk, key=_chunk_key(token, chunk)
            )

        here, warned = cpu_description(), False
        waiting = iter(chunks)
        pending = as_completed([submit(chunk) for chunk in itertools.islice(waiting, ahead)])
        try:
            for future in pending:
                chunk, arrays, stats = future.result()
                future.release()
                self.tasks.append((int(chunk.start), int(chunk.stop), stats))
                if stats["cpu"] != here and not warned:
                    warned = True
                    warnings.warn(
                        f"--cluster: chunks computed on a {stats['cpu']}, this machine is a {here}: XLA compiles "
                        "for the CPU it runs on, so the last bits may differ from a run in one process here",
                        RuntimeWarning,
                        stacklevel=2,
                    )
                if (following := next(waiting, None)) is not None:
                    pending.add(submit(following))
                yield chunk, arrays
        finally:
            left = list(pending.futures)
            if left:
                client.cancel(left)
