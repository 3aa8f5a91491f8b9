"""A chunk executor for the tests: in this process, as ``InProcess``, but it counts the chunks and keeps the
jobs it is given (what a cluster executor would receive), so a test can check what went out as tasks."""

from aerostab.montecarlo.ensemble import InProcess, realisation_mesh


class RecordingExecutor(InProcess):
    """:class:`~aerostab.montecarlo.ensemble.InProcess` on this process's devices, recording ``chunks`` (how
    many it was given) and ``jobs`` (each run's job, in order)."""

    def __init__(self):
        super().__init__(realisation_mesh())
        self.chunks = 0
        self.jobs = []

    def map_chunks(self, job, chunks):
        self.chunks += len(chunks)
        self.jobs.append(job)
        yield from super().map_chunks(job, chunks)
