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

from aerostab import components
from aerostab.checks import concrete_or_none
from aerostab.control.bdot import BdotController, Cyclogram
from aerostab.control.magnetometer import Magnetometer
from aerostab.detumbling_steps import (  # noqa: F401 - DetumblingSteps is re-exported with the loop
    FIELD_EXPANSION_INTERVAL_S,
    CycleStepTable,
    DetumblingSteps,
    cycle_step_table,
    cyclogram_lengths_s,
)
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


def _rk4_step(model, t_start, t_end, y, k1=None):
    """One classic RK4 step from ``t_start`` to ``t_end`` (state as a tuple of 9 components)."""
    if k1 is None:
        k1 = rhs_components(model, t_start, y)
    return rk_step(RK4_TABLEAU, model, t_start, y, t_end - t_start, None, k1)


def with_coils(model: AttitudeModel, dipole_A_m2) -> AttitudeModel:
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
    horizon, record_every, n_cycles, magnetometer = _checked_inputs(
        model, horizon_s, cyclogram, magnetometer, controller, key, record_every_cycles, n_cycles
    )
    counts = steps.counts(cyclogram)
    active = controller is not None
    # a group of record_every cycles is one scan over its steps (a flat loop nests fewer scans:
    # reverse-mode tracing grows quickly with the nesting depth)
    table = cycle_step_table(cyclogram, counts, record_every, cyclogram.derivative_weights() if active else None)
    field = model.environment.magnetic_field
    loop = _ClosedLoop(
        model=model,
        cyclogram=cyclogram,
        magnetometer=magnetometer,
        controller=controller,
        key=key,
        t_stop=jnp.minimum(horizon, n_cycles * cyclogram.period_s),
        record_every=record_every,
        # a tabulated field (FieldTable) is already cheap at every stage: it needs no expansion
        expand_field=field is not None and not field_per_stage and not isinstance(field, FieldTable),
    )
    y0 = components.split(jnp.asarray(y0, dtype=float))
    zero = jnp.where(jnp.isnan(y0[0]), 0.0, 0.0)  # batched like the state (see simulate)
    (y_final, _), (record_starts, record_ys, record_dipoles) = jax.lax.scan(
        lambda carry, group_index: loop.group(carry, group_index, table),
        (y0, jnp.zeros(3) + zero),
        jnp.arange(math.ceil(n_cycles / record_every)),
    )
    return _result(model, loop, components.stack(y_final), record_starts, record_ys, record_dipoles, record_states)


def _checked_inputs(model, horizon_s, cyclogram, magnetometer, controller, key, record_every_cycles, n_cycles):
    """``(horizon [s], record_every, n_cycles, magnetometer)`` of :func:`simulate_detumbling`, checked
    (ValueError naming the argument), ``n_cycles`` resolved from the period when ``None``, the
    magnetometer the default one when ``None`` and ideal without a noise key."""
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
        lengths = cyclogram_lengths_s(cyclogram)
        if lengths is None:
            raise ValueError(
                "simulate_detumbling: the cyclogram's intervals are traced (e.g. under grad) and were not concrete "
                "at its construction, so the number of cycles is unknown: pass n_cycles=..."
            )
        n_cycles = max(1, math.ceil(horizon / sum(lengths) - 1e-9))
    n_cycles = int(n_cycles)
    if n_cycles < 1:
        raise ValueError(f"simulate_detumbling: n_cycles must be positive, got {n_cycles}")
    return horizon, record_every, n_cycles, magnetometer


class _ClosedLoop(eqx.Module):
    """What every step of :func:`simulate_detumbling`'s scan needs besides its row of the step table.

    ``t_stop`` clips every time (cycles past it are empty); ``expand_field``: the field is used
    through its Taylor expansion in time, renewed where the table says.
    """

    model: AttitudeModel
    cyclogram: Cyclogram
    magnetometer: Magnetometer
    controller: BdotController | None
    key: jnp.ndarray | None
    t_stop: jnp.ndarray
    record_every: int = eqx.field(static=True)
    expand_field: bool = eqx.field(static=True)

    def clipped(self, t):
        return jnp.minimum(t, self.t_stop)

    def expansion_at(self, t, y):
        """Coefficients (t0, b0, b1, b2) of the field's Taylor expansion along the orbit about t."""
        environment = self.model.environment
        altitude = y[7] if environment.orbit.decay else environment.orbit.altitude_m
        expansion = field_taylor_expansion(environment, t, altitude, y[8])
        return expansion.t0_s, expansion.b0_N, expansion.b1_N, expansion.b2_N

    def with_expansion(self, coefficients) -> AttitudeModel:
        """The model with its field replaced by the expansion of ``coefficients``."""
        environment = self.model.environment
        field = environment.magnetic_field
        expanded = FieldTaylorExpansion(
            *coefficients, field.gmst_at_epoch_rad, field.earth_rotation_rate_rad_s, field.epoch_year
        )
        held = Environment(environment.orbit, environment.atmosphere, expanded)
        return AttitudeModel(self.model.spacecraft, held, self.model.torques)

    def step(self, carry, row: CycleStepTable, group_index):
        """One RK4 step of the table (with the sample, the B-dot law and the coils it calls for)."""
        y, derivative, dipole, recorded_dipole, expansion, draws = carry
        cyclogram, magnetometer, key = self.cyclogram, self.magnetometer, self.key
        cycle_index = group_index * self.record_every + row.cycle_in_group
        cycle_start = cycle_index * cyclogram.period_s
        t = self.clipped(cycle_start + row.start_s)
        phase_model = self.model
        if self.expand_field:
            # the coefficients are constants for autodiff: the expansion of B along the orbit
            # hardly depends on its expansion point (by O(τ³)), and d/dt reaches B through τ
            held = jax.lax.stop_gradient((t, y))
            expansion = jax.lax.cond(
                row.renews_expansion, lambda _: self.expansion_at(*held), lambda _: expansion, None
            )
            phase_model = self.with_expansion(expansion)
        if self.controller is not None:
            # the sample's field is the one k1 evaluates (XLA computes it once); a cond on the
            # step's (unbatched) flag keeps the sensor model off the steps without a sample
            field_B = environment_at_components(phase_model, y, None, t)[1].field_B
            derivative = jnp.where(row.starts_cycle, 0.0, derivative)
            if key is not None:
                # the cycle's noise in one draw (one counter-mode call, not one per sample)
                draws = jax.lax.cond(
                    row.starts_cycle,
                    lambda _: jax.random.normal(jax.random.fold_in(key, cycle_index), (cyclogram.n_samples, 3)),
                    lambda _: draws,
                    None,
                )

            def read(derivative):
                tau = cyclogram.dt_measure_s / (cyclogram.n_samples - 1) * row.sample_index
                residual = magnetometer.coil_field_residual(tau + cyclogram.dt_delay_s, dipole)
                reading = magnetometer.measure_drawn(
                    None if key is None else draws[row.sample_index], field_B, residual
                )
                return derivative + row.sample_weight * reading

            derivative = jax.lax.cond(row.sample_index >= 0, read, lambda derivative: derivative, derivative)
            dipole = jax.lax.cond(
                row.closes_measurement, lambda d: self.controller.dipole_A_m2(d), lambda _: dipole, derivative
            )
            recorded_dipole = jnp.where(row.records_dipole, dipole, recorded_dipole)
            step_model = with_coils(phase_model, row.coils_on * dipole)
        else:
            step_model = phase_model
        y = _rk4_step(step_model, t, self.clipped(cycle_start + row.end_s), y)
        return (y, derivative, dipole, recorded_dipole, expansion, draws), None

    def group(self, carry, group_index, table: CycleStepTable):
        """The ``record_every`` cycles of group ``group_index``: the state at its start is its record."""
        y_start, previous_dipole = carry
        zero = jnp.where(jnp.isnan(y_start[0]), 0.0, 0.0)  # batched like the state (see simulate)
        empty = jnp.zeros(3) + zero
        no_expansion = (zero, empty, empty, empty) if self.expand_field else None
        sampled_noise = self.controller is not None and self.key is not None
        no_draws = jnp.zeros((self.cyclogram.n_samples, 3)) + zero if sampled_noise else None
        (y_end, _, dipole, recorded_dipole, _, _), _ = jax.lax.scan(
            lambda carry, row: self.step(carry, row, group_index),
            (y_start, empty, previous_dipole, empty, no_expansion, no_draws),
            table,
        )
        return (y_end, dipole), (group_index * self.record_every * self.cyclogram.period_s, y_start, recorded_dipole)


def _result(model, loop: _ClosedLoop, y_final, record_starts, record_ys, record_dipoles, record_states: bool):
    """The :class:`DetumblingResult` of the records at the group starts and the final state."""
    record_states_array = jnp.concatenate([jnp.stack(record_ys, axis=-1), y_final[None]], axis=0)
    times = jnp.concatenate([loop.clipped(record_starts), loop.t_stop[None]])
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
