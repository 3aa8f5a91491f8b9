"""The shared bounded optimiser (aerostab.design.bounded) on closed-form problems.

A separable quadratic ``f(θ) = Σ_j a_j (θ_j − c_j)²`` over a box has its minimiser in closed form:
each coordinate is ``c_j`` clipped to its bounds, and a coordinate whose ``c_j`` lies outside is held
on that bound (its gradient points outwards there: the KKT condition of the box).
"""

import numpy as np
import optax
import pytest

from aerostab.design.bounded import Box, MinimiserSettings, ProjectedOptax, minimise, pushed_out

KEYS = ("a.x", "a.y", "a.z")
LOWER = np.array([0.0, -1.0, 10.0])
UPPER = np.array([1.0, 1.0, 20.0])
WEIGHTS = np.array([1.0, 4.0, 0.01])


def _distance_bound(result, tolerance):
    """How far from the minimiser a stop by the gradient test may be: ``|∂f/∂u_j| = 2 a_j span_j |δθ_j|``
    is at most ``tolerance·|f(start)|``."""
    return tolerance * result.history[0].objective / (2.0 * WEIGHTS * (UPPER - LOWER))


def _quadratic(centre):
    calls = []

    def fun(values):
        calls.append(np.array(values))
        delta = np.asarray(values) - centre
        return float(np.sum(WEIGHTS * delta**2)), 2.0 * WEIGHTS * delta

    return fun, calls


@pytest.mark.parametrize("method, learning_rate, decay", [("adam", 0.1, 0.97), ("sgd", 0.2, 1.0)], ids=["adam", "sgd"])
def test_converges_to_the_clipped_minimiser_and_holds_the_bound(method, learning_rate, decay):
    centre = np.array([0.3, 1.7, 12.0])  # y's minimiser lies beyond its upper bound
    fun, calls = _quadratic(centre)
    settings = MinimiserSettings(
        method=method, learning_rate=learning_rate, learning_rate_decay=decay, iterations=200, tolerance_gradient=1e-4
    )
    result = minimise(fun, KEYS, LOWER, UPPER, [0.9, 0.0, 19.0], settings)
    expected = np.clip(centre, LOWER, UPPER)
    assert result.status == "converged", result.message
    assert result.held == {"a.y": "upper"}
    free = np.array([True, False, True])
    assert np.all(np.abs(result.values - expected)[free] <= _distance_bound(result, 1e-4)[free]), result.values
    assert result.values[1] == UPPER[1]
    # the minimum of f in the box: the held coordinate's distance to its centre is all that is left
    assert result.objective == pytest.approx(WEIGHTS[1] * (centre[1] - UPPER[1]) ** 2, rel=1e-3)
    every = np.array(calls)
    assert np.all(every >= LOWER) and np.all(every <= UPPER)  # never evaluated outside the box
    first_held = next(i for i, record in enumerate(result.history) if record.held)
    assert all(record.values[1] == UPPER[1] for record in result.history[first_held:])  # held exactly
    assert result.iterations == len(calls) < 200


def test_a_start_on_a_bound_is_released_when_the_step_points_inside():
    fun, _ = _quadratic(np.array([0.3, 0.2, 12.0]))  # every minimiser inside
    settings = MinimiserSettings(learning_rate=0.1, learning_rate_decay=0.97, iterations=200, tolerance_gradient=1e-3)
    result = minimise(fun, KEYS, LOWER, UPPER, [1.0, -1.0, 20.0], settings)  # start in a corner
    assert result.status == "converged"
    assert result.held == {}
    assert result.history[0].held == []  # the gradient points inside: nothing is held at the corner
    assert np.all(np.abs(result.values - [0.3, 0.2, 12.0]) <= _distance_bound(result, 1e-3)), result.values


def test_returns_the_best_point_evaluated():
    fun, calls = _quadratic(np.array([0.3, 0.2, 12.0]))
    result = minimise(fun, KEYS, LOWER, UPPER, [0.9, 0.9, 19.0], MinimiserSettings(learning_rate=0.3, iterations=6))
    assert result.status == "iterations_exhausted"
    objectives = [record.objective for record in result.history]
    assert result.objective == min(objectives)
    assert result.best_iteration == int(np.argmin(objectives))
    np.testing.assert_array_equal(result.values, calls[result.best_iteration])


def test_a_non_finite_objective_stops_the_run():
    def fun(values):
        return (np.nan, np.zeros(3)) if values[0] < 0.5 else (float(values[0]), np.array([1.0, 0.0, 0.0]))

    result = minimise(fun, KEYS, LOWER, UPPER, [0.6, 0.0, 15.0], MinimiserSettings(method="sgd", learning_rate=0.2))
    assert result.status == "failed"
    assert result.values[0] == pytest.approx(0.6)


def test_box_scaling_and_gradients_in_u():
    box = Box(LOWER, UPPER)
    values = np.array([0.25, 0.5, 17.5])
    u = box.to_unit(values)
    np.testing.assert_allclose(u, [0.25, 0.75, 0.75])
    np.testing.assert_allclose(box.from_unit(u), values)
    np.testing.assert_array_equal(box.to_unit([-5.0, 5.0, 15.0]), [0.0, 1.0, 0.5])  # clipped
    # ∂f/∂u = span ∂f/∂θ, against a central difference in u
    fun, _ = _quadratic(np.array([0.3, 0.2, 12.0]))
    grad_u = fun(values)[1] * box.span
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1e-6
        fd = (fun(box.from_unit(u + e))[0] - fun(box.from_unit(u - e))[0]) / 2e-6
        assert grad_u[j] == pytest.approx(fd, rel=1e-6)
    with pytest.raises(ValueError, match="upper bound must exceed"):
        Box([0.0], [0.0])


def test_pushed_out_and_the_state_restart():
    u = np.array([0.0, 1.0, 0.5, 0.0])
    np.testing.assert_array_equal(pushed_out(u, np.array([-1.0, 1.0, 1.0, 1.0])), [True, True, False, False])
    optimiser = ProjectedOptax("adam", 0.1, 2)
    direction = np.array([1.0, -1.0])  # descends toward +x (free) and −y... which is held at u_y = 0
    proposal = optimiser.propose(np.array([0.5, 0.0]), lambda free: (np.where(free, -direction, 0.0), 0.0))
    np.testing.assert_array_equal(proposal.free, [True, False])
    # the held set changed (from none): the state was restarted, so Adam's first step has length lr
    np.testing.assert_allclose(proposal.step, [0.1, 0.0], atol=1e-7)
    u = optimiser.commit(proposal, np.array([0.5, 0.0]))
    np.testing.assert_allclose(u, [0.6, 0.0], atol=1e-7)
    assert int(optimiser.state[0].count) == 1
    # released: the step points inside again; the state restarts once more (count back to 0 before commit)
    proposal = optimiser.propose(u, lambda free: (np.array([-1.0, -1.0]), 0.0))
    np.testing.assert_array_equal(proposal.free, [True, True])
    assert int(optimiser.state[0].count) == 0
    reference = optax.adam(0.1)
    update, _ = reference.update(np.array([-1.0, -1.0]), reference.init(np.zeros(2)))
    np.testing.assert_allclose(proposal.step, np.asarray(update))
