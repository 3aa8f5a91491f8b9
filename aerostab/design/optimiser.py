"""The constrained search: the cheapest design on the boundary P_τ(θ) = p_target, inside the bounds.

Problem. Minimise a linear objective ``f(θ) = Σ_j w_j θ_j`` (one variable, a weighted sum, or with
``w < 0`` the largest tolerated tip-off scale) subject to ``P_τ(θ) ≥ p_target`` and ``lo ≤ θ ≤ hi``,
where ``P_τ`` is the smoothed requirement on common random numbers
(:mod:`aerostab.design.requirement`). With a linear objective and a requirement that grows with
the cost, the optimum lies on the boundary ``g(θ) = P_τ(θ) − p_target = 0`` (or on a bound).

Method (a projected boundary-following method; the variables are scaled to ``u ∈ [0, 1]`` by
their bounds). Each iteration evaluates ``g`` and ``∇g`` once (one ensemble with forward-mode
tangents) and takes two steps on the variables that are not held by a bound:

1. *restoration*: the Newton step onto the linearised boundary, ``δ_r = −g ∇g/|∇g|²``, at most
   a trust radius ``Δ`` per variable; where ``∇g`` is unusable (no realisation within τ of α*)
   it is ``Δ`` along the objective's direction, toward the more expensive side when ``g < 0``;
2. *descent along the boundary*: the objective's gradient projected on the boundary's tangent
   plane, ``t = c − (c·n̂) n̂`` (``c = ∇_u f/|∇_u f|``, ``n̂ = ∇g/|∇g|``), turned into a step by an
   optax optimiser (Adam or SGD; the state persists across iterations).

A variable is held by its bound when the step would push it outwards; it is released when the
step points back inside. ``Δ`` halves whenever ``g`` changes sign and grows by 1.5 otherwise, so
the Newton iterates on a noisy boundary cannot oscillate. The temperature τ shrinks from
``temperature_start_deg`` by ``temperature_decay`` per iteration down to ``temperature_final_deg``.

Stop: at the final temperature, ``|g| ≤ tolerance_probability`` and the tangential gradient
``|t| ≤ tolerance_stationarity`` (KKT: no cheaper direction along the boundary inside the
bounds) → ``converged``; the restoration held by bounds while the exact estimate stays below
p_target for two iterations → ``infeasible`` (no design in the bounds meets it); else
``iterations_exhausted``.

The optimiser only sees a callable ``evaluate(values) -> Evaluation``; it has no JAX in it. The scaling to
u, the holding of bounds and the optax state are those of :mod:`aerostab.design.bounded`, which the B-dot
cyclogram synthesis (:mod:`aerostab.design.cyclogram`) uses too.
"""

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from aerostab.design.bounded import METHODS, Box, ProjectedOptax, Recorder
from aerostab.design.requirement import exact_probability, smoothed_probability, target_probability

__all__ = ["METHODS", "Iteration", "OptimisationResult", "OptimiserSettings", "optimise"]


@dataclasses.dataclass(frozen=True)
class OptimiserSettings:
    """Settings of :func:`optimise` (see the module notes). Steps and tolerances on u ∈ [0, 1]."""

    method: str = "adam"
    learning_rate: float = 0.05
    iterations: int = 40
    temperature_start_deg: float = 2.0
    temperature_final_deg: float = 0.5
    temperature_decay: float = 0.7
    tolerance_probability: float = 0.0005
    tolerance_stationarity: float = 0.05
    trust_radius: float = 0.2
    safety_sigmas: float = 2.0


@dataclasses.dataclass
class Iteration:
    """One iteration: the design evaluated, its estimates and the step taken from it."""

    iteration: int
    values: list[float]
    temperature_deg: float
    p_smoothed: float
    p_exact: float
    gradient: list[float]
    effective_realisations: float
    trust_radius: float
    held: list[str]
    wall_time_s: float


@dataclasses.dataclass
class OptimisationResult:
    """What :func:`optimise` found.

    Attributes:
        values: the last design (the optimum when ``status == "converged"``), study units.
        status: ``converged``, ``infeasible`` or ``iterations_exhausted``.
        message: one line that says so, with the numbers.
        p_target: the probability aimed at (p* plus the safety margin).
        history: the iterations.
        held: keys held by a bound at the end, with ``lower`` or ``upper``.
        last_evaluation: the evaluation at ``values`` (its Jacobian serves the sensitivities there).
    """

    values: np.ndarray
    status: str
    message: str
    p_target: float
    history: list[Iteration]
    held: dict[str, str]
    wall_time_s: float
    last_evaluation: object = None

    @property
    def iterations(self) -> int:
        return len(self.history)


def _describe(keys, values, held):
    parts = []
    for key, value in zip(keys, values, strict=True):
        bound = held.get(key)
        parts.append(f"{key.split('.')[-1]} = {value:.6g}" + (f" ({bound} bound)" if bound else ""))
    return ", ".join(parts)


def _steps(free, cost, grad_u, g, usable, radius):
    """``(restoration, tangential gradient)`` on the free variables (module notes, steps 1 and 2)."""
    c = np.where(free, cost, 0.0)
    n = np.where(free, grad_u, 0.0)
    n_norm = np.linalg.norm(n)
    if usable and n_norm > 0.0:
        restoration = -g * n / n_norm**2
        n_hat = n / n_norm
        tangential = c - np.dot(c, n_hat) * n_hat
    else:  # no gradient: along the objective, toward the expensive side when the requirement fails
        c_norm = np.max(np.abs(c)) if np.any(c != 0.0) else 1.0
        restoration = (1.0 if g < 0 else -1.0) * radius * c / c_norm
        tangential = np.zeros_like(c)
    largest = np.max(np.abs(restoration))
    if largest > radius:
        restoration = restoration * (radius / largest)
    return restoration, tangential


def optimise(
    evaluate: Callable,
    keys: tuple[str, ...],
    lower,
    upper,
    start,
    weights,
    alpha_star_deg: float,
    p_star: float,
    n_realisations: int,
    settings: OptimiserSettings = OptimiserSettings(),
    progress: Callable | None = None,
) -> OptimisationResult:
    """The cheapest design on ``P_τ = p_target`` within ``[lower, upper]`` (module notes).

    ``evaluate(values)`` returns an :class:`aerostab.design.problem.Evaluation` with the Jacobian;
    ``weights`` are the objective's ``w_j`` in the study's units; ``progress(iteration)`` is called
    after each iteration.
    """
    t_start = time.perf_counter()
    keys = tuple(keys)
    box = Box(lower, upper)
    lower, span = box.lower, box.span
    cost = np.asarray(weights, dtype=float) * span
    if not np.any(cost != 0.0):
        raise ValueError("the objective has no weight on any design variable")
    cost = cost / np.linalg.norm(cost)
    u = box.to_unit(start)
    p_target = target_probability(p_star, n_realisations, settings.safety_sigmas)
    optimiser = ProjectedOptax(settings.method, settings.learning_rate, u.size)
    temperature = settings.temperature_start_deg
    radius = settings.trust_radius
    recorder, previous_g, blocked_infeasible = Recorder(progress), None, 0
    history = recorder.history
    status = "iterations_exhausted"
    for iteration in range(settings.iterations):
        values = box.from_unit(u)
        result = evaluate(values)
        p_s, gradient, effective = smoothed_probability(
            result.cos_alpha_max, result.jacobian, result.failed, alpha_star_deg, temperature
        )
        p_hat = exact_probability(result.cos_alpha_max, result.failed, alpha_star_deg)[0]
        g = p_s - p_target
        grad_u = gradient * span
        final = temperature <= settings.temperature_final_deg * (1 + 1e-12)
        usable = effective >= 1.0 and np.linalg.norm(grad_u) > 0.0

        def step_for(free, grad_u=grad_u, g=g, usable=usable, radius=radius):
            restoration, tangential = _steps(free, cost, grad_u, g, usable, radius)
            return tangential, restoration, restoration

        # variables that the step pushes out are held; a change of the held set restarts the optax
        # state (the tangent plane changed: Adam's momentum would keep pushing the held direction's twin)
        proposal = optimiser.propose(u, step_for)
        free, tangential, restoration = proposal.free, proposal.direction, proposal.extra
        held = Box.held_sides(keys, u, ~free)
        record = Iteration(
            iteration=iteration,
            values=[float(v) for v in values],
            temperature_deg=float(temperature),
            p_smoothed=float(p_s),
            p_exact=float(p_hat),
            gradient=[float(x) for x in gradient],
            effective_realisations=float(effective),
            trust_radius=float(radius),
            held=sorted(held),
            wall_time_s=float(result.wall_time_s),
        )
        recorder.add(record)
        stationary = np.linalg.norm(tangential) <= settings.tolerance_stationarity
        if final and abs(g) <= settings.tolerance_probability and stationary and usable:
            status = "converged"
            break
        if g < 0 and p_hat < p_target and not np.any(free & (restoration != 0.0)):
            blocked_infeasible += 1
            if blocked_infeasible >= 2:
                status = "infeasible"
                break
        else:
            blocked_infeasible = 0
        u = optimiser.commit(proposal, u)
        if previous_g is not None and math.copysign(1.0, g) != math.copysign(1.0, previous_g):
            radius *= 0.5
        else:
            radius = min(radius * 1.5, settings.trust_radius)
        previous_g = g
        if usable:
            temperature = max(settings.temperature_final_deg, temperature * settings.temperature_decay)
        else:  # nothing within τ of α*: widen the window
            temperature = min(2.0 * temperature, 4.0 * settings.temperature_start_deg)
    last = history[-1]
    held = {
        key: ("lower" if (np.asarray(last.values)[j] - lower[j]) <= 0.5 * span[j] else "upper")
        for j, key in enumerate(keys)
        if optimiser.held[j]
    }
    where = _describe(keys, last.values, held)
    if status == "converged":
        message = f"converged in {len(history)} iterations: P_τ = {last.p_smoothed:.4f} at {where}"
    elif status == "infeasible":
        message = f"infeasible: best P = {last.p_exact:.4f} (target {p_target:.4f}) at {where}"
    else:
        message = (
            f"not converged in {len(history)} iterations: P_τ = {last.p_smoothed:.4f} (target {p_target:.4f}) "
            f"at {where}"
        )
    return OptimisationResult(
        values=np.asarray(last.values),
        status=status,
        message=message,
        p_target=p_target,
        history=history,
        held=held,
        wall_time_s=time.perf_counter() - t_start,
        last_evaluation=result,
    )
