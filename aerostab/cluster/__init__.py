"""Studies on a cluster: the Monte Carlo ensemble's chunks as tasks of Dask distributed (docs/cluster.md).

``aerostab run STUDY.yaml --cluster local:N`` starts N worker processes on this machine;
``--cluster ADDRESS`` uses the workers of a running Dask scheduler. Each chunk is a task
(:mod:`aerostab.cluster.worker`); the driver stores the chunks as they arrive, checkpoints
included, so the results are those of one process, bit for bit, and ``--resume`` continues an
interrupted driver. :func:`open_cluster` makes the executor that :func:`aerostab.run_study` and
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
    """A :class:`~aerostab.cluster.dask_executor.DaskCluster` for ``option`` (a :class:`ClusterOption` or the
    ``--cluster`` text), started or connected to on first use; use it as a context manager."""
    from aerostab.cluster.dask_executor import DaskCluster

    option = parse_cluster_option(option) if isinstance(option, str) else option
    return DaskCluster(option, worker_setup)


__all__ = [
    "ALLOWED_FORMS",
    "ClusterConnectionError",
    "ClusterOption",
    "ClusterOptionError",
    "open_cluster",
    "parse_cluster_option",
]
