"""The Dask worker plugin of a local cluster: each worker process runs the JAX set-up as it starts.

Registered by :class:`aerostab.cluster.dask_executor.DaskCluster` for ``local:N``, so a worker,
and one that its nanny starts again after it died, configures JAX before any task arrives and
pays the imports of JAX and aerostab while it waits, not in its first chunk.
"""

from distributed.diagnostics.plugin import WorkerPlugin


class ConfigureJax(WorkerPlugin):
    """Calls :func:`aerostab.cluster.worker.configure` with ``worker_setup`` in each worker."""

    name = "aerostab-configure-jax"

    def __init__(self, worker_setup):
        self.worker_setup = worker_setup

    def setup(self, worker):
        from aerostab.cluster.worker import configure

        configure(self.worker_setup)
