r"""The B-dot cyclogram found by optimisation: (Δm, Δctr, gain) that minimise a smooth estimate of the
damping time, with gradients through the closed loop (``docs/cyclogram-synthesis.md``; the law (24), (25)
and the cyclogram of ``docs/models.md#magnetic-control``).

**Objective: the damping time from decelerations.** The damping time from ω0 to the threshold ω_th is
``t_d = ∫_{ω_th}^{ω0} dω / a(ω)``, with ``a(ω) = −d|ω|/dt`` the mean deceleration that the loop achieves
at the rate ω. The rates from ω_th to ω0 are cut into M geometric bands ``[e_j, e_{j+1}]``,
``e_j = ω_th (ω0/ω_th)^{j/M}``; at each band's geometric mean ω_j, N common-random-number realisations
(random tumble axes from the study's tip-off law, scaled to |ω| = ω_j; random window starts along the
orbit; the sensor noise below) run the full closed loop (:func:`aerostab.detumbling.simulate_detumbling`)
over a window ``W_j = min(W, 8 turns of the tumble at ω_j)`` (``window_turns``), and

    a_j = (2/W_j²) · mean_i ∫_0^{W_j} (ω_j − |ω_i(t)|) dt      (exact for a constant deceleration),
    t̂_d = Σ_j (e_{j+1} − e_j) / a_j⁺,   a⁺ = (a + sqrt(a² + 4ε²))/2,  ε_j = (e_{j+1} − e_j)/H,

H the verification horizon: ``a⁺ → a`` for ``a ≫ ε``, a band the loop cannot cross (a = 0) costs H, and a
spin-up (a < 0, ``a⁺ ≈ ε²/|a|``) costs ``H·|a|/ε``, linear in how fast it spins up, so that the gradient
still points out of it (a logistic floor ``ε softplus(a/ε)`` made that cost exponential in |a|: measured
from the box's centre at 90 °/s, where the top band spins up, it sent the optimiser further in).

The midpoint rule in geometric bands is exact for a constant deceleration (the saturated
dipole) and for an exponential decay (the unsaturated law, a ∝ ω) up to ``(r−1)/√r`` against ``ln r``
(1.7 % too long for the ratio r ≈ 1.89 of six bands from 2 to 90 °/s).

*Why not the energy after a long time, or ∫|ω|² dt over the whole detumbling.* Measured at 40 °/s
(SamSat-QB50, 16 realisations, the cyclogram (1.5 s, 1 s)): over 3000 s the pathwise derivative of the
mean energy is dominated by the phase of the tumble against the control cycle — the forward-mode
gradient (−0.10, −0.41, −0.065) per (s, s, decade) against central differences of the same mean with
steps 0.1: (0.11, −0.14, −0.058), and a per-realisation spread of 4 per s. Over W = 300 s (64
realisations) the two agree within the sample error: (0.0183, −0.0202, −0.0075) against (0.0186,
−0.0198, −0.0078). Short windows keep the pathwise gradient equal to the gradient of the mean; the
bands carry the long time scale. What decorrelates is the tumble's phase, so the window is capped at a
number of turns: over 300 s at 63 °/s (52 turns) the descent from the best screened point at 90 °/s went
uphill for good (t̂_d 8700 → 220000 s); with 8 turns (46 s) its steps after the first go down the
estimate again (``docs/cyclogram-synthesis.md`` has the runs).

**Variables** (:data:`VARIABLE_KEYS`): Δm [s], Δctr [s] and log10 of the gain k [A·m²·s/T], scaled to
u ∈ [0, 1] by their bounds and minimised by :func:`aerostab.design.bounded.minimise` (optax, bounds held;
the optimiser interface the design search uses too). Δc, Δd, the coil area, the current limit and the
saturation law are the study's.

**The gradient path** (what the objective simulates; the verification runs the hardware loop):

- *Samples.* ``Cyclogram.n_samples`` is static, so the path takes ``n_path = floor(Δm_lo/h) + 1``
  samples at every Δm (h the magnetometer's sample interval, Δm_lo the lower bound): their spacing
  ``Δm/(n_path − 1)`` never falls below h inside the bounds. The hardware takes
  ``n(Δm) = floor(Δm/h) + 1``.
- *Sensor noise* (``noise=True``): on, with fixed draws per realisation (common random numbers), per
  sample ``σ_path(Δm) = sqrt(σ² + q²/12) · f(n(Δm))/f(n_path)``, where ``f(n) = ‖w‖`` is the norm of the
  LSQ-quadratic weights of n samples over a unit span (:func:`aerostab.control.lsq_quadratic_derivative_weights`),
  linearly interpolated in ``n = Δm/h + 1/2``. The estimate ``Ḃ = wᵀB̃`` then carries the hardware's
  noise exactly (``N(0, σ²‖w‖²)`` per axis and cycle) although it uses fewer samples. Noise stays on
  because it is what limits the gain: near the threshold it drives the dipole, and a noise-free path
  would push k to its upper bound.
- *Quantiser.* Replaced by its smooth stand-in, additive noise of variance q²/12 (above; q = 150 nT
  adds (43 nT)² to σ² = (1500 nT)²): the straight-through rounding of the hardware model has a
  piecewise-constant forward value, which a gradient method cannot use.
- *Steps and cycles* (static: one compilation per problem). One RK4 step per path sample, Δc and Δd
  at most :data:`aerostab.control.defaults.DEFAULT_DETUMBLING_MAX_STEP_S` per step, Δctr in
  ``ceil(Δctr_hi/max_step_s)`` steps; ``n_cycles = ceil(W/T_min)`` with ``T_min`` the shortest period
  in the bounds, cycles past W being empty (times clipped).
- *Field.* One :class:`aerostab.environment.field_table.FieldTable` along the orbit for the whole
  horizon; each realisation reads the slice from its window start (and starts at the argument of
  latitude reached then), so the windows sample the field along the orbit and the Earth's rotation.

**Forward mode.** The Jacobian of each realisation's deceleration is three forward-mode tangents
(``jax.jvp``, vmapped over the tangents inside each realisation). Measured on this 2-core CPU (16
realisations, 600 s at 90 °/s): the primal 0.44 s, forward mode per realisation 0.57 s, reverse mode
(``value_and_grad``) 3.8 s with 1.6 GB resident (the scan's residuals grow with the horizon), forward
mode vmapped over tangents outside the lanes 2.8 s. Forward mode costs a fixed multiple of the primal
and no memory beyond it, with three variables.
"""

import dataclasses
import math
import time
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab import compilation
from aerostab.control.bdot import BdotController, Cyclogram
from aerostab.control.defaults import DEFAULT_DETUMBLING_MAX_STEP_S
from aerostab.control.magnetometer import Magnetometer
from aerostab.design.bounded import MinimiserResult, MinimiserSettings, minimise
from aerostab.detumbling import DetumblingSteps, simulate_detumbling
from aerostab.dynamics import initial_state
from aerostab.environment.field_table import DEFAULT_FIELD_TABLE_STEP_S, FieldTable, field_table_along_orbit
from aerostab.montecarlo.dispersions import TipOff, realisation_keys, sample_batch
from aerostab.montecarlo.ensemble import lanes_per_chunk, realisation_mesh, shard_lanes

#: The optimised variables, in order: Δm [s], Δctr [s], log10 k (k in A·m²·s/T).
VARIABLE_KEYS = ("dt_measure_s", "dt_control_s", "log10_gain")


@dataclasses.dataclass(frozen=True)
class SynthesisSettings:
    """What the objective simulates (module notes).

    Attributes:
        bands: M, rate bands from the threshold to ω0.
        realisations: N, common-random-number realisations per band.
        window_s: W, simulated time per realisation [s].
        window_turns: the window of band j is ``min(W, turns·360°/ω_j)``: as many turns of the tumble at every
            rate (``None``: W for every band).
        seed: seed of the tip-off, window-start (``environment`` stream) and sensor-noise draws.
        noise: sensor noise on the gradient path (common random numbers) or off.
        control_step_s: longest RK4 step over the longest Δctr in the bounds [s].
        horizon_s: H, the verification horizon [s] (the floor of the decelerations, and how far along
            the orbit the windows start).
        threshold_deg_s: ω_th, the damping threshold [°/s].
    """

    bands: int = 6
    realisations: int = 32
    window_s: float = 300.0
    window_turns: float | None = 8.0
    seed: int = 0
    noise: bool = True
    control_step_s: float = 0.25
    horizon_s: float = 50000.0
    threshold_deg_s: float = 2.0


def rate_bands(omega0_deg_s: float, threshold_deg_s: float, bands: int) -> tuple[np.ndarray, np.ndarray]:
    """``(edges (M+1,), nodes (M,))`` [°/s]: geometric bands from the threshold to ω0, nodes at their
    geometric means."""
    if not (omega0_deg_s > threshold_deg_s > 0.0) or bands < 1:
        raise ValueError(
            f"rate_bands: need ω0 > threshold > 0 and at least one band, got {omega0_deg_s}, {threshold_deg_s}, {bands}"
        )
    edges = threshold_deg_s * (omega0_deg_s / threshold_deg_s) ** (np.arange(bands + 1) / bands)
    return edges, np.sqrt(edges[:-1] * edges[1:])


def damping_time_estimate(decelerations, edges, horizon_s: float):
    """``(t̂_d [s], ∂t̂_d/∂a_j (M,))`` from the band decelerations a_j [°/s²] (module notes)."""
    a = np.asarray(decelerations, dtype=float)
    widths = np.diff(np.asarray(edges, dtype=float))
    floor = widths / float(horizon_s)
    root = np.sqrt(a * a + 4.0 * floor * floor)
    positive = 0.5 * (a + root)  # a⁺
    slope = 0.5 * (1.0 + a / root)  # d a⁺ / d a
    return float(np.sum(widths / positive)), -widths / positive**2 * slope


def _weight_norms(n_max: int) -> np.ndarray:
    """``f(n) = ‖w‖`` of the LSQ-quadratic derivative weights of n samples over a unit span, n = 0 … n_max
    (entries below 3 are those of n = 3)."""
    norms = []
    for n in range(3, n_max + 1):
        s = np.linspace(0.0, 1.0, n)
        vandermonde = np.stack([np.ones(n), s, s * s], axis=1)
        derivative_at_end = np.array([0.0, 1.0, 2.0])  # d/ds (a0 + a1 s + a2 s²) at s = 1
        # w = V (VᵀV)⁻¹ e, so ‖w‖² = eᵀ (VᵀV)⁻¹ e: the weights of lsq_quadratic_derivative_weights, in closed
        # form (that jitted function would compile once per n)
        norms.append(math.sqrt(derivative_at_end @ np.linalg.solve(vandermonde.T @ vandermonde, derivative_at_end)))
    return np.asarray(norms[:1] * 3 + norms, dtype=float)


class _Path(eqx.Module):
    """The static structure of the gradient path and the arrays every evaluation shares."""

    model: object
    table: FieldTable
    magnetometer: Magnetometer
    controller: BdotController
    weight_norms: jnp.ndarray
    dt_compute_s: float = eqx.field(static=True)
    dt_delay_s: float = eqx.field(static=True)
    n_samples: int = eqx.field(static=True)
    steps: DetumblingSteps = eqx.field(static=True)
    n_cycles: int = eqx.field(static=True)
    window_s: float = eqx.field(static=True)
    window_nodes: int = eqx.field(static=True)
    noise: bool = eqx.field(static=True)

    def deceleration(self, params, y0, table_offset, key, omega_start_deg_s, window_s):
        """One realisation's mean deceleration over its window ``window_s`` ≤ W [°/s²] at ``params = (Δm, Δctr,
        log10 k)`` (the run lasts W; the records after the window do not enter)."""
        dt_measure, dt_control, log10_gain = params[0], params[1], params[2]
        cyclogram = Cyclogram(
            dt_measure,
            self.dt_compute_s,
            dt_control,
            self.dt_delay_s,
            sample_interval_s=self.magnetometer.sample_interval_s,
            n_samples=self.n_samples,
        )
        controller = eqx.tree_at(lambda c: c.gain_A_m2_s_per_T, self.controller, 10.0**log10_gain)
        magnetometer = self.magnetometer
        if self.noise:
            interval = magnetometer.sample_interval_s
            hardware = jnp.interp(dt_measure / interval + 0.5, jnp.arange(self.weight_norms.size), self.weight_norms)
            sigma = jnp.sqrt(magnetometer.noise_std_T**2 + magnetometer.resolution_T**2 / 12.0)
            magnetometer = eqx.tree_at(
                lambda m: m.noise_std_T, magnetometer, sigma * hardware / self.weight_norms[self.n_samples]
            )
        window = FieldTable(
            jax.lax.dynamic_slice_in_dim(self.table.b_N, table_offset, self.window_nodes),
            jax.lax.dynamic_slice_in_dim(self.table.b_rate_N, table_offset, self.window_nodes),
            self.table.gmst_at_epoch_rad,
            self.table.earth_rotation_rate_rad_s,
            self.table.epoch_year,
            step_s=self.table.step_s,
        )
        model = eqx.tree_at(lambda m: m.environment.magnetic_field, self.model, window)
        run = simulate_detumbling(
            model,
            y0,
            self.window_s,
            cyclogram=cyclogram,
            magnetometer=magnetometer,
            controller=controller,
            key=key if self.noise else None,
            steps=self.steps,
            n_cycles=self.n_cycles,
        )
        lost = omega_start_deg_s - run.rate_deg_s
        area = jnp.sum(0.5 * (lost[1:] + lost[:-1]) * jnp.diff(jnp.minimum(run.time_s, window_s)))
        return 2.0 * area / window_s**2


def _lanes_value_and_jacobian(mesh, path: _Path, params, tangents, y0s, offsets, keys, omegas, windows):
    """Every realisation's deceleration and its directional derivatives along ``tangents`` (k, 3) (forward mode)."""

    def lanes(shared, lane_inputs):
        path, params, tangents = shared

        def one(y0, offset, key, omega, window):
            def value(p):
                return path.deceleration(p, y0, offset, key, omega, window)

            return jax.vmap(lambda tangent: jax.jvp(value, (params,), (tangent,)), out_axes=(None, 0))(tangents)

        return jax.vmap(one)(*lane_inputs)

    return shard_lanes(mesh, (path, params, tangents), (y0s, offsets, keys, omegas, windows), lanes)


#: One compiled program per problem structure; every evaluation of a problem reuses it.
_LANES_VALUE_AND_JACOBIAN = compilation.filter_jit(_lanes_value_and_jacobian)


@dataclasses.dataclass
class Evaluation:
    """The objective at one point: t̂_d [s], its gradient in the variables, the band decelerations [°/s²]."""

    damping_time_s: float
    gradient: np.ndarray
    decelerations_deg_s2: np.ndarray
    deceleration_jacobian: np.ndarray
    wall_time_s: float


class CyclogramProblem:
    """The objective of the module notes for one initial rate, ready to evaluate (built once, compiled once)."""

    def __init__(
        self,
        model,
        magnetometer: Magnetometer,
        controller: BdotController,
        tip_off: TipOff,
        omega0_deg_s: float,
        dt_compute_s: float,
        dt_delay_s: float,
        lower,
        upper,
        settings: SynthesisSettings = SynthesisSettings(),
    ):
        self.settings = settings
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        environment = model.environment
        if environment.magnetic_field is None or environment.orbit.decay:
            raise ValueError("CyclogramProblem: needs a geomagnetic field and a circular orbit without decay")
        interval = float(magnetometer.sample_interval_s)
        n_samples = int(math.floor(self.lower[0] / interval + 1e-9)) + 1
        if n_samples < 3:
            raise ValueError(f"CyclogramProblem: the lower bound of Δm must be at least {2 * interval} s (3 samples)")
        self.edges, self.nodes = rate_bands(float(omega0_deg_s), settings.threshold_deg_s, settings.bands)
        self.omega0_deg_s = float(omega0_deg_s)
        turns = settings.window_turns
        windows = np.full(self.nodes.shape, float(settings.window_s))
        self.windows_s = windows if turns is None else np.minimum(windows, turns * 360.0 / self.nodes)
        fine = DEFAULT_DETUMBLING_MAX_STEP_S
        steps = DetumblingSteps(
            measure=1,
            compute=max(1, math.ceil(dt_compute_s / fine - 1e-9)),
            control=max(1, math.ceil(self.upper[1] / settings.control_step_s - 1e-9)),
            delay=max(1, math.ceil(dt_delay_s / fine - 1e-9)),
        )
        shortest = self.lower[0] + dt_compute_s + self.lower[1] + dt_delay_s
        window = float(settings.window_s)
        table_step = DEFAULT_FIELD_TABLE_STEP_S
        table = field_table_along_orbit(environment, settings.horizon_s + window + 2 * table_step, table_step, 0.0)
        self.path = _Path(
            model=model,
            table=table,
            magnetometer=dataclasses.replace(magnetometer, quantisation="none"),
            controller=controller,
            weight_norms=jnp.asarray(_weight_norms(int(math.floor(self.upper[0] / interval)) + 3)),
            dt_compute_s=float(dt_compute_s),
            dt_delay_s=float(dt_delay_s),
            n_samples=n_samples,
            steps=steps,
            n_cycles=max(1, math.ceil(window / shortest - 1e-9)),
            window_s=window,
            window_nodes=math.ceil(window / table_step) + 3,
            noise=bool(settings.noise),
        )
        self._prepare_lanes(model, tip_off, table_step)

    def _prepare_lanes(self, model, tip_off: TipOff, table_step: float):
        settings = self.settings
        n_lanes = settings.bands * settings.realisations
        indices = jnp.arange(n_lanes)
        alpha0, plane, rates = sample_batch(tip_off, settings.seed, indices)
        omegas = np.repeat(self.nodes, settings.realisations)
        norms = np.linalg.norm(np.asarray(rates), axis=1)
        rates = np.asarray(rates) * (np.deg2rad(omegas) / norms)[:, None]
        # window starts along the orbit, on the table's nodes (the realisation starts where the satellite is then)
        draws = jax.vmap(jax.random.uniform)(realisation_keys(settings.seed, "environment", indices))
        offsets = np.floor(np.asarray(draws) * settings.horizon_s / table_step).astype(np.int64)
        orbit = model.environment.orbit
        latitude = np.asarray(orbit.orbital_rate(orbit.altitude_m)) * offsets * table_step

        def state(alpha, rate, angle, u):
            return initial_state(
                model, alpha, rate, rates_frame=tip_off.frame, plane_angle_rad=angle, argument_of_latitude_rad=u
            )

        y0s = jax.vmap(state)(alpha0, jnp.asarray(rates), plane, jnp.asarray(latitude))
        self.mesh = realisation_mesh()
        width = lanes_per_chunk(n_lanes, int(self.mesh.devices.size))
        padded = np.concatenate([np.arange(n_lanes), np.full(width - n_lanes, n_lanes - 1)])
        self.n_lanes = n_lanes
        self.lanes = (
            jnp.asarray(y0s)[padded],
            jnp.asarray(offsets)[padded],
            realisation_keys(settings.seed, "sensor_noise", indices)[padded],
            jnp.asarray(omegas)[padded],
            jnp.asarray(np.repeat(self.windows_s, settings.realisations))[padded],
        )
        self.evaluations = 0

    @property
    def simulated_seconds_per_evaluation(self) -> float:
        """Realisations × simulated seconds of one evaluation (each runs W; the tangents not counted)."""
        return float(self.n_lanes * self.settings.window_s)

    def evaluate(self, values, free=VARIABLE_KEYS) -> Evaluation:
        """t̂_d and its gradient with respect to the ``free`` variables at ``values = (Δm, Δctr, log10 k)``
        (one forward-mode tangent per free variable)."""
        t_start = time.perf_counter()
        params = jnp.asarray(np.asarray(values, dtype=float))
        tangents = jnp.eye(len(VARIABLE_KEYS))[np.asarray([VARIABLE_KEYS.index(key) for key in free])]
        value, jacobian = _LANES_VALUE_AND_JACOBIAN(self.mesh, self.path, params, tangents, *self.lanes)
        shape = (self.settings.bands, self.settings.realisations)
        value = np.asarray(value)[: self.n_lanes].reshape(shape)
        jacobian = np.asarray(jacobian)[: self.n_lanes].reshape(*shape, len(free))
        decelerations, band_jacobian = value.mean(axis=1), jacobian.mean(axis=1)
        estimate, slopes = damping_time_estimate(decelerations, self.edges, self.settings.horizon_s)
        self.evaluations += 1
        return Evaluation(
            damping_time_s=estimate,
            gradient=slopes @ band_jacobian,
            decelerations_deg_s2=decelerations,
            deceleration_jacobian=band_jacobian,
            wall_time_s=time.perf_counter() - t_start,
        )


def synthesise_cyclogram(
    problem: CyclogramProblem,
    start,
    settings: MinimiserSettings = MinimiserSettings(),
    progress: Callable | None = None,
    free: tuple[str, ...] = VARIABLE_KEYS,
) -> MinimiserResult:
    """The values of the ``free`` variables of least t̂_d within the problem's bounds, from ``start`` (all
    three, ``(Δm, Δctr, log10 k)``; the others are held at their start values) (module notes)."""
    free = tuple(free)
    if not free or len(set(free)) != len(free) or any(key not in VARIABLE_KEYS for key in free):
        raise ValueError(f"synthesise_cyclogram: free must name distinct variables of {VARIABLE_KEYS}, got {free}")
    index = np.asarray([VARIABLE_KEYS.index(key) for key in free])
    start = np.asarray(start, dtype=float)

    def fun(values):
        full = start.copy()
        full[index] = values
        evaluation = problem.evaluate(full, free)
        return (
            evaluation.damping_time_s,
            evaluation.gradient,
            dict(decelerations_deg_s2=evaluation.decelerations_deg_s2.tolist()),
        )

    return minimise(fun, free, problem.lower[index], problem.upper[index], start[index], settings, progress)
