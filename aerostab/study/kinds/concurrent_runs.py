"""Several runs of chunks at once on an executor that takes them (``concurrent_runs`` of a Dask
cluster): the cases of an ``alpha_max_cdf`` sweep, the roll rates of a ``resonance_map``.

The chunks of one run alone leave workers idle at its end (and a run of one chunk uses one
worker); runs started together from threads of the driver interleave their chunks on the workers.
Each run stores its own chunks, so the results are those of one process, whatever the order.
When one run fails, or Ctrl-C arrives, the others stop after their chunk in flight.
"""

import threading
from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar("T")


class Stopped(Exception):
    """Another run of the group failed or was interrupted: this one stops after its current chunk."""


def runs_at_once(executor) -> int:
    """How many runs ``executor`` takes at once (its ``concurrent_runs``; 1 in process)."""
    return max(1, int(getattr(executor, "concurrent_runs", 1) or 1))


def stop_if_set(stop: threading.Event | None) -> None:
    """Raise :class:`Stopped` when the group's ``stop`` is set (call it after each chunk)."""
    if stop is not None and stop.is_set():
        raise Stopped


def run_together(runs: Sequence[Callable[[threading.Event | None], T]], at_once: int) -> list[T]:
    """``[run(stop) for run in runs]``, up to ``at_once`` at a time from threads (``stop`` is ``None``
    when they run one after the other). The first failure, not the first run, ends the wait: its
    error is raised once the others have stopped (each calls :func:`stop_if_set` after its chunks)."""
    at_once = min(len(runs), int(at_once))
    if at_once <= 1:
        return [run(None) for run in runs]
    from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

    stop = threading.Event()
    with ThreadPoolExecutor(at_once, thread_name_prefix="aerostab-run") as pool:
        running = [pool.submit(run, stop) for run in runs]
        try:
            wait(running, return_when=FIRST_EXCEPTION)
            for future in running:  # a failed run first: its error raised while the others still run
                if future.done() and future.exception() is not None:
                    future.result()
            return [future.result() for future in running]
        except BaseException:  # a run failed, or Ctrl-C: the others stop after their chunk in flight
            stop.set()
            for future in running:
                future.cancel()
            raise
