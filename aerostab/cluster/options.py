"""The ``--cluster`` option: ``local:N``, the address of a running Dask scheduler, or ``jax`` (multi-host JAX);
no imports of Dask or JAX."""

import dataclasses
import re

#: The forms ``--cluster`` takes, as the error message states them.
ALLOWED_FORMS = (
    "local:N (start N worker processes on this machine, N >= 1), "
    "the address of a running Dask scheduler: tcp://HOST:PORT, tls://HOST:PORT or HOST:PORT, "
    "or jax (multi-host JAX: every process of the job runs the same command, e.g. under srun)"
)

_LOCAL = re.compile(r"^local:(\d+)$")
_ADDRESS = re.compile(r"^(?:(tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


class ClusterConnectionError(ConnectionError):
    """The scheduler of ``--cluster ADDRESS`` could not be reached, a local cluster not started, Dask is missing,
    or the processes of ``--cluster jax`` could not join their job."""


class ClusterOptionError(ValueError):
    """A ``--cluster`` value that is none of :data:`ALLOWED_FORMS`; ``str`` is the one-line message."""


@dataclasses.dataclass(frozen=True)
class ClusterOption:
    """A parsed ``--cluster``: ``n_workers`` for ``local:N``, ``multihost`` for ``jax``, else the scheduler
    ``address`` (with its scheme)."""

    text: str
    n_workers: int | None = None
    address: str | None = None
    multihost: bool = False

    @property
    def is_local(self) -> bool:
        return self.n_workers is not None


def parse_cluster_option(text: str) -> ClusterOption:
    """``local:N``, ``[tcp://|tls://]HOST:PORT`` or ``jax``; anything else raises :class:`ClusterOptionError`."""
    value = str(text).strip()
    if value == "jax":
        return ClusterOption(text=value, multihost=True)
    if match := _LOCAL.match(value):
        n_workers = int(match.group(1))
        if n_workers < 1:
            raise ClusterOptionError(f"--cluster: local:N needs at least 1 worker, got {text!r}")
        return ClusterOption(text=value, n_workers=n_workers)
    if (match := _ADDRESS.match(value)) and 1 <= int(match.group(3)) <= 65535:
        scheme = match.group(1) or "tcp"
        return ClusterOption(text=value, address=f"{scheme}://{match.group(2)}:{int(match.group(3))}")
    raise ClusterOptionError(f"--cluster: expected {ALLOWED_FORMS}; got {text!r}")
