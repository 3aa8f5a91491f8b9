"""The one place that integrates: fixed-step Runge–Kutta (RK4 or Tsit5) that lands on face crossings.

Why this integrator (measured in ``benchmarks/integrators.py`` and ``benchmarks/montecarlo.py``,
see ``docs/integrator.md``): the aerodynamic torque contains ``|ê_i|`` (projected area), whose
derivative jumps when a face turns edge-on to the flow. A plain fixed-step method that steps
across such a kink drops to about second order; an adaptive one crawls (and under ``vmap`` the
whole batch steps as its slowest member). Here each step

1. evaluates ``ê`` and ``dê/dt`` (kinematics only, no torque call) and predicts, per face
   pair, the time ``τ_i = −ê_i / ė_i`` at which ``ê_i`` reaches zero;
2. shortens the step to the first predicted crossing, so that the step *ends* on it;
3. freezes the signs of ``ê_i`` over the step (the RHS is then a smooth function and the
   method keeps its order); the next step starts on the other side of the kink.

A crossing predicted from the start of a step is off by δ = O(h²); using the old branch for
that δ costs O(δ²) = O(h⁴) per crossing, so RK4 (``Integrator.method = "rk4"``, the default)
stays fourth order overall. Tsitouras 5(4) (``"tsit5"``) needs more: after ``k1`` it evaluates
``d²ê/dt²`` (a JVP of dê/dt along k1) and predicts each crossing to second order, the smallest
positive root of ``ê_i + ė_i τ + ½ ë_i τ²`` (δ = O(h³), cost O(h⁶)); it reaches a given α_max
error at about 3.4× RK4's step. Which is faster depends on the code generation: with XLA's
multi-output fusion (:mod:`aerostab.compilation`) Tsit5 at h = 12 s ran 9032 realisation-orbits/s
against RK4's 6181 at h = 3.5 s for α_max errors ≤ 1e-4°, and RK4 at h = 12 s is the faster at
1e-2° (19175/s); without that fusion a Tsit5 step cost about 6 RK4 steps and RK4 was the faster
down to about 1e-5° (see ``docs/integrator.md``).

Each lane of a ``vmap`` chooses its own step lengths; the default fixed-length scan has
``ceil(T/h) + extra`` iterations so it can be differentiated in reverse mode, and a budget rule
makes every lane reach the horizon exactly (a crossing that the budget cannot honour is counted
in ``unlocated_crossings``); ``until_horizon`` steps in a ``while_loop`` instead (the Monte
Carlo ensemble).

α_max is the true maximum over the motion: ``cos α = ê_x`` is interpolated on every step by the
cubic Hermite polynomial of its value and derivative at both ends (known from the kinematics) —
for Tsit5 the quintic one, with the second derivatives too — and the minimum of that polynomial
is taken, not the maximum on an output grid.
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
        method: the Runge–Kutta tableau, ``"rk4"`` (classic, order 4) or ``"tsit5"``
            (Tsitouras 5(4), order 5, 6 right-hand sides per step).
    """

    step_s: float = eqx.field(static=True, default=0.5)
    locate_face_crossings: bool = eqx.field(static=True, default=True)
    extra_steps: int | None = eqx.field(static=True, default=None)
    until_horizon: bool = eqx.field(static=True, default=False)
    method: str = eqx.field(static=True, default="rk4")

    def __check_init__(self):
        if self.method not in _TABLEAUS:
            raise ValueError(f"Integrator.method must be one of {sorted(_TABLEAUS)}, got {self.method!r}")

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
        min_cos_alpha: cos α_max, the Hermite minimum of ``cos α = ê_x`` itself: smooth in the
            model's parameters where ``arccos`` is not (its derivative is infinite at α_max = π),
            so design gradients are taken of it (:mod:`aerostab.design`).
        alpha_max_time_s: time of that maximum.
        crossings: number of steps shortened to land on a face crossing.
        unlocated_crossings: predicted crossings the step budget could not honour.
        failed: the state became non-finite (e.g. a decaying orbit left the atmosphere table).
        history_t_s, history_state, history_rate: every step point (only with ``keep_history``).
    """

    final_state: jnp.ndarray
    final_time_s: jnp.ndarray
    alpha_max_rad: jnp.ndarray
    min_cos_alpha: jnp.ndarray
    alpha_max_time_s: jnp.ndarray
    crossings: jnp.ndarray
    unlocated_crossings: jnp.ndarray
    failed: jnp.ndarray
    history_t_s: jnp.ndarray | None = None
    history_state: jnp.ndarray | None = None
    history_rate: jnp.ndarray | None = None


def _quintic_coefficients(c0, dc0, ddc0, c1, dc1, ddc1, dt):
    """Coefficients p_0…p_5 of the quintic Hermite interpolant on s = (t − t0)/dt ∈ [0, 1]."""
    m0, m1 = dc0 * dt, dc1 * dt
    a0, a1 = ddc0 * dt * dt, ddc1 * dt * dt
    return (
        c0,
        m0,
        0.5 * a0,
        -10.0 * c0 - 6.0 * m0 - 1.5 * a0 + 0.5 * a1 - 4.0 * m1 + 10.0 * c1,
        15.0 * c0 + 8.0 * m0 + 1.5 * a0 - a1 + 7.0 * m1 - 15.0 * c1,
        -6.0 * c0 - 3.0 * m0 - 0.5 * a0 + 0.5 * a1 - 3.0 * m1 + 6.0 * c1,
    )


def _hermite_minimum(t0, c0, dc0, ddc0, t1, c1, dc1, ddc1, quintic: bool):
    """Minimum over [t0, t1] of the Hermite interpolant of c(t), and its time.

    Cubic (value and first derivative at both ends, fourth-order accurate; ``ddc`` unused) or,
    with ``quintic``, quintic (second derivatives too: sixth-order). Candidates: both ends and
    the stationary points of the cubic (roots of its derivative, a quadratic), for the quintic
    refined by two Newton steps on its derivative; a running selection over them (no arrays: see
    :mod:`aerostab.components`).
    """
    dt = t1 - t0
    m0, m1 = dc0 * dt, dc1 * dt
    # cubic: p'(s) = A s² + B s + C
    A = 6.0 * c0 + 3.0 * m0 - 6.0 * c1 + 3.0 * m1
    B = -6.0 * c0 - 4.0 * m0 + 6.0 * c1 - 2.0 * m1
    C = m0
    disc = B * B - 4.0 * A * C
    sqrt_disc = jnp.sqrt(jnp.where(disc > 0.0, disc, 1.0))  # safe for autodiff where disc <= 0
    quadratic = jnp.abs(A) > 1e-300
    linear = jnp.abs(B) > 1e-300
    safe_A = jnp.where(quadratic, A, 1.0)
    linear_root = jnp.where(linear, -C / jnp.where(linear, B, 1.0), 0.0)
    if quintic:
        p = _quintic_coefficients(c0, dc0, ddc0, c1, dc1, ddc1, dt)

        def value(s):
            return p[0] + s * (p[1] + s * (p[2] + s * (p[3] + s * (p[4] + s * p[5]))))

    else:

        def value(s):
            s2, s3 = s * s, s * s * s
            return c0 * (2 * s3 - 3 * s2 + 1) + m0 * (s3 - 2 * s2 + s) + c1 * (-2 * s3 + 3 * s2) + m1 * (s3 - s2)

    def newton(s):
        slope = p[1] + s * (2.0 * p[2] + s * (3.0 * p[3] + s * (4.0 * p[4] + s * 5.0 * p[5])))
        curvature = 2.0 * p[2] + s * (6.0 * p[3] + s * (12.0 * p[4] + s * 20.0 * p[5]))
        good = curvature > 0.0  # a minimum: step only where the quintic curves upward
        return jnp.clip(s - jnp.where(good, slope / jnp.where(good, curvature, 1.0), 0.0), 0.0, 1.0)

    end_is_lower = c1 < c0
    best, best_s = jnp.where(end_is_lower, c1, c0), jnp.where(end_is_lower, 1.0, 0.0)
    for sign in (1.0, -1.0):
        root = jnp.where(quadratic, (-B + sign * sqrt_disc) / (2.0 * safe_A), linear_root)
        valid = (disc > 0.0) & (root > 0.0) & (root < 1.0) & (dt > 0.0)
        root = jnp.where(valid, root, 0.0)
        if quintic:
            root = newton(newton(root))
        candidate = value(root)
        better = valid & (candidate < best)
        best, best_s = jnp.where(better, candidate, best), jnp.where(better, root, best_s)
    return best, t0 + best_s * dt


def _first_crossing(e, e_dot, e_ddot, tau_floor):
    """Earliest predicted time τ > τ_floor at which a component ê_i reaches zero (∞ if none).

    First order (``e_ddot`` None): ``τ_i = −ê_i/ė_i`` where ê_i approaches zero. Second order:
    the smallest positive root of ``ê_i + ė_i τ + ½ ë_i τ²`` (a face that turns back before
    reaching zero has none). |ê_i| below 1e-12 is round-off (e.g. planar motion): its kink
    changes nothing measurable.
    """
    tau_first = jnp.inf
    for i, (e_i, e_dot_i) in enumerate(zip(e, e_dot, strict=True)):
        live = jnp.abs(e_i) > 1e-12
        if e_ddot is None:
            approaching = (e_i * e_dot_i < 0.0) & live
            tau = jnp.where(approaching, -e_i / jnp.where(approaching, e_dot_i, 1.0), jnp.inf)
        else:
            half_a = 0.5 * e_ddot[i]
            disc = e_dot_i * e_dot_i - 4.0 * half_a * e_i
            root_disc = jnp.sqrt(jnp.maximum(disc, 0.0))
            q = -0.5 * (e_dot_i + jnp.where(e_dot_i >= 0.0, root_disc, -root_disc))  # no cancellation
            r1 = jnp.where(half_a != 0.0, q / jnp.where(half_a != 0.0, half_a, 1.0), jnp.inf)
            r2 = jnp.where(q != 0.0, e_i / jnp.where(q != 0.0, q, 1.0), jnp.inf)
            r1 = jnp.where(r1 > tau_floor, r1, jnp.inf)
            r2 = jnp.where(r2 > tau_floor, r2, jnp.inf)
            tau = jnp.where((disc >= 0.0) & live, jnp.minimum(r1, r2), jnp.inf)
        tau_first = jnp.minimum(tau_first, jnp.where(tau > tau_floor, tau, jnp.inf))
    return tau_first


def _flow_acceleration(model, y, y_dot):
    """d²ê/dt² along the motion: the derivative of dê/dt in the direction of the state rate ``y_dot``."""
    _, (_, e_ddot) = jax.jvp(lambda state: flow_direction_and_rate_components_B(model, state), (y,), (y_dot,))
    return e_ddot


class _Tableau(eqx.Module):
    """An explicit Runge–Kutta tableau: nodes ``c``, strictly lower ``a`` (rows padded with zeros), weights ``b``."""

    c: tuple
    a: tuple
    b: tuple
    order: int


def _padded(rows, stages):
    return tuple(tuple(row) + (0.0,) * (stages - len(row)) for row in rows)


#: Classic RK4 (order 4, 4 stages).
RK4_TABLEAU = _Tableau(
    c=(0.0, 0.5, 0.5, 1.0),
    a=_padded(((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), 4),
    b=(1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
    order=4,
)


#: Tsitouras 5(4), order 5: the 6 stages of the solution (not the 7th, FSAL stage of the error
#: estimate). Ch. Tsitouras, "Runge–Kutta pairs of order 5(4) satisfying only the first column
#: simplifying assumption", Computers & Mathematics with Applications 62 (2011) 770–775. Each value
#: is the float64 nearest the pair's coefficient, written as the shortest decimal that reads back to
#: it; tests/unit/test_tsit5_tableau.py checks them bit for bit against diffrax's ``Tsit5``.
TSIT5_TABLEAU = _Tableau(
    c=(0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0),
    a=_padded(
        (
            (),
            (0.161,),
            (-0.008480655492356989, 0.335480655492357),
            (2.8971530571054935, -6.359448489975075, 4.3622954328695815),
            (5.325864828439257, -11.748883564062828, 7.4955393428898365, -0.09249506636175525),
            (5.86145544294642, -12.92096931784711, 8.159367898576159, -0.071584973281401, -0.028269050394068383),
        ),
        6,
    ),
    b=(0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742, -3.290069515436081, 2.324710524099774),
    order=5,
)


_TABLEAUS = {"rk4": RK4_TABLEAU, "tsit5": TSIT5_TABLEAU}


def rk_step(tableau: _Tableau, model, t, y, dt, face_signs, k1):
    """One explicit RK step on the state's components (tuple of 9), given ``k1 = f(t, y)``.

    RK4 (a bidiagonal tableau) runs stages 2–4 as a ``lax.scan`` that carries only the previous
    stage's derivative and the weighted sum (the right-hand side is compiled twice, not four
    times). Other tableaus are written out, their stage sums in a fixed order. Measured on the
    benchmark (4096 lanes, one CPU device): carrying all stage derivatives through a scan —
    stacked, or as a queue of partial sums — halves the throughput (XLA's CPU loops then emit
    one kernel per carried array per stage); the written-out Tsit5 runs at about the scanned
    RK4's cost per right-hand side.
    """
    stages = len(tableau.b)
    bidiagonal = all(tableau.a[i][j] == 0.0 for i in range(stages) for j in range(i - 1))
    if bidiagonal:

        def stage(carry, coefficients):
            k_previous, increment = carry
            a, c, b = coefficients
            k = rhs_components(model, t + c * dt, components.axpy(a * dt, k_previous, y), face_signs)
            return (k, components.axpy(b, k, increment)), None

        coefficients = tuple(
            jnp.asarray(values)
            for values in (
                [tableau.a[i][i - 1] for i in range(1, stages)],
                tableau.c[1:],
                tableau.b[1:],
            )
        )
        (_, increment), _ = jax.lax.scan(stage, (k1, components.scale(tableau.b[0], k1)), coefficients)
    else:
        ks = [k1]
        for i in range(1, stages):
            partial = components.scale(tableau.a[i][0], ks[0])
            for j in range(1, i):
                partial = components.axpy(tableau.a[i][j], ks[j], partial)
            point = components.axpy(dt, partial, y)
            ks.append(rhs_components(model, t + tableau.c[i] * dt, point, face_signs))
        increment = components.scale(tableau.b[0], ks[0])
        for j in range(1, stages):
            increment = components.axpy(tableau.b[j], ks[j], increment)
    y_new = components.axpy(dt, increment, y)
    return (*components.normalise(y_new[0:4]), *y_new[4:])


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
    tableau = _TABLEAUS[integrator.method]
    n_steps = integrator.n_steps(horizon_s)
    t_end = t0_s + float(horizon_s)
    locate = integrator.locate_face_crossings and model.has_face_kinks
    tau_floor = 1e-9 * h
    budgeted = not integrator.until_horizon
    if keep_history and not budgeted:
        raise ValueError("keep_history needs the fixed-length scan (Integrator.until_horizon=False)")

    # Fifth-order tableaus need the crossings and the α_max interpolant to second order; RK4
    # keeps the first-order forms (O(h⁴), its own order), which cost no JVP per step.
    second_order = tableau.order >= 5

    def step(carry, k):
        t, y, prev, best, counts = carry
        e, e_dot = flow_direction_and_rate_components_B(model, y)
        remaining_time = jnp.maximum(t_end - t, 0.0)
        if budgeted:
            # never fall behind: the remaining iterations at full steps must reach the horizon
            iterations_left = jnp.maximum(n_steps - k - 1, 0)
            must_cover = jnp.maximum(remaining_time - iterations_left * h, 0.0)
        else:
            must_cover = 0.0

        def step_length(tau_first):
            return jnp.clip(jnp.minimum(tau_first, h), must_cover, jnp.minimum(h, remaining_time))

        if locate:
            tau_first = _first_crossing(e, e_dot, None, tau_floor)
            dt = step_length(tau_first)
            # the signs of |ê_i| over the step: those at its middle (a face that has just been
            # landed on, |ê_i| ≈ 0, takes the sign it moves to)
            face_signs = components.stack(
                tuple(
                    jnp.where(e_i + 0.5 * dt * e_dot_i < 0.0, -1.0, 1.0) for e_i, e_dot_i in zip(e, e_dot, strict=True)
                )
            )
        else:
            dt = jnp.minimum(h, remaining_time)
            face_signs = None
        k1 = rhs_components(model, t, y, face_signs)  # shares its terms with ê, dê/dt
        e_ddot = _flow_acceleration(model, y, k1) if second_order else (jnp.zeros_like(e[0]),) * 3
        # running minimum of cos α on the previous step (Hermite between step points)
        c_min, t_min = _hermite_minimum(*prev, t, e[0], e_dot[0], e_ddot[0], second_order)
        better = c_min < best[0]
        best = (jnp.where(better, c_min, best[0]), jnp.where(better, t_min, best[1]))

        if locate and second_order:
            # the step ends within O(h³) of the crossing (the signs above hold up to it)
            tau_first = _first_crossing(e, e_dot, e_ddot, tau_floor)
            dt = step_length(tau_first)
        if locate:
            shortened = (tau_first < h) & (tau_first <= remaining_time)
            located = shortened & (tau_first >= must_cover)
            counts = (counts[0] + located, counts[1] + (shortened & ~located))
        y_new = rk_step(tableau, model, t, y, dt, face_signs, k1)
        carry = (t + dt, y_new, (t, e[0], e_dot[0], e_ddot[0]), best, counts)
        out = (t, components.stack(y), components.stack(k1)) if keep_history else None
        return carry, out

    y0 = components.split(jnp.asarray(y0, dtype=float))
    e0, e_dot0 = flow_direction_and_rate_components_B(model, y0)
    # Every carry starts batched under vmap (a zero that depends on the state): otherwise the
    # loop's batching rule re-traces the body until the batched carries reach a fixed point
    # (measured: that doubled the trace time).
    zero = jnp.where(jnp.isnan(e0[0]), 0.0, 0.0)
    t0 = zero + t0_s
    count = zero.astype(int)
    # the first iteration's interval [t0, t0] has zero length: its d²ê/dt² is never used
    init = (t0, y0, (t0, e0[0], e_dot0[0], zero), (e0[0], t0), (count, count))
    # One iteration more than the steps: the iteration that starts at the horizon takes a
    # zero-length step and only closes the running minimum over the last step (with the
    # k1 of the final state), so no extra right-hand side is compiled outside the loop.
    if budgeted:
        (t, y, prev, best, counts), history = jax.lax.scan(step, init, jnp.arange(n_steps + 1))
    else:
        # a guard against a stalled lane (it would show as final_time_s < horizon and failed)
        max_iterations = 16 * n_steps

        def unfinished(state):
            k, closed, carry = state
            return ~closed & (k < max_iterations)

        def advance(state):
            k, _, carry = state
            closed = t_end - carry[0] <= tau_floor  # this iteration starts at the horizon
            return k + 1, closed, step(carry, k)[0]

        _, _, (t, y, prev, best, counts) = jax.lax.while_loop(unfinished, advance, (count, zero != 0.0, init))
    y = components.stack(y)
    failed = ~jnp.all(jnp.isfinite(y)) | (t_end - t > 1e-6 * h)  # non-finite, or stalled short of T
    result = dict(
        final_state=y,
        final_time_s=t,
        alpha_max_rad=jnp.where(failed, jnp.nan, safe_arccos(best[0])),
        min_cos_alpha=jnp.where(failed, jnp.nan, best[0]),
        alpha_max_time_s=jnp.where(failed, jnp.nan, best[1]),
        crossings=counts[0],
        unlocated_crossings=counts[1],
        failed=failed,
    )
    if keep_history:
        ts, ys, ks = history
        result.update(history_t_s=ts, history_state=ys, history_rate=ks)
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
