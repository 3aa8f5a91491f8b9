"""Magnetic detumbling: the B-dot closed loop of ``docs/models.md#magnetic-control``, integrated as a hybrid system.

The controller is discrete (measure → compute → control with a held dipole → delay, the
cyclogram of :class:`aerostab.control.Cyclogram`), the rotation fast (up to 90 °/s): every phase
is stepped by fixed-step classic RK4 — the tableau of :func:`aerostab.simulate.simulate` — with
steps aligned to the magnetometer samples, in a ``lax.scan`` over control cycles, so a run is
jit-, vmap- and reverse-mode-differentiable with respect to the gain and the interval lengths.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab import components
from aerostab.checks import concrete_or_none
from aerostab.control.bdot import BdotController, Cyclogram
from aerostab.control.defaults import DEFAULT_DETUMBLING_MAX_STEP_S
from aerostab.control.magnetometer import Magnetometer
from aerostab.dynamics import (
    AttitudeModel,
    environment_at_components,
    flow_direction_and_rate_components_B,
    rhs_components,
)
from aerostab.environment.field_table import FieldTable
from aerostab.environment.orbit import Environment, FieldTaylorExpansion, field_taylor_expansion
from aerostab.rotations import safe_arccos
from aerostab.simulate import RK4_TABLEAU, rk_step
from aerostab.torques.magnetic import CoilTorque


class DetumblingSteps(eqx.Module):
    """RK4 steps of each phase of a control cycle (static: they fix the scan lengths).

    The step of a phase is its length divided by its count, so the interval lengths stay
    differentiable leaves; a count of ``None`` is resolved from the concrete interval length as
    ``ceil(Δ/max_step_s)`` (give the counts explicitly when the intervals are traced, e.g. under
    ``grad`` with respect to them).

    Attributes:
        measure: RK4 steps per magnetometer sample interval (the steps are aligned with the
            samples, which are taken at step starts); default 1.
        compute, control, delay: RK4 steps over Δc, Δctr, Δd, or ``None`` (from ``max_step_s``).
        max_step_s: the longest step [s] when a count is ``None``.

    The defaults (one step per 0.01 s sample interval, at most 0.05 s elsewhere: e.g. (1, 1, 6, 5)
    for Δm = 0.1 s, Δc = 0.05 s, Δctr = 0.3 s, Δd = 0.25 s) come from the step-size study quoted
    in :func:`simulate_detumbling`.
    """

    measure: int = eqx.field(static=True, default=1)
    compute: int | None = eqx.field(static=True, default=None)
    control: int | None = eqx.field(static=True, default=None)
    delay: int | None = eqx.field(static=True, default=None)
    max_step_s: float = eqx.field(static=True, default=DEFAULT_DETUMBLING_MAX_STEP_S)

    def __check_init__(self):
        for name in ("measure", "compute", "control", "delay"):
            value = getattr(self, name)
            if value is None and name != "measure":
                continue
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"DetumblingSteps.{name} must be a positive integer (RK4 steps), got {value!r}")
        if not (isinstance(self.max_step_s, int | float) and math.isfinite(self.max_step_s) and self.max_step_s > 0):
            raise ValueError(f"DetumblingSteps.max_step_s must be a positive number [s], got {self.max_step_s!r}")

    def counts(self, cyclogram) -> tuple[int, int, int, int]:
        """``(measure, compute, control, delay)`` step counts for ``cyclogram`` (Nones resolved from
        its concrete interval lengths, or its ``nominal_lengths_s`` when they are traced)."""
        lengths = _cyclogram_lengths_s(cyclogram)
        resolved = [int(self.measure)]
        for index, name in ((1, "compute"), (2, "control"), (3, "delay")):
            value = getattr(self, name)
            if value is None:
                if lengths is None:
                    raise ValueError(
                        f"DetumblingSteps.{name} is None but the cyclogram's interval lengths are traced and "
                        f"were not concrete at its construction: give the number of RK4 steps explicitly, "
                        f"e.g. DetumblingSteps({name}=8)"
                    )
                value = max(1, math.ceil(lengths[index] / self.max_step_s - 1e-9))
            resolved.append(int(value))
        return tuple(resolved)


def _cyclogram_lengths_s(cyclogram):
    """``(Δm, Δc, Δctr, Δd)`` [s] as floats: the concrete leaves, else the nominal values recorded at
    construction (:attr:`aerostab.control.Cyclogram.nominal_lengths_s`), else ``None``."""
    leaves = [
        concrete_or_none(x)
        for x in (cyclogram.dt_measure_s, cyclogram.dt_compute_s, cyclogram.dt_control_s, cyclogram.dt_delay_s)
    ]
    if all(x is not None for x in leaves):
        return tuple(float(x) for x in leaves)
    return cyclogram.nominal_lengths_s


class DetumblingResult(eqx.Module):
    """What :func:`simulate_detumbling` returns: records at cycle starts, then the final state.

    Leading axis = records (under ``vmap`` a realisation axis in front). Record ``j < n − 1`` is
    the state at the start of cycle ``j·record_every_cycles``; the last record is the final
    state (at ``min(horizon, n_cycles·T)``).

    Attributes:
        time_s: (n_records,) record times [s].
        omega_B_rad_s: (n_records, 3) body rates relative to inertial space [rad/s].
        rate_deg_s: (n_records,) ``|ω_B|`` [°/s] (inertial).
        kinetic_energy_J: (n_records,) rotational kinetic energy ``½ ωᵀJω`` [J].
        alpha_deg: (n_records,) spatial angle of attack [°].
        dipole_A_m2: (n_records, 3) the coil dipole held in the control interval of the cycle that
            starts at that record [A·m²] (zeros for the final record and for passive runs).
        final_state: (9,) state vector at the end.
        failed: the state became non-finite.
        states: (n_records, 9) state vectors at the records (only with ``record_states=True``).
    """

    time_s: jnp.ndarray
    omega_B_rad_s: jnp.ndarray
    rate_deg_s: jnp.ndarray
    kinetic_energy_J: jnp.ndarray
    alpha_deg: jnp.ndarray
    dipole_A_m2: jnp.ndarray
    final_state: jnp.ndarray
    failed: jnp.ndarray
    states: jnp.ndarray | None = None


#: Longest time [s] over which :func:`simulate_detumbling` uses one Taylor expansion of the field
#: (renewed at every cycle start and, within longer cycles, after this much nominal time).
FIELD_EXPANSION_INTERVAL_S = 1.0


def _nominal_step_starts(lengths, n_samples, counts):
    """Start times within the cycle [s] of the RK4 steps of :func:`simulate_detumbling` (floats)."""
    dt_measure, dt_compute, dt_control, dt_delay = lengths
    measure_sub, compute_sub, control_sub, delay_sub = counts
    spacing = dt_measure / (n_samples - 1)
    starts = [spacing * (i + j / measure_sub) for i in range(n_samples - 1) for j in range(measure_sub)]
    for offset, length, count in (
        (dt_measure, dt_compute, compute_sub),
        (dt_measure + dt_compute, dt_control, control_sub),
        (dt_measure + dt_compute + dt_control, dt_delay, delay_sub),
    ):
        starts.extend(offset + length * j / count for j in range(count))
    return np.asarray(starts)


def _rk4_step(model, t_start, t_end, y, k1=None):
    """One classic RK4 step from ``t_start`` to ``t_end`` (state as a tuple of 9 components)."""
    if k1 is None:
        k1 = rhs_components(model, t_start, y)
    return rk_step(RK4_TABLEAU, model, t_start, y, t_end - t_start, None, k1)


def _with_coils(model: AttitudeModel, dipole_A_m2) -> AttitudeModel:
    """``model`` with the coils' torque ``m × B`` of the held dipole added to its torques."""
    return AttitudeModel(model.spacecraft, model.environment, (*model.torques, CoilTorque(dipole_A_m2)))


def simulate_detumbling(
    model: AttitudeModel,
    y0,
    horizon_s: float,
    *,
    cyclogram: Cyclogram,
    magnetometer: Magnetometer | None = None,
    controller: BdotController | None = None,
    key=None,
    steps: DetumblingSteps = DetumblingSteps(),
    record_every_cycles: int = 1,
    n_cycles: int | None = None,
    record_states: bool = False,
    field_per_stage: bool = False,
) -> DetumblingResult:
    r"""Integrate the B-dot closed loop from ``y0`` over ``[0, horizon_s]``.

    **The hybrid system.** The controller is discrete; the cyclogram repeats from t = 0 with
    period ``T = Δm + Δc + Δctr + Δd``. In cycle k (start ``c = kT``):

    1. *measure* ``[c, c + Δm]``: the coils are off; the magnetometer reads the field at the n
       sample times ``c + τ_i``, ``τ_i = i Δm/(n − 1)`` (:class:`aerostab.control.Cyclogram`),
       each reading ``B̃_i = magnetometer(B_B(τ_i) + κ m_{k−1} e^{−(τ_i + Δd)/τ_d})`` — the
       residual of the previous cycle's dipole, switched off ``τ_i + Δd`` before
       (:meth:`aerostab.control.Magnetometer.coil_field_residual`; none in cycle 0). The RK4
       steps are aligned with the samples (``steps.measure`` steps per sample interval).
    2. *compute* ``Δc``: coils off; ``Ḃ = Σ w_i B̃_i`` (the LSQ-quadratic derivative at the last
       sample, :func:`aerostab.control.lsq_quadratic_derivative_weights`) and the dipole
       ``m_k = controller.dipole_A_m2(Ḃ)`` (``−kḂ`` (24), saturated per axis).
    3. *control* ``Δctr``: the coils hold ``m_k``; torque ``m_k × B`` (:class:`CoilTorque`) on top
       of ``model.torques`` (aerodynamics, gravity gradient, rods — ``HysteresisTorque`` —, a
       residual dipole, …).
    4. *delay* ``Δd``: coils off while their field decays.

    Every phase is integrated by fixed-step classic RK4 (the tableau of :func:`simulate`), its
    step the phase length over its count (:class:`DetumblingSteps`), so that the interval lengths
    are differentiable. The loop is a ``lax.scan`` over groups of ``record_every_cycles`` cycles
    (one record per group), each a ``lax.scan`` over a table of the group's RK4 steps (start and
    end in the cycle, the sample taken at the step's start and its LSQ weight, coils on/off):
    a fixed number of iterations, hence jit-, vmap- and reverse-mode-differentiable; the sensor
    model and the B-dot law run under a ``lax.cond`` on the step's (unbatched) flag, so only on
    the steps that need them. Times are clipped at ``t_stop = min(horizon_s, n_cycles·T)``, so
    every lane ends there even when T is traced (a vmapped sweep over Δctr); cycles past it are
    empty (their records repeat the final time). The field is used through its Taylor expansion
    in time renewed at each cycle start (``field_per_stage`` below).

    **Noise.** ``key`` given: cycle k draws the standard normal noise of its n samples at once,
    ``normal(fold_in(key, k), (n, 3))`` (row i for sample i; one counter-mode call per cycle instead
    of one per sample: the sensor noise had cost 60 % of the loop, ``benchmarks/detumbling.py``)
    (pass ``aerostab.montecarlo.dispersions.realisation_key(seed, "sensor_noise", i)`` per
    realisation). ``key=None``: the sensor is ``magnetometer.ideal()`` (no noise, bias or
    quantisation; range clipping and coil residuals kept) — what gradient runs use.

    **Face crossings** of the aerodynamic torque are stepped across (the face signs are the
    actual ones at every stage), unlike :func:`simulate`, which lands on them: at detumbling
    rates the aerodynamic torque (≲ 1e-7 N·m) is one to two orders below the coils' (≈ 3e-6 N·m),
    and the kinks it leaves in the right-hand side cost nothing measurable (below).

    **Step-size study** (``samsat-qb50``, 400 km, tilted dipole, gravity gradient, B-dot
    saturated at 0.1 A·m² per axis, 90 °/s, Δm = 0.1 s, Δc = 0.05 s, Δctr = 0.3 s, Δd = 0.25 s;
    ``tests/unit/test_detumbling.py::test_step_size_study_fourth_order``): after 20 cycles (14 s)
    the final state's error with step counts (1, 1, 3, 3)·s — steps of 0.01/0.05/0.1/0.083 s
    at s = 1 — is 1.4e-6 (quaternion) and 3.6e-8 rad/s (ω) at s = 1, 8.9e-8 and 2.3e-9 at s = 2,
    5.2e-9 and 1.4e-10 at s = 4: order 4.00, 4.00. With the aerodynamic torque added (its face
    kinks stepped across) the same differences are 1.34e-6, 8.3e-8, 5.6e-9 (order 4.01, 3.89):
    the kinks change ω by ~5e-10 rad/s at s = 4 and nothing at the coarser steps. The defaults
    (:class:`DetumblingSteps`: one step per 0.01 s sample, at most 0.05 s elsewhere) give, over
    100 cycles (70 s) at 90 °/s against 4× finer steps, 7e-7 in the quaternion and 2.6e-8 rad/s
    in ω — 2e-6 of the rate change the coils make meanwhile (0.66 °/s) — and over the wrong
    cyclogram (Δm = 3 s, Δctr = 5 s, 8 cycles at 50 °/s) 3e-8 and 6e-9 rad/s. Torque-free at
    90 °/s, T and |H| drift by 5.4e-12 of their value per second (9e-8 over three orbits).

    Args:
        model: spacecraft, environment (with a ``magnetic_field`` when there are coils or
            magnetic torques) and torques.
        y0: initial state (9,) (:func:`aerostab.dynamics.initial_state`).
        horizon_s: end time [s] (static).
        cyclogram: the control cycle; without a controller it only sets the record interval (its
            period) and the step grid.
        magnetometer: the sensor (default :class:`aerostab.control.Magnetometer`); its sample
            interval must not exceed the cyclogram's sample spacing.
        controller: :class:`aerostab.control.BdotController`, or ``None``: no coils (passive, e.g.
            rods only).
        key: ``jax.random`` key of the sensor noise, or ``None`` (noise off).
        steps: RK4 step counts per phase.
        record_every_cycles: one record every this many cycles (static).
        n_cycles: cycles to run (static); default ``ceil(horizon_s/T)`` from the concrete period
            (or the cyclogram's ``nominal_lengths_s`` when its leaves are traced, e.g. as a jit
            argument) — give it when the intervals were traced from the start (grad with respect
            to them).
        record_states: also return the full state vectors at the records.
        field_per_stage: evaluate the field model at every Runge–Kutta stage. By default
            (``False``) it is evaluated at each cycle start (and every
            :data:`FIELD_EXPANSION_INTERVAL_S` = 1 s within longer cycles) as its quadratic Taylor
            expansion in time along the orbit (:class:`aerostab.environment.orbit.FieldTaylorExpansion`;
            relative error ~(2ω_orb·1 s)³/6 ≈ 2e-9), which makes IGRF runs as fast as dipole runs
            (IGRF evaluated at every stage is ~10× slower). Measured against ``True``: 1e-11 rad/s
            in ω after 100 cycles at 90 °/s (0.7 s cycles), 6e-11 rad/s after 8 wrong cycles
            (8.35 s) at 50 °/s. The expansion's coefficients are constants for autodiff (the
            time derivative reaches B through τ = t − t0, exactly to O(τ³)), so gradients with
            respect to the field model's or the orbit's own parameters need ``True``; those with
            respect to the spacecraft, controller and cyclogram are unaffected. A field that is a
            :class:`aerostab.environment.field_table.FieldTable` (the field along a circular orbit,
            tabulated once per study: what the detumbling study kinds use) is evaluated at every
            stage, as it costs a cubic in time.

    Returns:
        :class:`DetumblingResult`.
    """
    horizon = float(horizon_s)
    if not (math.isfinite(horizon) and horizon > 0.0):
        raise ValueError(f"simulate_detumbling: horizon_s must be a positive number, got {horizon_s!r}")
    record_every = int(record_every_cycles)
    if record_every < 1 or record_every != record_every_cycles:
        raise ValueError(f"record_every_cycles must be a positive integer, got {record_every_cycles!r}")
    if controller is not None and model.environment.magnetic_field is None:
        raise ValueError(
            "simulate_detumbling: a B-dot controller needs a geomagnetic field: "
            "Environment(orbit, atmosphere, magnetic_field=...)"
        )
    if magnetometer is None:
        magnetometer = Magnetometer()
    if key is None:
        magnetometer = magnetometer.ideal()
    n_samples = cyclogram.n_samples
    measure_length = concrete_or_none(cyclogram.dt_measure_s)
    if (
        controller is not None
        and measure_length is not None
        and measure_length / (n_samples - 1) < magnetometer.sample_interval_s * (1.0 - 1e-9)
    ):
        raise ValueError(
            f"simulate_detumbling: the cyclogram samples every {float(measure_length) / (n_samples - 1)} s, faster "
            f"than the magnetometer's sample interval {magnetometer.sample_interval_s} s"
        )
    if n_cycles is None:
        lengths = _cyclogram_lengths_s(cyclogram)
        if lengths is None:
            raise ValueError(
                "simulate_detumbling: the cyclogram's intervals are traced (e.g. under grad) and were not concrete "
                "at its construction, so the number of cycles is unknown: pass n_cycles=..."
            )
        n_cycles = max(1, math.ceil(horizon / sum(lengths) - 1e-9))
    n_cycles = int(n_cycles)
    if n_cycles < 1:
        raise ValueError(f"simulate_detumbling: n_cycles must be positive, got {n_cycles}")
    measure_sub, compute_sub, control_sub, delay_sub = steps.counts(cyclogram)
    n_groups = math.ceil(n_cycles / record_every)

    dt_measure, dt_compute = cyclogram.dt_measure_s, cyclogram.dt_compute_s
    dt_control, dt_delay = cyclogram.dt_control_s, cyclogram.dt_delay_s
    period = cyclogram.period_s
    t_stop = jnp.minimum(horizon, n_cycles * period)
    sample_spacing = dt_measure / (n_samples - 1)
    active = controller is not None
    weights = cyclogram.derivative_weights() if active else None

    def clipped(t):
        return jnp.minimum(t, t_stop)

    # One table of RK4 steps per cycle (static flags, differentiable offsets): start and end within
    # the cycle, the magnetometer sample taken at the step's start (−1: none) and its LSQ weight,
    # coils on or off, and whether the step's sample closes the measurement (the dipole is set).
    starts, ends, sample_index, coils_on = [], [], [], []
    for i in range(n_samples - 1):
        fractions = i + np.arange(measure_sub + 1, dtype=float) / measure_sub
        starts.append(sample_spacing * fractions[:-1])
        ends.append(sample_spacing * fractions[1:])
        sample_index.append(np.where(np.arange(measure_sub) == 0, i, -1))
        coils_on.append(np.zeros(measure_sub))
    for offset, length, count, on in (
        (dt_measure, dt_compute, compute_sub, 0.0),
        (dt_measure + dt_compute, dt_control, control_sub, 1.0),
        (dt_measure + dt_compute + dt_control, dt_delay, delay_sub, 0.0),
    ):
        edges = offset + length * (np.arange(count + 1, dtype=float) / count)
        starts.append(edges[:-1])
        ends.append(edges[1:])
        sample_index.append(np.full(count, -1))
        coils_on.append(np.full(count, on))
    sample_index[n_samples - 1][0] = n_samples - 1  # the last sample, at the end of the measurement
    sample_index = np.concatenate(sample_index)
    closes_measurement = sample_index == n_samples - 1
    if active:
        step_weights = jnp.where(jnp.asarray(sample_index >= 0), weights[np.maximum(sample_index, 0)], 0.0)
    else:
        step_weights = jnp.zeros(sample_index.size)
    # the field's Taylor expansion is renewed at each cycle start and then whenever the nominal
    # time since the last renewal reaches FIELD_EXPANSION_INTERVAL_S (long cycles)
    renews_expansion = np.zeros(sample_index.size, dtype=bool)
    renews_expansion[0] = True
    nominal = _cyclogram_lengths_s(cyclogram)
    if nominal is not None:
        nominal_starts = _nominal_step_starts(nominal, n_samples, (measure_sub, compute_sub, control_sub, delay_sub))
        last = 0.0
        for k, offset in enumerate(nominal_starts):
            if offset - last >= FIELD_EXPANSION_INTERVAL_S * (1.0 - 1e-9):
                renews_expansion[k], last = True, offset
    # a group of record_every cycles is one scan over its steps (a flat loop nests fewer scans:
    # reverse-mode tracing grows quickly with the nesting depth)
    steps_per_cycle = sample_index.size
    cycle_in_group = np.repeat(np.arange(record_every), steps_per_cycle)
    step_table = (
        jnp.tile(jnp.concatenate(starts), record_every),
        jnp.tile(jnp.concatenate(ends), record_every),
        jnp.asarray(np.tile(sample_index, record_every)),
        jnp.tile(step_weights, record_every),
        jnp.asarray(np.tile(np.concatenate(coils_on), record_every)),
        jnp.asarray(np.tile(closes_measurement, record_every)),
        jnp.asarray(np.tile(np.arange(steps_per_cycle) == 0, record_every)),  # a cycle starts
        jnp.asarray(cycle_in_group),
        jnp.asarray(np.tile(closes_measurement, record_every) & (cycle_in_group == 0)),  # the recorded dipole
        jnp.asarray(np.tile(renews_expansion, record_every)),
    )

    environment = model.environment
    # a tabulated field (FieldTable) is already cheap at every stage: it needs no expansion
    expand_field = (
        environment.magnetic_field is not None
        and not field_per_stage
        and not isinstance(environment.magnetic_field, FieldTable)
    )

    def expansion_at(t, y):
        """Coefficients (t0, b0, b1, b2) of the field's Taylor expansion along the orbit about t."""
        altitude = y[7] if environment.orbit.decay else environment.orbit.altitude_m
        expansion = field_taylor_expansion(environment, t, altitude, y[8])
        return expansion.t0_s, expansion.b0_N, expansion.b1_N, expansion.b2_N

    def with_expansion(coefficients) -> AttitudeModel:
        field = FieldTaylorExpansion(
            *coefficients,
            environment.magnetic_field.gmst_at_epoch_rad,
            environment.magnetic_field.earth_rotation_rate_rad_s,
            environment.magnetic_field.epoch_year,
        )
        held = Environment(environment.orbit, environment.atmosphere, field)
        return AttitudeModel(model.spacecraft, held, model.torques)

    def group(carry, group_index):
        y_start, previous_dipole = carry
        zero = jnp.where(jnp.isnan(y_start[0]), 0.0, 0.0)  # batched like the state (see simulate)

        def step(carry, inputs):
            y, derivative, dipole, recorded_dipole, expansion, draws = carry
            step_start, step_end, index, weight, on, closes, starts_cycle, cycle_offset, records, renews = inputs
            cycle_index = group_index * record_every + cycle_offset
            cycle_start = cycle_index * period
            t = clipped(cycle_start + step_start)
            phase_model = model
            if expand_field:
                # the coefficients are constants for autodiff: the expansion of B along the orbit
                # hardly depends on its expansion point (by O(τ³)), and d/dt reaches B through τ
                held = jax.lax.stop_gradient((t, y))
                expansion = jax.lax.cond(renews, lambda _: expansion_at(*held), lambda _: expansion, None)
                phase_model = with_expansion(expansion)
            if active:
                # the sample's field is the one k1 evaluates (XLA computes it once); a cond on the
                # step's (unbatched) flag keeps the sensor model off the steps without a sample
                field_B = environment_at_components(phase_model, y, None, t)[1].field_B
                derivative = jnp.where(starts_cycle, 0.0, derivative)

                if key is not None:
                    # the cycle's noise in one draw (one counter-mode call, not one per sample)
                    draws = jax.lax.cond(
                        starts_cycle,
                        lambda _: jax.random.normal(jax.random.fold_in(key, cycle_index), (n_samples, 3)),
                        lambda _: draws,
                        None,
                    )

                def read(derivative):
                    tau = sample_spacing * index
                    residual = magnetometer.coil_field_residual(tau + dt_delay, dipole)
                    reading = magnetometer.measure_drawn(None if key is None else draws[index], field_B, residual)
                    return derivative + weight * reading

                derivative = jax.lax.cond(index >= 0, read, lambda derivative: derivative, derivative)
                dipole = jax.lax.cond(closes, lambda d: controller.dipole_A_m2(d), lambda _: dipole, derivative)
                recorded_dipole = jnp.where(records, dipole, recorded_dipole)
                step_model = _with_coils(phase_model, on * dipole)
            else:
                step_model = phase_model
            y = _rk4_step(step_model, t, clipped(cycle_start + step_end), y)
            return (y, derivative, dipole, recorded_dipole, expansion, draws), None

        empty = jnp.zeros(3) + zero
        no_expansion = (zero, empty, empty, empty) if expand_field else None
        no_draws = jnp.zeros((n_samples, 3)) + zero if active and key is not None else None
        (y_end, _, dipole, recorded_dipole, _, _), _ = jax.lax.scan(
            step, (y_start, empty, previous_dipole, empty, no_expansion, no_draws), step_table
        )
        return (y_end, dipole), (group_index * record_every * period, y_start, recorded_dipole)

    y0 = components.split(jnp.asarray(y0, dtype=float))
    zero = jnp.where(jnp.isnan(y0[0]), 0.0, 0.0)
    (y_final, _), (record_starts, record_ys, record_dipoles) = jax.lax.scan(
        group, (y0, jnp.zeros(3) + zero), jnp.arange(n_groups)
    )
    y_final = components.stack(y_final)
    record_states_array = jnp.concatenate([jnp.stack(record_ys, axis=-1), y_final[None]], axis=0)
    times = jnp.concatenate([clipped(record_starts), t_stop[None]])
    dipoles = jnp.concatenate([record_dipoles, jnp.zeros((1, 3))], axis=0)
    omega = record_states_array[:, 4:7]
    inertia = components.matrix_rows(model.spacecraft.inertia_kg_m2)
    omega_c = components.split(omega.T)
    kinetic = 0.5 * components.dot(omega_c, components.matvec(inertia, omega_c))
    flow, _ = flow_direction_and_rate_components_B(model, components.split(record_states_array.T))
    return DetumblingResult(
        time_s=times,
        omega_B_rad_s=omega,
        rate_deg_s=jnp.degrees(jnp.sqrt(components.dot(omega_c, omega_c))),
        kinetic_energy_J=kinetic,
        alpha_deg=jnp.degrees(safe_arccos(flow[0])),
        dipole_A_m2=dipoles,
        final_state=y_final,
        failed=~jnp.all(jnp.isfinite(y_final)),
        states=record_states_array if record_states else None,
    )
