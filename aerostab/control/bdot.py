"""B-dot control building blocks: derivative of B from a least-squares quadratic fit, the B-dot law
with coil-current saturation, and the control cyclogram (``docs/models.md#magnetic-control``).

No integration happens here; the closed loop (sampling the field at the cyclogram's sample
times, holding the dipole over the control interval) is assembled by the simulation layer.

**Derivative of B.** Per axis, the samples ``B_i = B(τ_i)``, i = 1…n, of one measurement
interval are fitted in the least-squares sense by ``B(τ) = a0 + a1 τ + a2 τ²``; the estimate is
the fit's derivative at the last sample, ``Ḃ(τ_n) = a1 + 2 a2 τ_n``. The estimate is
linear in the samples, ``Ḃ = Σ_i w_i B_i = wᵀB``, with a weight vector w that depends on the
sample times only, so it is computed once per cyclogram and a control step costs one (n,)·(n, 3)
product. For white noise of std σ on every sample the estimate's noise std is ``σ·‖w‖₂``
(:func:`derivative_noise_std`); ``‖w‖ ∝ 1/Δm`` at fixed n, and ``∝ Δm^{-3/2}`` at a fixed
sample interval, whereas the bias on a rotating field grows like ``(ω·Δm)²`` (relative):
the trade-off of short intervals at high rates.

**B-dot law.** Commanded dipole ``m = −k·Ḃ`` (24) [A·m²], coil current ``I = −(k/S_c)·Ḃ``
(25) [A], ``m = S_c·I``, with gain k [A·m²·s/T] and coil effective area S_c [m²] (turns × area;
0.5 m² for the paper's flat 10-layer PCB coils). The current is limited per axis to ``I_max``:
the default ``I_max = 0.2 A`` gives ``S_c·I_max = 0.1 A·m²``, mid-range of CubeSat
magnetorquers (0.05–0.2 A·m²).

**Cyclogram.** One control cycle ``measure Δm → compute Δc → control Δctr → delay Δd``,
repeated with period ``T = Δm + Δc + Δctr + Δd``; the delay lets the coils' field decay before
the next measurement (``Δd ≥ 0.25 s``, the paper's minimum; see :mod:`aerostab.control.magnetometer`).
"""

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab.checks import as_float_array, concrete_or_none
from aerostab.control.defaults import (  # noqa: F401 - re-exported with the controller
    DEFAULT_COIL_AREA_M2,
    DEFAULT_CURRENT_LIMIT_A,
    DEFAULT_SAMPLE_INTERVAL_S,
    MIN_DELAY_S,
)

#: Saturation laws of :class:`BdotController`.
SATURATIONS = ("clip", "tanh")

#: Phase indices returned by :meth:`Cyclogram.phase`.
MEASURE, COMPUTE, CONTROL, DELAY = 0, 1, 2, 3
PHASE_NAMES = ("measure", "compute", "control", "delay")


# --------------------------------------------------------------------------------------------
# Derivative of B by a least-squares quadratic fit
# --------------------------------------------------------------------------------------------


@jax.jit
def lsq_quadratic_derivative_weights(tau_s):
    """Weights w (n,) [1/s] with ``Ḃ(τ_n) = Σ_i w_i B(τ_i)`` for the LSQ quadratic fit.

    The fit ``B(τ) = a0 + a1 τ + a2 τ²`` is solved in centred, scaled time
    ``s = (τ − τ̄)/h`` (τ̄ the mean, h half the span), where the Vandermonde matrix
    ``V = [1, s, s²]`` is well conditioned whatever the offset of τ (absolute times are fine),
    by a QR factorisation ``V = QR``: ``c = R⁻¹QᵀB`` and ``Ḃ(τ_n) = (c1 + 2 c2 s_n)/h = eᵀc``,
    hence ``w = Q R⁻ᵀ e`` with ``e = (0, 1/h, 2 s_n/h)``. The weights satisfy
    ``Σ w_i = 0``, ``Σ w_i τ_i = 1``, ``Σ w_i τ_i² = 2 τ_n`` (exact on quadratics).

    Args:
        tau_s: sample times (n,) [s], n ≥ 3 (static), distinct; the last one is where Ḃ is wanted.
    """
    tau = jnp.asarray(tau_s, dtype=float)
    if tau.ndim != 1 or tau.shape[0] < 3:
        raise ValueError(f"lsq_quadratic_derivative needs n >= 3 sample times (a quadratic), got shape {tau.shape}")
    centre = jnp.mean(tau)
    half_span = 0.5 * (jnp.max(tau) - jnp.min(tau))
    s = (tau - centre) / half_span
    vandermonde = jnp.stack([jnp.ones_like(s), s, s * s], axis=1)
    q, r = jnp.linalg.qr(vandermonde, mode="reduced")
    e = jnp.stack([jnp.zeros(()), 1.0 / half_span, 2.0 * s[-1] / half_span])
    z = jax.scipy.linalg.solve_triangular(r.T, e, lower=True)
    return q @ z


@jax.jit
def lsq_quadratic_derivative(tau_s, samples):
    """Ḃ at the last sample (3,) [T/s] from the per-axis LSQ quadratic fit to ``samples`` (n, 3) [T].

    ``Ḃ(τ_n) = a1 + 2 a2 τ_n`` = ``wᵀ samples`` with w from :func:`lsq_quadratic_derivative_weights`.
    Inside a scan, compute the weights once and use ``weights @ samples`` directly.
    """
    return lsq_quadratic_derivative_weights(tau_s) @ jnp.asarray(samples, dtype=float)


@jax.jit
def derivative_noise_std(tau_s, sigma):
    """Std of the Ḃ estimate [T/s] for independent noise of std ``sigma`` [T] on every sample: ``σ·‖w‖₂``."""
    return jnp.asarray(sigma, dtype=float) * jnp.linalg.norm(lsq_quadratic_derivative_weights(tau_s))


# --------------------------------------------------------------------------------------------
# B-dot law (24), (25)
# --------------------------------------------------------------------------------------------


class BdotController(eqx.Module):
    """B-dot law ``m = −k·Ḃ`` (24), ``I = −(k/S_c)·Ḃ`` (25), current saturated per axis.

    Attributes:
        gain_A_m2_s_per_T: k [A·m²·s/T] (array leaf, differentiable). With Ḃ ≈ ω·B ≈ 1e-6…5e-5 T/s
            in LEO at 1…90 °/s, k ≈ 1e3…1e5 spans unsaturated to saturated commands.
        coil_area_m2: S_c, turns × area [m²] (default 0.5 m², the paper's PCB coils).
        current_limit_A: I_max per axis [A], scalar or (3,) (default 0.2 A → 0.1 A·m² dipole limit).
        saturation: ``"clip"`` (hard, the hardware) or ``"tanh"`` (``I_max·tanh(I/I_max)``: smooth,
            for gradients; equal to first order for |I| ≪ I_max, never reaches I_max) (static).
    """

    gain_A_m2_s_per_T: jnp.ndarray = eqx.field(converter=as_float_array)
    coil_area_m2: jnp.ndarray = eqx.field(converter=as_float_array, default=DEFAULT_COIL_AREA_M2)
    current_limit_A: jnp.ndarray = eqx.field(converter=as_float_array, default=DEFAULT_CURRENT_LIMIT_A)
    saturation: str = eqx.field(static=True, default="clip")

    def __check_init__(self):
        if self.saturation not in SATURATIONS:
            raise ValueError(f"BdotController.saturation must be one of {SATURATIONS}, got {self.saturation!r}")
        for name, shapes, strict in (
            ("gain_A_m2_s_per_T", ((),), False),
            ("coil_area_m2", ((),), True),
            ("current_limit_A", ((), (3,)), True),
        ):
            value = concrete_or_none(getattr(self, name))
            if value is None:
                continue
            bad_sign = np.any(value <= 0.0) if strict else np.any(value < 0.0)
            if value.shape not in shapes or not np.all(np.isfinite(value)) or bad_sign:
                kind = "positive" if strict else "non-negative"
                raise ValueError(f"BdotController.{name} must be finite and {kind} with shape in {shapes}, got {value}")

    @property
    def dipole_limit_A_m2(self):
        """Per-axis dipole limit ``S_c·I_max`` [A·m²]."""
        return self.coil_area_m2 * self.current_limit_A

    def unsaturated_current_A(self, Bdot_B):
        """``I = −(k/S_c)·Ḃ`` (25) [A], (3,), before the current limit."""
        return -(self.gain_A_m2_s_per_T / self.coil_area_m2) * jnp.asarray(Bdot_B, dtype=float)

    def current_A(self, Bdot_B):
        """Coil currents (3,) [A]: (25) saturated per axis at ±I_max (hard clip or tanh)."""
        current = self.unsaturated_current_A(Bdot_B)
        if self.saturation == "clip":
            return jnp.clip(current, -self.current_limit_A, self.current_limit_A)
        return self.current_limit_A * jnp.tanh(current / self.current_limit_A)

    def dipole_A_m2(self, Bdot_B):
        """Commanded dipole ``m = S_c·I`` (3,) [A·m²]: ``−k·Ḃ`` (24) inside the limit, saturated per axis."""
        return self.coil_area_m2 * self.current_A(Bdot_B)

    def dipole_from_samples(self, weights, samples_B):
        """Dipole (3,) [A·m²] from magnetometer samples (n, 3) [T] and the weights of
        :func:`lsq_quadratic_derivative_weights` (n,) [1/s]."""
        return self.dipole_A_m2(jnp.asarray(weights, dtype=float) @ jnp.asarray(samples_B, dtype=float))


# --------------------------------------------------------------------------------------------
# Cyclogram
# --------------------------------------------------------------------------------------------


class CyclePhase(NamedTuple):
    """Where a time lies in the cyclogram (all arrays; jit/vmap friendly).

    Attributes:
        phase: ``MEASURE`` (0), ``COMPUTE`` (1), ``CONTROL`` (2) or ``DELAY`` (3) (int).
        cycle_index: index k of the current cycle (int), cycle k spans ``[kT, (k+1)T)``.
        cycle_start_s: start time ``kT`` of the current cycle [s].
        time_in_cycle_s: ``t − kT`` ∈ [0, T) [s].
    """

    phase: jnp.ndarray
    cycle_index: jnp.ndarray
    cycle_start_s: jnp.ndarray
    time_in_cycle_s: jnp.ndarray


class Cyclogram(eqx.Module):
    """One control cycle, repeated from t = 0: measure Δm → compute Δc → control Δctr → delay Δd.

    Intervals (time in cycle τ, half-open): measure ``[0, Δm)``, compute ``[Δm, Δm+Δc)``, control
    (coils on, dipole frozen) ``[Δm+Δc, Δm+Δc+Δctr)``, delay ``[Δm+Δc+Δctr, T)``. The n
    magnetometer samples are taken at ``τ_i = Δm·i/(n−1)``, i = 0…n−1, spanning the closed
    measurement interval, the last one at its end (where Ḃ is estimated).

    The four interval lengths are array leaves (a smooth relaxation may optimise them); the
    number of samples ``n_samples`` is static because it fixes shapes. By default it is the
    number that the sensor's sample interval h allows, ``n = floor(Δm/h) + 1`` (computed from the
    concrete Δm at construction), so the spacing ``Δm/(n−1) ≥ h``; when Δm varies afterwards
    (traced, optimised) n stays fixed and the spacing stretches with Δm.

    Attributes:
        dt_measure_s: Δm [s] > 0.
        dt_compute_s: Δc [s] > 0.
        dt_control_s: Δctr [s] > 0.
        dt_delay_s: Δd [s] ≥ 0.25 s (the coils' field must decay first).
        sample_interval_s: the sensor's minimum sample interval h [s] (static).
        n_samples: samples per measurement interval, ≥ 3 for a quadratic fit (static).
        nominal_lengths_s: ``(Δm, Δc, Δctr, Δd)`` as Python floats when they were concrete at
            construction, else ``None`` (static). Like ``n_samples``, it lets a simulation fix
            its structure (number of cycles, RK4 steps per phase) while the leaves are traced,
            e.g. when the cyclogram is an argument of a jitted function
            (:func:`aerostab.detumbling.simulate_detumbling`). Leaves replaced afterwards (e.g. by
            ``eqx.tree_at``) do not update it.
    """

    dt_measure_s: jnp.ndarray
    dt_compute_s: jnp.ndarray
    dt_control_s: jnp.ndarray
    dt_delay_s: jnp.ndarray
    sample_interval_s: float = eqx.field(static=True)
    n_samples: int = eqx.field(static=True)
    nominal_lengths_s: tuple[float, float, float, float] | None = eqx.field(static=True)

    def __init__(
        self,
        dt_measure_s,
        dt_compute_s,
        dt_control_s,
        dt_delay_s=MIN_DELAY_S,
        *,
        sample_interval_s=DEFAULT_SAMPLE_INTERVAL_S,
        n_samples=None,
    ):
        self.dt_measure_s = as_float_array(dt_measure_s)
        self.dt_compute_s = as_float_array(dt_compute_s)
        self.dt_control_s = as_float_array(dt_control_s)
        self.dt_delay_s = as_float_array(dt_delay_s)
        self.sample_interval_s = float(sample_interval_s)
        if n_samples is None:
            measure = concrete_or_none(self.dt_measure_s)
            if measure is None:
                raise ValueError("Cyclogram: pass n_samples explicitly when dt_measure_s is traced")
            if not (self.sample_interval_s > 0.0):
                raise ValueError(f"Cyclogram.sample_interval_s must be positive, got {sample_interval_s!r}")
            # the 1e-9 guards against Δm/h landing just below an integer through rounding
            n_samples = int(np.floor(float(measure) / self.sample_interval_s + 1e-9)) + 1
        self.n_samples = int(n_samples)
        lengths = [
            concrete_or_none(x) for x in (self.dt_measure_s, self.dt_compute_s, self.dt_control_s, self.dt_delay_s)
        ]
        concrete = all(x is not None and x.shape == () for x in lengths)
        self.nominal_lengths_s = tuple(float(x) for x in lengths) if concrete else None

    def __check_init__(self):
        if not (self.sample_interval_s > 0.0):
            raise ValueError(f"Cyclogram.sample_interval_s must be positive, got {self.sample_interval_s!r}")
        for name in ("dt_measure_s", "dt_compute_s", "dt_control_s", "dt_delay_s"):
            value = concrete_or_none(getattr(self, name))
            if value is not None and (value.shape != () or not np.isfinite(value) or value <= 0.0):
                raise ValueError(f"Cyclogram.{name} must be a finite positive scalar [s], got {value}")
        delay = concrete_or_none(self.dt_delay_s)
        if delay is not None and delay < MIN_DELAY_S:
            raise ValueError(
                f"Cyclogram.dt_delay_s = {float(delay)} s is shorter than the minimum delay {MIN_DELAY_S} s: "
                "the coils' field must decay before the magnetometer is read again"
            )
        if self.n_samples < 3:
            measure = concrete_or_none(self.dt_measure_s)
            raise ValueError(
                f"Cyclogram: the measurement interval holds {self.n_samples} magnetometer samples "
                f"(dt_measure_s = {measure} s, sample_interval_s = {self.sample_interval_s} s); a quadratic fit "
                f"needs at least 3, i.e. dt_measure_s >= {2 * self.sample_interval_s} s"
            )
        measure = concrete_or_none(self.dt_measure_s)
        if measure is not None and measure / (self.n_samples - 1) < self.sample_interval_s * (1.0 - 1e-9):
            raise ValueError(
                f"Cyclogram: {self.n_samples} samples in dt_measure_s = {float(measure)} s are closer than the "
                f"sensor's sample interval {self.sample_interval_s} s"
            )

    @property
    def period_s(self):
        """Cycle period ``T = Δm + Δc + Δctr + Δd`` [s]."""
        return self.dt_measure_s + self.dt_compute_s + self.dt_control_s + self.dt_delay_s

    @property
    def control_start_in_cycle_s(self):
        """Time in cycle at which the coils switch on, ``Δm + Δc`` [s]."""
        return self.dt_measure_s + self.dt_compute_s

    @property
    def control_end_in_cycle_s(self):
        """Time in cycle at which the coils switch off, ``Δm + Δc + Δctr`` [s]."""
        return self.dt_measure_s + self.dt_compute_s + self.dt_control_s

    def sample_times_s(self):
        """Sample times within the cycle ``τ_i = Δm·i/(n−1)`` (n,) [s] (differentiable in Δm)."""
        return self.dt_measure_s * jnp.arange(self.n_samples, dtype=float) / (self.n_samples - 1)

    def derivative_weights(self):
        """:func:`lsq_quadratic_derivative_weights` at :meth:`sample_times_s` (n,) [1/s]."""
        return lsq_quadratic_derivative_weights(self.sample_times_s())

    def phase(self, t_s) -> CyclePhase:
        """Which part of the cycle ``t_s`` [s] (scalar, t ≥ 0) lies in, and where the cycle starts."""
        t = jnp.asarray(t_s, dtype=float)
        period = self.period_s
        cycle_index = jnp.floor(t / period)
        time_in_cycle = t - cycle_index * period
        # floor(t/T)·T may exceed t (or fall a period short) by one rounding error: fold back
        wrapped_up = time_in_cycle >= period
        wrapped_down = time_in_cycle < 0.0
        cycle_index = cycle_index + wrapped_up - wrapped_down
        time_in_cycle = t - cycle_index * period
        phase = (
            (time_in_cycle >= self.dt_measure_s).astype(int)
            + (time_in_cycle >= self.control_start_in_cycle_s).astype(int)
            + (time_in_cycle >= self.control_end_in_cycle_s).astype(int)
        )
        return CyclePhase(phase, cycle_index.astype(int), cycle_index * period, time_in_cycle)

    def time_since_switch_off_s(self, t_s):
        """Time since the coils last switched off [s]; negative while they are on (control interval).

        In the measure and compute intervals of cycle k the coils switched off at the end of cycle
        k−1's control interval, ``Δd`` before the cycle start (for cycle 0 the assembler passes a
        zero dipole, so the value does not matter). Feed it to
        :meth:`aerostab.control.magnetometer.Magnetometer.coil_field_residual`.
        """
        where = self.phase(t_s)
        tau = where.time_in_cycle_s
        return jnp.where(tau >= self.control_start_in_cycle_s, tau - self.control_end_in_cycle_s, tau + self.dt_delay_s)

    def control_indicator(self, t_s, smoothing_s=None):
        """1 while the coils are on, else 0; with ``smoothing_s`` [s] a product of two logistic steps
        ``σ((τ − (Δm+Δc))/w)·σ((Δm+Δc+Δctr − τ)/w)`` (smooth in the interval lengths, for relaxations)."""
        where = self.phase(t_s)
        if smoothing_s is None:
            return (where.phase == CONTROL).astype(float)
        tau = where.time_in_cycle_s
        width = jnp.asarray(smoothing_s, dtype=float)
        return jax.nn.sigmoid((tau - self.control_start_in_cycle_s) / width) * jax.nn.sigmoid(
            (self.control_end_in_cycle_s - tau) / width
        )
