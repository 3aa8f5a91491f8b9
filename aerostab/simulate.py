"""The one place that integrates: fixed-step RK4 inside ``lax.scan`` that lands on face crossings.

Why this integrator (measured in ``benchmarks/integrators.py``, see ``docs/integrator.md``):
the aerodynamic torque contains ``|ê_i|`` (projected area), whose derivative jumps when a
face turns edge-on to the flow. A plain fixed-step method that steps across such a kink
drops to about second order; an adaptive one crawls (and under ``vmap`` the whole batch
steps as its slowest member). Here each step

1. evaluates ``ê`` and ``dê/dt`` (kinematics only, no torque call) and predicts, per face
   pair, the time ``τ_i = −ê_i / ė_i`` at which ``ê_i`` reaches zero;
2. shortens the step to the first predicted crossing, so that the step *ends* on it;
3. freezes the signs of ``ê_i`` over the step (the RHS is then a smooth function and RK4
   keeps its fourth order); the next step starts on the other side of the kink.

A crossing predicted from the start of a step is off by δ = O(h²); using the old branch
for that δ costs O(δ²) = O(h⁴) per crossing, so the method stays fourth order overall.
Each lane of a ``vmap`` chooses its own step lengths; the scan has a fixed length
``ceil(T/h) + extra`` so it can be differentiated in reverse mode, and a budget rule makes
every lane reach the horizon exactly (a crossing that the budget cannot honour is counted in
``unlocated_crossings``).

α_max is the true maximum over the motion: ``cos α = ê_x`` is interpolated by a cubic
Hermite polynomial on every step (its derivative is known from the kinematics), and the
minimum of the cubic is taken — not the maximum on an output grid.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab import components
from aerostab.dynamics import (
    AttitudeModel,
    flow_direction_and_rate_components_B,
    planar_rhs,
    rhs,
    rhs_components,
)
from aerostab.rotations import safe_arccos


class Integrator(eqx.Module):
    """Fixed-step settings (static: they fix the scan length).

    Attributes:
        step_s: nominal step h [s].
        locate_face_crossings: land steps on face crossings (default); ``False`` gives plain
            RK4 across the kinks (kept for the step-size study).
        extra_steps: extra scan iterations for the crossings; ``None`` → ``ceil(0.1 T/h) + 64``.
            Crossings per step ≈ (rotation rate × h)/π per face pair, a few percent at the steps
            that resolve the motion; a run that needs more reports ``unlocated_crossings``.
        until_horizon: step in a ``while_loop`` until every lane reaches the horizon, with no
            step budget: no crossing is ever left unlocated, and a batch runs as many steps as
            its busiest lane needs. Not reverse-differentiable and no history; the Monte Carlo
            ensemble uses it. The fixed-length scan (default) is what gradients need.
    """

    step_s: float = eqx.field(static=True, default=0.5)
    locate_face_crossings: bool = eqx.field(static=True, default=True)
    extra_steps: int | None = eqx.field(static=True, default=None)
    until_horizon: bool = eqx.field(static=True, default=False)

    def n_steps(self, horizon_s: float) -> int:
        base = math.ceil(horizon_s / self.step_s - 1e-9)
        extra = math.ceil(0.1 * base) + 64 if self.extra_steps is None else self.extra_steps
        return base + (extra if self.locate_face_crossings else 0)


class SimulationResult(eqx.Module):
    """What a run returns; every field has a leading realisation axis under ``vmap``.

    Attributes:
        final_state: state vector at the horizon (9,).
        final_time_s: time reached (equals the horizon unless something failed).
        alpha_max_rad: maximum spatial angle of attack over the motion.
        alpha_max_time_s: time of that maximum.
        crossings: number of steps shortened to land on a face crossing.
        unlocated_crossings: predicted crossings the step budget could not honour.
        failed: the state became non-finite (e.g. a decaying orbit left the atmosphere table).
        history_t_s, history_state, history_rate: every step point (only with ``keep_history``).
    """

    final_state: jnp.ndarray
    final_time_s: jnp.ndarray
    alpha_max_rad: jnp.ndarray
    alpha_max_time_s: jnp.ndarray
    crossings: jnp.ndarray
    unlocated_crossings: jnp.ndarray
    failed: jnp.ndarray
    history_t_s: jnp.ndarray | None = None
    history_state: jnp.ndarray | None = None
    history_rate: jnp.ndarray | None = None


def _hermite_minimum(t0, c0, dc0, t1, c1, dc1):
    """Minimum over [t0, t1] of the cubic Hermite interpolant of c(t), and its time.

    Candidates: both ends and the real roots of p'(s) inside (0, 1); a running selection over
    them (no arrays: see :mod:`aerostab.components`).
    """
    dt = t1 - t0
    m0, m1 = dc0 * dt, dc1 * dt
    # p(s) = c0 h00 + m0 h10 + c1 h01 + m1 h11; p'(s) = A s² + B s + C
    A = 6.0 * c0 + 3.0 * m0 - 6.0 * c1 + 3.0 * m1
    B = -6.0 * c0 - 4.0 * m0 + 6.0 * c1 - 2.0 * m1
    C = m0
    disc = B * B - 4.0 * A * C
    sqrt_disc = jnp.sqrt(jnp.where(disc > 0.0, disc, 1.0))  # safe for autodiff where disc <= 0
    quadratic = jnp.abs(A) > 1e-300
    linear = jnp.abs(B) > 1e-300
    safe_A = jnp.where(quadratic, A, 1.0)
    linear_root = jnp.where(linear, -C / jnp.where(linear, B, 1.0), 0.0)

    def p(s):
        s2, s3 = s * s, s * s * s
        return c0 * (2 * s3 - 3 * s2 + 1) + m0 * (s3 - 2 * s2 + s) + c1 * (-2 * s3 + 3 * s2) + m1 * (s3 - s2)

    end_is_lower = c1 < c0
    best, best_s = jnp.where(end_is_lower, c1, c0), jnp.where(end_is_lower, 1.0, 0.0)
    for sign in (1.0, -1.0):
        root = jnp.where(quadratic, (-B + sign * sqrt_disc) / (2.0 * safe_A), linear_root)
        valid = (disc > 0.0) & (root > 0.0) & (root < 1.0) & (dt > 0.0)
        root = jnp.where(valid, root, 0.0)
        value = p(root)
        better = valid & (value < best)
        best, best_s = jnp.where(better, value, best), jnp.where(better, root, best_s)
    return best, t0 + best_s * dt


#: Classic RK4 as a tableau: stage i evaluates f at (t + c_i h, y + a_i h k_{i-1}) and adds b_i k_i.
_RK4_A = (0.0, 0.5, 0.5, 1.0)
_RK4_B = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)


def _rk4_step(model, t, y, dt, face_signs):
    """One RK4 step on the state's components (tuple of 9); returns the new state and k1.

    Stages 2–4 run as a scan over the tableau, so the right-hand side is compiled twice instead
    of four times (half the compile time; written out, the stages were not measurably faster —
    ``benchmarks/results/montecarlo.md`` of 2026-12-13).
    """
    k1 = rhs_components(model, t, y, face_signs)  # shares its terms with dê/dt at the step start

    def stage(carry, coefficients):
        k_previous, increment = carry
        a, b = coefficients
        k = rhs_components(model, t + a * dt, components.axpy(a * dt, k_previous, y), face_signs)
        return (k, components.axpy(b, k, increment)), None

    carry = (k1, components.scale(_RK4_B[0], k1))
    carry, _ = jax.lax.scan(stage, carry, (jnp.asarray(_RK4_A[1:]), jnp.asarray(_RK4_B[1:])))
    y_new = components.axpy(dt, carry[1], y)
    return (*components.normalise(y_new[0:4]), *y_new[4:]), k1


def simulate(
    model: AttitudeModel,
    y0,
    horizon_s: float,
    integrator: Integrator = Integrator(),
    *,
    keep_history: bool = False,
    t0_s: float = 0.0,
) -> SimulationResult:
    """Integrate the spatial motion from ``y0`` over ``[t0, t0 + horizon_s]``.

    Jit-, vmap- and grad-compatible (``horizon_s``, ``integrator`` and ``keep_history`` are
    static: wrap with ``eqx.filter_jit`` and pass them as Python values). With
    ``keep_history`` the state and its rate at every step point are returned for dense
    output (:func:`interpolate_history`).
    """
    h = float(integrator.step_s)
    n_steps = integrator.n_steps(horizon_s)
    t_end = t0_s + float(horizon_s)
    locate = integrator.locate_face_crossings and model.has_face_kinks
    tau_floor = 1e-9 * h
    budgeted = not integrator.until_horizon
    if keep_history and not budgeted:
        raise ValueError("keep_history needs the fixed-length scan (Integrator.until_horizon=False)")

    def step(carry, k):
        t, y, prev, best, counts = carry
        e, e_dot = flow_direction_and_rate_components_B(model, y)
        # running minimum of cos α on the previous step (cubic Hermite between step points)
        t_prev, c_prev, dc_prev = prev
        c_min, t_min = _hermite_minimum(t_prev, c_prev, dc_prev, t, e[0], e_dot[0])
        better = c_min < best[0]
        best = (jnp.where(better, c_min, best[0]), jnp.where(better, t_min, best[1]))

        remaining_time = jnp.maximum(t_end - t, 0.0)
        if locate:
            # |ê_i| below 1e-12 is round-off (e.g. planar motion): its kink changes nothing measurable
            tau_first = jnp.inf
            for e_i, e_dot_i in zip(e, e_dot, strict=True):
                approaching = (e_i * e_dot_i < 0.0) & (jnp.abs(e_i) > 1e-12)
                tau = jnp.where(approaching, -e_i / jnp.where(approaching, e_dot_i, 1.0), jnp.inf)
                tau_first = jnp.minimum(tau_first, jnp.where(tau > tau_floor, tau, jnp.inf))
            # never fall behind: the remaining iterations at full steps must reach the horizon
            if budgeted:
                iterations_left = n_steps - k - 1
                must_cover = jnp.maximum(remaining_time - iterations_left * h, 0.0)
            else:
                must_cover = 0.0
            wanted = jnp.minimum(tau_first, h)
            dt = jnp.clip(wanted, must_cover, jnp.minimum(h, remaining_time))
            shortened = (tau_first < h) & (tau_first <= remaining_time)
            located = shortened & (tau_first >= must_cover)
            face_signs = components.stack(
                tuple(
                    jnp.where(e_i + 0.5 * dt * e_dot_i < 0.0, -1.0, 1.0) for e_i, e_dot_i in zip(e, e_dot, strict=True)
                )
            )
            counts = (counts[0] + located, counts[1] + (shortened & ~located))
        else:
            dt = jnp.minimum(h, remaining_time)
            face_signs = None
        y_new, k1 = _rk4_step(model, t, y, dt, face_signs)
        carry = (t + dt, y_new, (t, e[0], e_dot[0]), best, counts)
        out = (t, components.stack(y), components.stack(k1)) if keep_history else None
        return carry, out

    y0 = components.split(jnp.asarray(y0, dtype=float))
    e0, e_dot0 = flow_direction_and_rate_components_B(model, y0)
    t0 = jnp.asarray(t0_s, dtype=float)
    init = (t0, y0, (t0, e0[0], e_dot0[0]), (e0[0], t0), (jnp.array(0), jnp.array(0)))
    if budgeted:
        (t, y, prev, best, counts), history = jax.lax.scan(step, init, jnp.arange(n_steps))
    else:
        # a guard against a stalled lane (it would show as final_time_s < horizon and failed)
        max_iterations = 16 * n_steps

        def unfinished(state):
            k, carry = state
            return (t_end - carry[0] > tau_floor) & (k < max_iterations)

        def advance(state):
            k, carry = state
            return k + 1, step(carry, k)[0]

        _, (t, y, prev, best, counts) = jax.lax.while_loop(unfinished, advance, (jnp.array(0), init))
    e1, e_dot1 = flow_direction_and_rate_components_B(model, y)
    y = components.stack(y)
    c_min, t_min = _hermite_minimum(prev[0], prev[1], prev[2], t, e1[0], e_dot1[0])
    better = c_min < best[0]
    best = (jnp.where(better, c_min, best[0]), jnp.where(better, t_min, best[1]))
    failed = ~jnp.all(jnp.isfinite(y)) | (t_end - t > 1e-6 * h)  # non-finite, or stalled short of T
    result = dict(
        final_state=y,
        final_time_s=t,
        alpha_max_rad=jnp.where(failed, jnp.nan, safe_arccos(best[0])),
        alpha_max_time_s=jnp.where(failed, jnp.nan, best[1]),
        crossings=counts[0],
        unlocated_crossings=counts[1],
        failed=failed,
    )
    if keep_history:
        ts, ys, ks = history
        final_rate = rhs(model, t, y)
        result.update(
            history_t_s=jnp.concatenate([ts, t[None]]),
            history_state=jnp.concatenate([ys, y[None]]),
            history_rate=jnp.concatenate([ks, final_rate[None]]),
        )
    return SimulationResult(**result)


def interpolate_history(history_t_s, history_state, history_rate, t_out_s):
    """Cubic Hermite dense output of a kept history on times ``t_out_s`` (numpy, post-processing).

    Zero-length steps at the end of the scan are dropped; quaternions are renormalised.
    Fourth-order accurate between step points, like the integrator.
    """
    t = np.asarray(history_t_s)
    y = np.asarray(history_state)
    f = np.asarray(history_rate)
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, y, f = t[keep], y[keep], f[keep]
    t_out = np.asarray(t_out_s, dtype=float)
    idx = np.clip(np.searchsorted(t, t_out, side="right") - 1, 0, len(t) - 2)
    dt = (t[idx + 1] - t[idx])[:, None]
    s = ((t_out - t[idx])[:, None]) / dt
    s2, s3 = s * s, s * s * s
    out = (
        (2 * s3 - 3 * s2 + 1) * y[idx]
        + (s3 - 2 * s2 + s) * dt * f[idx]
        + (-2 * s3 + 3 * s2) * y[idx + 1]
        + (s3 - s2) * dt * f[idx + 1]
    )
    out[:, 0:4] /= np.linalg.norm(out[:, 0:4], axis=1, keepdims=True)
    return out


def simulate_planar(a, c, alpha0_rad, alpha_dot0_rad_s, horizon_s: float, step_s: float = 0.1):
    """RK4 integration of the planar model (8); returns ``(t, α, α̇)`` arrays at the steps."""
    n = math.ceil(horizon_s / step_s - 1e-9)

    def step(state, _):
        k1 = planar_rhs(state, a, c)
        k2 = planar_rhs(state + 0.5 * step_s * k1, a, c)
        k3 = planar_rhs(state + 0.5 * step_s * k2, a, c)
        k4 = planar_rhs(state + step_s * k3, a, c)
        new = state + (step_s / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        return new, new

    state0 = jnp.stack([jnp.asarray(alpha0_rad, dtype=float), jnp.asarray(alpha_dot0_rad_s, dtype=float)])
    _, states = jax.lax.scan(step, state0, None, length=n)
    states = jnp.concatenate([state0[None], states])
    return jnp.arange(n + 1) * step_s, states[:, 0], states[:, 1]
