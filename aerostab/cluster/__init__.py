"""Studies on a cluster: the Monte Carlo ensemble's chunks as tasks of Dask distributed, or shared by the
processes of a multi-host JAX job (docs/cluster.md).

``aerostab run STUDY.yaml --cluster local:N`` starts N worker processes on this machine;
``--cluster ADDRESS`` uses the workers of a running Dask scheduler. Each chunk is a task
(:mod:`aerostab.cluster.worker`); the driver stores the chunks as they arrive, checkpoints
included, so the results are those of one process, bit for bit, and ``--resume`` continues an
interrupted driver. ``--cluster jax`` (:mod:`aerostab.cluster.multihost`): every process of a job
(``srun``) runs the same command, process 0 drives and the others compute chunks in rounds.
:func:`open_cluster` makes the executor that :func:`aerostab.run_study` and
:func:`aerostab.montecarlo.run_ensemble` take as ``executor``. Importing this package imports
neither Dask nor JAX.
"""

from aerostab.cluster.options import (
    ALLOWED_FORMS,
    ClusterConnectionError,
    ClusterOption,
    ClusterOptionError,
    parse_cluster_option,
)


def open_cluster(option, worker_setup=None):
    """The executor of ``option`` (a :class:`ClusterOption` or the ``--cluster`` text); use it as a context manager.

    ``local:N`` or an address: a :class:`~aerostab.cluster.dask_executor.DaskCluster`, started or
    connected to on first use. ``jax``: this process's :class:`~aerostab.cluster.multihost.MultiHost`
    (``worker_setup`` is then its ``setup``, called with ``cpu_devices=``), which joins the job at its
    ``start()``.
    """
    option = parse_cluster_option(option) if isinstance(option, str) else option
    if option.multihost:
        from aerostab.cluster.multihost import MultiHost

        return MultiHost(option, worker_setup)
    from aerostab.cluster.dask_executor import DaskCluster

    return DaskCluster(option, worker_setup)


__all__ = [
    "ALLOWED_FORMS",
    "ClusterConnectionError",
    "ClusterOption",
    "ClusterOptionError",
    "open_cluster",
    "parse_cluster_option",
]
