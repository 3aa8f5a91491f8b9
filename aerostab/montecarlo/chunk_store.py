"""An ensemble kept on disk: the chunk files of its checkpoint folder, read a field or a window at a time.

At 10⁷ realisations the ensemble's nine per-realisation fields take 1.45 GB (145 bytes each), too
much to hold on the driver. :func:`aerostab.montecarlo.driver.run_ensemble_stored` therefore keeps
nothing but the chunk files it writes as the chunks arrive (``chunk_<start>_<stop>.npz``: positions
``start … stop − 1`` of the schedule, the realisation indices they hold, every field), which are also
the checkpoint that ``--resume`` continues from, and returns an :class:`EnsembleStore` over them.

Why these files and not zarr: ``benchmarks/results/chunk_store.md`` measured both on the same
chunks of 512 realisations. One ``.npz`` per chunk, written to a temporary name and renamed, took
1.9 ms a chunk (half of it the ``fsync``) and 391 files for 2·10⁵ realisations; zarr 3.1 (an array
per field, a zarr chunk per ensemble chunk, a done flag written last, since zarr does not rename into
place) took 11–14 ms a chunk and 11× the files, and reading everything back was 5× slower.

Reading. Realisation ``i`` sits in the chunk whose file lists it; the schedule sorts only inside
windows of ``window`` positions (:func:`aerostab.montecarlo.ensemble.schedule_window`), and
positions ``w·W … (w+1)·W − 1`` hold realisations ``w·W … (w+1)·W − 1``, so :meth:`EnsembleStore.windows`
yields a field in realisation order one window at a time (2²⁰ rows: 8 MiB of a float64 field),
reading only that field of each file. The memory of a reader is a window, or one field
(:meth:`EnsembleStore.field`: 8 bytes per realisation for α_max), never the whole ensemble.
Importing this module imports no JAX.
"""

import dataclasses
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from aerostab.montecarlo.checkpoints import chunk_path

#: Per-realisation fields of an ensemble: name → (trailing shape, dtype) (row ``i`` = realisation ``i``).
FIELDS = {
    "alpha_max_rad": ((), np.float64),
    "alpha_max_time_s": ((), np.float64),
    "final_state": ((9,), np.float64),
    "initial_rates_rad_s": ((3,), np.float64),
    "alpha0_rad": ((), np.float64),
    "plane_angle_rad": ((), np.float64),
    "failed": ((), np.bool_),
    "crossings": ((), np.int64),
    "unlocated_crossings": ((), np.int64),
}


@dataclasses.dataclass(frozen=True, eq=False)
class EnsembleStore:
    """The results of an ensemble run as its chunk files in ``directory`` (the module notes).

    Attributes:
        directory: the checkpoint folder holding ``chunk_<start>_<stop>.npz`` for every ``bounds``.
        n_realisations, chunk_size: the ensemble; ``window``: positions per schedule window.
        bounds: ``(start, stop)`` of every chunk, in the schedule's order.
        n_failed: realisations whose state became non-finite (NaN α_max).
        seed, rates_frame, horizon_s, n_devices, computed_chunks, loaded_chunks, wall_time_s: as
            :class:`aerostab.montecarlo.driver.EnsembleResult`.
    """

    directory: Path
    n_realisations: int
    chunk_size: int
    window: int
    bounds: tuple[tuple[int, int], ...]
    n_failed: int
    seed: int
    rates_frame: str
    horizon_s: float
    n_devices: int
    computed_chunks: tuple[tuple[int, int], ...] = ()
    loaded_chunks: tuple[tuple[int, int], ...] = ()
    wall_time_s: float = 0.0

    def _read(self, start: int, stop: int, name: str) -> tuple[np.ndarray, np.ndarray]:
        with np.load(chunk_path(self.directory, start, stop), allow_pickle=False) as data:
            return data["indices"], data[name]

    def windows(self, name: str) -> Iterator[tuple[int, np.ndarray]]:
        """``(first, rows)`` for each window of realisations ``first … first + len(rows) − 1`` of field ``name``,
        in realisation order (the last window may be shorter)."""
        shape, dtype = FIELDS[name]
        n, window = self.n_realisations, self.window
        per_window = window // self.chunk_size  # a window is whole chunks (schedule_window)
        for w, first in enumerate(range(0, n, window)):
            rows = np.empty((min(first + window, n) - first, *shape), dtype=dtype)
            for start, stop in self.bounds[w * per_window : (w + 1) * per_window]:
                indices, values = self._read(start, stop, name)
                rows[indices - first] = values
            yield first, rows

    def field(self, name: str) -> np.ndarray:
        """Field ``name`` of every realisation, row ``i`` = realisation ``i`` (one array of n rows)."""
        shape, dtype = FIELDS[name]
        out = np.empty((self.n_realisations, *shape), dtype=dtype)
        for first, rows in self.windows(name):
            out[first : first + len(rows)] = rows
        return out

    @property
    def failed_indices(self) -> np.ndarray:
        return np.flatnonzero(self.field("failed"))
