"""The exact probability ``P(α_max < α*)`` on a grid of designs (the boundary map of the design figure),
point by point as chunk tasks of an executor (``--cluster``, else this process).

Each point is the design problem's own Monte Carlo (:class:`aerostab.design.problem.DesignProblem`:
the common realisations of the map's seed, no tangents) counted with the exact indicator
(:func:`aerostab.design.requirement.exact_probability`). :class:`BoundaryMapJob` is a chunk job
whose "realisations" are the grid's points: a worker rebuilds the problem once (when it unpickles
the job; its schedule and placed model kept for every point) and evaluates the points of each chunk.
The problem's chunk size is the driver's, so every process integrates the same realisations in the
same chunks; each lane is the same scalar program whatever the device count
(:mod:`aerostab.montecarlo.ensemble`), so the map is the same on a cluster.
"""

import dataclasses

import numpy as np

from aerostab.design.problem import DesignProblem
from aerostab.design.requirement import exact_probability
from aerostab.montecarlo.ensemble import Chunk, InProcess, realisation_mesh


@dataclasses.dataclass(frozen=True, eq=False)
class BoundaryMapJob:
    """The grid's points as a chunk job (picklable: the problem travels as its constructor's arguments,
    :meth:`aerostab.design.problem.DesignProblem.__reduce__`): ``values`` (points, variables) in study units."""

    problem: DesignProblem
    values: np.ndarray
    alpha_star_deg: float
    chunk_size: int = 1  # points per task

    def place(self, mesh) -> DesignProblem:
        return self.problem

    def batch_lanes(self, n_devices: int) -> int:
        return 1

    def output_fields(self) -> dict[str, tuple[tuple, type]]:
        return {"probability": ((), np.float64)}

    def run_chunk(self, problem: DesignProblem, indices, lanes: int) -> dict[str, np.ndarray]:
        probabilities = []
        for index in np.asarray(indices, dtype=np.int64):
            evaluation = problem.evaluate(self.values[index], jacobian=False)
            probabilities.append(exact_probability(evaluation.cos_alpha_max, evaluation.failed, self.alpha_star_deg)[0])
        return {"probability": np.asarray(probabilities, dtype=np.float64)}


def boundary_map_probabilities(job: BoundaryMapJob, executor=None, on_point=None) -> np.ndarray:
    """``P̂`` at every point of ``job.values`` (in their order), the points as tasks of ``executor``
    (``None``: this process); ``on_point()`` after each chunk's points (progress)."""
    n = len(job.values)
    chunks = [
        Chunk(start, min(start + job.chunk_size, n), np.arange(start, min(start + job.chunk_size, n)))
        for start in range(0, n, job.chunk_size)
    ]
    probability = np.full(n, np.nan)
    for chunk, part in (executor or InProcess(realisation_mesh())).map_chunks(job, chunks):
        probability[chunk.start : chunk.stop] = part["probability"]
        if on_point is not None:
            on_point(chunk.stop - chunk.start)
    return probability
