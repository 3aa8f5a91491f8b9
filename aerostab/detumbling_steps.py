"""The RK4 steps of one control cycle of the B-dot loop: their counts per phase and the table the scan runs.

:func:`aerostab.detumbling.simulate_detumbling` integrates every phase of the cyclogram
(:class:`aerostab.control.Cyclogram`: measure, compute, control, delay) by fixed-step RK4. The
counts of steps per phase are static (:class:`DetumblingSteps`); the step lengths are the phase
lengths over those counts, so the interval lengths stay differentiable. :func:`cycle_step_table`
lays out one cycle's steps (a :class:`CycleStepTable`), repeated for a group of cycles.
"""

import math
from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from aerostab.checks import concrete_or_none
from aerostab.control.defaults import DEFAULT_DETUMBLING_MAX_STEP_S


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
        lengths = cyclogram_lengths_s(cyclogram)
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


def cyclogram_lengths_s(cyclogram):
    """``(Δm, Δc, Δctr, Δd)`` [s] as floats: the concrete leaves, else the nominal values recorded at
    construction (:attr:`aerostab.control.Cyclogram.nominal_lengths_s`), else ``None``."""
    leaves = [
        concrete_or_none(x)
        for x in (cyclogram.dt_measure_s, cyclogram.dt_compute_s, cyclogram.dt_control_s, cyclogram.dt_delay_s)
    ]
    if all(x is not None for x in leaves):
        return tuple(float(x) for x in leaves)
    return cyclogram.nominal_lengths_s


#: Longest time [s] over which :func:`simulate_detumbling` uses one Taylor expansion of the field
#: (renewed at every cycle start and, within longer cycles, after this much nominal time).
FIELD_EXPANSION_INTERVAL_S = 1.0


def nominal_step_starts(lengths, n_samples, counts):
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


class CycleStepTable(NamedTuple):
    """The RK4 steps of a group of control cycles, one row per step (what the scan iterates over).

    Static flags are numpy, offsets are differentiable in the interval lengths.

    Attributes:
        start_s, end_s: the step's start and end, from the start of its cycle [s].
        sample_index: the magnetometer sample taken at the step's start (−1: none).
        sample_weight: its weight in the LSQ-quadratic derivative (0 where no sample).
        coils_on: 1 where the coils hold the dipole (the control interval), else 0.
        closes_measurement: the step's sample is the last one: the dipole is set.
        starts_cycle: the first step of a cycle (the cycle's noise is drawn, Ḃ restarts).
        cycle_in_group: the cycle's index within the group.
        records_dipole: the dipole set here is the group's recorded one (its first cycle).
        renews_expansion: the field's Taylor expansion is renewed at the step's start.
    """

    start_s: jnp.ndarray
    end_s: jnp.ndarray
    sample_index: jnp.ndarray
    sample_weight: jnp.ndarray
    coils_on: jnp.ndarray
    closes_measurement: jnp.ndarray
    starts_cycle: jnp.ndarray
    cycle_in_group: jnp.ndarray
    records_dipole: jnp.ndarray
    renews_expansion: jnp.ndarray


def cycle_step_table(cyclogram, counts, cycles: int, weights=None) -> CycleStepTable:
    """The steps of ``cycles`` consecutive cycles of ``cyclogram`` with ``counts`` =
    ``(measure, compute, control, delay)`` RK4 steps per phase (:meth:`DetumblingSteps.counts`).

    Over Δm the steps are aligned with the ``n`` samples ``τ_i = i Δm/(n − 1)`` (``measure`` steps per
    sample interval, the sample taken at the first one's start; the last sample at the end of the
    measurement, the start of the compute phase); the other phases are cut into equal steps.
    ``weights``: the LSQ weights of the samples (:meth:`aerostab.control.Cyclogram.derivative_weights`),
    or ``None`` (no controller: all zero). The expansion of the field is renewed at each cycle start
    and then whenever the nominal time since the last renewal reaches :data:`FIELD_EXPANSION_INTERVAL_S`.
    """
    n_samples = cyclogram.n_samples
    measure_sub, compute_sub, control_sub, delay_sub = counts
    dt_measure, dt_compute = cyclogram.dt_measure_s, cyclogram.dt_compute_s
    dt_control, dt_delay = cyclogram.dt_control_s, cyclogram.dt_delay_s
    sample_spacing = dt_measure / (n_samples - 1)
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
    if weights is not None:
        step_weights = jnp.where(jnp.asarray(sample_index >= 0), weights[np.maximum(sample_index, 0)], 0.0)
    else:
        step_weights = jnp.zeros(sample_index.size)
    renews_expansion = np.zeros(sample_index.size, dtype=bool)
    renews_expansion[0] = True
    nominal = cyclogram_lengths_s(cyclogram)
    if nominal is not None:
        last = 0.0
        for k, offset in enumerate(nominal_step_starts(nominal, n_samples, counts)):
            if offset - last >= FIELD_EXPANSION_INTERVAL_S * (1.0 - 1e-9):
                renews_expansion[k], last = True, offset
    steps_per_cycle = sample_index.size
    cycle_in_group = np.repeat(np.arange(cycles), steps_per_cycle)
    closes = np.tile(closes_measurement, cycles)
    return CycleStepTable(
        start_s=jnp.tile(jnp.concatenate(starts), cycles),
        end_s=jnp.tile(jnp.concatenate(ends), cycles),
        sample_index=jnp.asarray(np.tile(sample_index, cycles)),
        sample_weight=jnp.tile(step_weights, cycles),
        coils_on=jnp.asarray(np.tile(np.concatenate(coils_on), cycles)),
        closes_measurement=jnp.asarray(closes),
        starts_cycle=jnp.asarray(np.tile(np.arange(steps_per_cycle) == 0, cycles)),
        cycle_in_group=jnp.asarray(cycle_in_group),
        records_dipole=jnp.asarray(closes & (cycle_in_group == 0)),
        renews_expansion=jnp.asarray(np.tile(renews_expansion, cycles)),
    )
