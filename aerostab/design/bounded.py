"""Bounded optimisation with optax on variables scaled to the unit box: the pieces every optimiser of
aerostab shares, and a projected-gradient minimiser built from them.

Users: the boundary-following design search (:func:`aerostab.design.optimiser.optimise`) and the B-dot
cyclogram synthesis (:func:`aerostab.design.cyclogram.synthesise_cyclogram`, through :func:`minimise`).

**Scaling** (:class:`Box`). The variables θ ∈ [lo, hi] are optimised as ``u = (θ − lo)/(hi − lo) ∈ [0, 1]``
(one trust radius, learning rate and tolerance for variables of any unit); a gradient with respect to θ
becomes one with respect to u by the span, ``∂f/∂u = (hi − lo) ∂f/∂θ``.

**Holding a bound** (:func:`pushed_out`, :meth:`ProjectedOptax.propose`). A variable that sits on a bound
and whose proposed step points outwards is held there: its step and its component of the direction handed
to optax are zero. The proposal is recomputed with the held variables left out until no free variable is
pushed out (at most one round per variable); a variable is released as soon as its step points back
inside. With a held variable the remaining direction is the projected gradient, so the stopping test on
its norm is the KKT condition of the box.

**optax state** (:class:`ProjectedOptax`). The optimiser (Adam or SGD, :data:`METHODS`) keeps its state
across iterations; it restarts when the set of held variables changes, because its moments belong to the
old subspace (Adam's momentum would otherwise keep pushing along the held direction). The state advances
only when a proposal is committed, so a proposal can be recomputed freely.

**Records** (:class:`Recorder`): one record per iteration, handed to a ``progress`` callback as it is made.

**Minimiser** (:func:`minimise`): projected optax descent of a plain objective with its gradient,
``fun(θ) -> (f, ∇_θ f[, details])``; the step of iteration k is optax's update times
``learning_rate_decay**k`` (annealing outside optax, so a state restart does not reset it). It stops when
the projected gradient in u falls below ``tolerance_gradient·|f(start)|`` (``converged``: moving across the
whole box would change f by less than that fraction of its starting value) or after ``iterations``
(``iterations_exhausted``), and returns the best point evaluated: on common random numbers the objective
is a deterministic function, so the best evaluation is the best known point of the sample problem.

Nothing here uses JAX: the objective is any callable.
"""

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import optax

#: optax optimisers by the name a study gives.
METHODS = {"adam": optax.adam, "sgd": optax.sgd}


@dataclasses.dataclass(frozen=True)
class Box:
    """The bounds ``lower ≤ θ ≤ upper`` and the map to ``u ∈ [0, 1]`` (module notes)."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        lower, upper = np.asarray(self.lower, dtype=float), np.asarray(self.upper, dtype=float)
        if lower.shape != upper.shape or lower.ndim != 1 or not np.all(np.isfinite(lower) & np.isfinite(upper)):
            raise ValueError(f"Box: lower and upper must be finite 1-D arrays of one shape, got {lower}, {upper}")
        if not np.all(upper > lower):
            raise ValueError(f"Box: every upper bound must exceed its lower bound, got {lower}, {upper}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @property
    def span(self) -> np.ndarray:
        return self.upper - self.lower

    def to_unit(self, values) -> np.ndarray:
        """``u`` of ``values``, clipped to [0, 1]."""
        return np.clip((np.asarray(values, dtype=float) - self.lower) / self.span, 0.0, 1.0)

    def from_unit(self, u) -> np.ndarray:
        return self.lower + np.asarray(u, dtype=float) * self.span

    @staticmethod
    def held_sides(keys, u, held) -> dict[str, str]:
        """``{key: "lower" | "upper"}`` of the held variables (the bound nearer to ``u``)."""
        return {key: ("lower" if u[j] <= 0.5 else "upper") for j, key in enumerate(keys) if held[j]}


def pushed_out(u, step, tiny: float = 1e-12) -> np.ndarray:
    """Variables that ``step`` would push out of [0, 1] from a bound they sit on."""
    return ((u <= tiny) & (step < 0.0)) | ((u >= 1.0 - tiny) & (step > 0.0))


@dataclasses.dataclass
class Proposal:
    """A step proposed from ``u``: the free variables, the direction optax saw, the step in u, and what the
    caller's ``step_for`` returned with the direction (its ``offset`` and anything else)."""

    free: np.ndarray
    direction: np.ndarray
    step: np.ndarray
    extra: Any = None


class ProjectedOptax:
    """An optax optimiser on u ∈ [0, 1]ⁿ that holds variables on their bounds (module notes)."""

    def __init__(self, method: str, learning_rate: float, size: int):
        if method not in METHODS:
            raise ValueError(f"unknown optimiser {method!r}; known: {sorted(METHODS)}")
        self.optimiser = METHODS[method](learning_rate)
        self.size = int(size)
        self.state = self.optimiser.init(np.zeros(self.size))
        self.held = np.zeros(self.size, dtype=bool)

    def _update(self, direction, u) -> np.ndarray:
        update, _ = self.optimiser.update(direction, self.state, u)
        return np.asarray(update)

    def propose(self, u, step_for: Callable, scale: float = 1.0) -> Proposal:
        """The step from ``u``: ``offset + scale·optax_update(direction)`` on the free variables.

        ``step_for(free)`` returns ``(direction, offset)`` or ``(direction, offset, extra)`` for the free
        mask it is given (direction and offset zero, or ignored, on the held variables): ``direction`` is
        what optax turns into a step (a gradient), ``offset`` a step added to it (e.g. a restoration onto
        a constraint; 0 for none). Variables pushed out of the box are held and the step recomputed;
        when the held set changes the optax state restarts. The state does not advance (:meth:`commit`).
        """
        u = np.asarray(u, dtype=float)
        free = np.ones(self.size, dtype=bool)
        for _ in range(self.size + 1):  # hold the variables that the step pushes out, until none is
            direction, offset, *extra = step_for(free)
            step = offset + scale * self._update(direction, u)
            newly_held = pushed_out(u, step) & free
            if not np.any(newly_held):
                break
            free &= ~newly_held
        if np.any(self.held != ~free):
            # the subspace changed (a variable was held or released): the moments belong to the old one
            self.state = self.optimiser.init(np.zeros(self.size))
            step = offset + scale * self._update(direction, u)
        self.held = ~free
        return Proposal(free=free, direction=np.asarray(direction), step=step, extra=extra[0] if extra else None)

    def commit(self, proposal: Proposal, u) -> np.ndarray:
        """Advance the optax state by the proposal's direction (free variables) and return the new u."""
        _, self.state = self.optimiser.update(np.where(proposal.free, proposal.direction, 0.0), self.state, u)
        return np.clip(np.asarray(u, dtype=float) + np.where(proposal.free, proposal.step, 0.0), 0.0, 1.0)


class Recorder:
    """The iteration records of a run, each handed to ``progress`` (if given) as it is added."""

    def __init__(self, progress: Callable | None = None):
        self.history: list = []
        self.progress = progress

    def add(self, record) -> None:
        self.history.append(record)
        if self.progress is not None:
            self.progress(record)


# --------------------------------------------------------------------------------------------
# Projected-gradient minimisation of a plain objective


@dataclasses.dataclass(frozen=True)
class MinimiserSettings:
    """Settings of :func:`minimise`; learning rate and tolerance on u ∈ [0, 1]."""

    method: str = "adam"
    learning_rate: float = 0.05
    learning_rate_decay: float = 1.0
    iterations: int = 30
    tolerance_gradient: float = 1e-3


@dataclasses.dataclass
class MinimiserIteration:
    """One evaluation: the point, the objective, its gradient (study units), the held variables."""

    iteration: int
    values: list[float]
    objective: float
    gradient: list[float]
    projected_gradient_norm: float
    held: list[str]
    wall_time_s: float
    details: Any = None


@dataclasses.dataclass
class MinimiserResult:
    """What :func:`minimise` found: the best point evaluated and how the run ended."""

    values: np.ndarray
    objective: float
    status: str
    message: str
    history: list[MinimiserIteration]
    held: dict[str, str]
    best_iteration: int
    wall_time_s: float

    @property
    def iterations(self) -> int:
        return len(self.history)


def minimise(
    fun: Callable,
    keys: tuple[str, ...],
    lower,
    upper,
    start,
    settings: MinimiserSettings = MinimiserSettings(),
    progress: Callable | None = None,
) -> MinimiserResult:
    """Minimise ``fun`` over ``lower ≤ θ ≤ upper`` from ``start`` by projected optax steps in u (module notes).

    ``fun(values) -> (f, gradient)`` or ``(f, gradient, details)``, the gradient with respect to the
    values in their own units; ``details`` is kept in the iteration's record. ``progress(record)`` is
    called after each evaluation.
    """
    t_start = time.perf_counter()
    keys = tuple(keys)
    box = Box(lower, upper)
    if len(keys) != box.lower.size:
        raise ValueError(f"minimise: {len(keys)} keys for {box.lower.size} bounds")
    u = box.to_unit(start)
    optimiser = ProjectedOptax(settings.method, settings.learning_rate, u.size)
    recorder = Recorder(progress)
    status, best = "iterations_exhausted", None
    for iteration in range(settings.iterations):
        t_iteration = time.perf_counter()
        values = box.from_unit(u)
        value, gradient, *details = fun(values)
        value, gradient = float(value), np.asarray(gradient, dtype=float).reshape(u.shape)
        if not (np.isfinite(value) and np.all(np.isfinite(gradient))):
            status = "failed"
            recorder.add(
                MinimiserIteration(
                    iteration, values.tolist(), value, gradient.tolist(), float("nan"), [], 0.0, details or None
                )
            )
            break
        grad_u = gradient * box.span
        proposal = optimiser.propose(
            u, lambda free, g=grad_u: (np.where(free, g, 0.0), 0.0), scale=settings.learning_rate_decay**iteration
        )
        projected = float(np.linalg.norm(np.where(proposal.free, grad_u, 0.0)))
        held = Box.held_sides(keys, u, ~proposal.free)
        record = MinimiserIteration(
            iteration=iteration,
            values=values.tolist(),
            objective=value,
            gradient=gradient.tolist(),
            projected_gradient_norm=projected,
            held=sorted(held),
            wall_time_s=time.perf_counter() - t_iteration,
            details=details[0] if details else None,
        )
        recorder.add(record)
        if best is None or value < best[0].objective:
            best = (record, held)
        scale = abs(recorder.history[0].objective)
        if projected <= settings.tolerance_gradient * scale:
            status = "converged"
            break
        u = optimiser.commit(proposal, u)
    if best is None:
        raise ValueError(f"minimise: the objective is not finite at the start {list(box.from_unit(u))}")
    record, held = best
    where = ", ".join(
        f"{key.split('.')[-1]} = {v:.6g}" + (f" ({held[key]} bound)" if key in held else "")
        for key, v in zip(keys, record.values, strict=True)
    )
    ended = {
        "converged": f"converged in {len(recorder.history)} iterations",
        "iterations_exhausted": f"not converged in {len(recorder.history)} iterations",
        "failed": f"stopped at iteration {len(recorder.history) - 1}: the objective or its gradient is not finite",
    }[status]
    return MinimiserResult(
        values=np.asarray(record.values),
        objective=record.objective,
        status=status,
        message=f"{ended}; best f = {record.objective:.6g} (iteration {record.iteration}) at {where}",
        history=recorder.history,
        held=held,
        best_iteration=record.iteration,
        wall_time_s=time.perf_counter() - t_start,
    )
