"""Three-axis MEMS magnetometer with range clipping, quantisation, noise, bias and coil pollution
(``docs/models.md#magnetic-control``).

Reading model (all in body axes, tesla), in the order the hardware applies it:

    B_meas = Q( clip( B_true + b + B_coil + σ_B·ν, −B_range, +B_range ) ),   ν ~ N(0, I₃)

- ``B_range = 4800 μT`` (the paper's value; the AK8963 inside an MPU-9250 has this full scale),
- ``Q(x) = q·round(x/q)``, ``q = 150 nT`` the resolution (one LSB; 4800 μT = 32000 LSB, so a
  clipped reading is still on the grid),
- ``σ_B = 1500 nT`` per axis, white, independent between axes and samples,
- ``b`` an optional constant bias (3,) [T] (zero by default),
- ``B_coil`` the field of the satellite's own magnetorquer coils at the sensor
  (:meth:`Magnetometer.coil_field_residual`).

**Coil pollution.** While a coil carries current its field at the sensor swamps the Earth's
(the paper: the readings are useless while the coils are on), and after switch-off it decays.
Model: the coils' field at the sensor is linear in the commanded dipole ``m`` [A·m²],

    B_coil = κ·m·f(t_off),   f = 1 while the coils are on (t_off < 0),  f = exp(−t_off/τ_d) after,

with ``t_off`` the time since switch-off [s]. Defaults:

- ``κ = 1.6e-3 T/(A·m²)``: on-axis field of a dipole at r = 5 cm, ``μ0/(4π)·2/r³`` — the
  sensor board sits a few centimetres from the body-mounted PCB coils. A 0.1 A·m² dipole
  (the default limit of :class:`aerostab.control.bdot.BdotController`) then puts 160 μT on the
  sensor, 3–8 times the Earth's field in LEO.
- ``τ_d = 0.035 s`` (the decay of the coil current through the driver and of the eddy currents
  it induces in the structure): chosen so that the residual of the saturated 0.1 A·m² dipole
  (160 μT) falls below one LSB (150 nT) after ``τ_d·ln(160 μT/150 nT) = 0.244 s``, i.e. just
  within the paper's minimum delay ``Δd = 0.25 s`` (127 nT left at 0.25 s, 530 nT at
  0.2 s). Shorter delays leave a decaying offset in the samples that biases the derivative.

**Sample interval.** ``sample_interval_s = 0.01 s`` (100 Hz, the AK8963's fastest continuous
mode). It is the *minimum* spacing of samples; :class:`aerostab.control.bdot.Cyclogram`
uses it to fix the (static) number of samples in the measurement interval.

**Gradients.** Rounding has zero derivative almost everywhere. ``quantisation`` (static) picks:

- ``"straight_through"`` (default): the value is rounded exactly as ``"round"``, the
  derivative is the identity (``x + stop_gradient(Q(x) − x)``), so gradient runs see the
  sensor as transparent inside its range while forward values are unchanged;
- ``"round"``: plain rounding, zero derivative;
- ``"none"``: no quantisation at all.

Gaussian noise and bias are additive, so their derivative with respect to ``B_true`` is the
identity; :meth:`Magnetometer.ideal` returns the same sensor with no noise, bias or
quantisation (range clipping kept) for deterministic gradient checks. Clipping has zero
derivative outside the range, as the real sensor does.
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab.checks import as_float_array, concrete_or_none
from aerostab.control.defaults import (  # noqa: F401 - re-exported with the sensor
    DEFAULT_COIL_COUPLING_T_PER_A_M2,
    DEFAULT_COIL_DECAY_TIME_S,
    DEFAULT_NOISE_STD_T,
    DEFAULT_RANGE_T,
    DEFAULT_RESOLUTION_T,
    DEFAULT_SAMPLE_INTERVAL_S,
)

#: Quantisation modes of :class:`Magnetometer` (see the module docstring).
QUANTISATION_MODES = ("straight_through", "round", "none")


def _check_positive(name, value, *, allow_zero=False):
    concrete = concrete_or_none(value)
    if concrete is None:
        return
    bad = concrete < 0.0 if allow_zero else concrete <= 0.0
    if concrete.shape != () or not np.isfinite(concrete) or bad:
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"Magnetometer.{name} must be a finite {kind} scalar, got {concrete}")


class Magnetometer(eqx.Module):
    """A three-axis magnetometer; see the module docstring for the reading model.

    Attributes:
        range_T: full-scale range B_range [T]; readings are clipped to ±B_range per axis.
        resolution_T: one LSB q [T]; readings are multiples of q (unless ``quantisation="none"``).
        noise_std_T: σ_B [T], white Gaussian noise per axis.
        bias_T: constant bias b (3,) [T].
        coil_coupling_T_per_A_m2: κ, the coils' field at the sensor per unit dipole [T/(A·m²)].
        coil_decay_time_s: τ_d, decay time constant of the coils' field after switch-off [s].
        sample_interval_s: minimum spacing of samples [s] (static: it fixes sample counts).
        quantisation: ``"straight_through"`` | ``"round"`` | ``"none"`` (static).
    """

    range_T: jnp.ndarray = eqx.field(converter=as_float_array, default=DEFAULT_RANGE_T)
    resolution_T: jnp.ndarray = eqx.field(converter=as_float_array, default=DEFAULT_RESOLUTION_T)
    noise_std_T: jnp.ndarray = eqx.field(converter=as_float_array, default=DEFAULT_NOISE_STD_T)
    bias_T: jnp.ndarray = eqx.field(converter=as_float_array, default=(0.0, 0.0, 0.0))
    coil_coupling_T_per_A_m2: jnp.ndarray = eqx.field(
        converter=as_float_array, default=DEFAULT_COIL_COUPLING_T_PER_A_M2
    )
    coil_decay_time_s: jnp.ndarray = eqx.field(converter=as_float_array, default=DEFAULT_COIL_DECAY_TIME_S)
    sample_interval_s: float = eqx.field(static=True, default=DEFAULT_SAMPLE_INTERVAL_S)
    quantisation: str = eqx.field(static=True, default="straight_through")

    def __check_init__(self):
        _check_positive("range_T", self.range_T)
        _check_positive("resolution_T", self.resolution_T)
        _check_positive("noise_std_T", self.noise_std_T, allow_zero=True)
        _check_positive("coil_coupling_T_per_A_m2", self.coil_coupling_T_per_A_m2, allow_zero=True)
        _check_positive("coil_decay_time_s", self.coil_decay_time_s)
        if not (isinstance(self.sample_interval_s, int | float) and self.sample_interval_s > 0.0):
            raise ValueError(
                f"Magnetometer.sample_interval_s must be a positive number, got {self.sample_interval_s!r}"
            )
        if self.quantisation not in QUANTISATION_MODES:
            raise ValueError(
                f"Magnetometer.quantisation must be one of {QUANTISATION_MODES}, got {self.quantisation!r}"
            )
        bias = concrete_or_none(self.bias_T)
        if bias is not None and (bias.shape != (3,) or not np.all(np.isfinite(bias))):
            raise ValueError(f"Magnetometer.bias_T must be 3 finite values [T], got {bias}")

    def ideal(self) -> "Magnetometer":
        """The same sensor without noise, bias or quantisation (range clipping kept): for gradient runs."""
        return dataclasses.replace(self, noise_std_T=0.0, bias_T=(0.0, 0.0, 0.0), quantisation="none")

    def coil_field_residual(self, time_since_switch_off_s, dipole_A_m2):
        """The coils' own field at the sensor, ``κ·m·f(t_off)`` (3,) [T].

        Args:
            time_since_switch_off_s: ``t_off`` [s]; negative (or zero) while the coils are on
                (then ``f = 1``), positive after switch-off (``f = exp(−t_off/τ_d)``).
            dipole_A_m2: the dipole m (3,) [A·m²] the coils carry (or carried before switch-off).
        """
        t_off = jnp.asarray(time_since_switch_off_s, dtype=float)
        decay = jnp.exp(-jnp.maximum(t_off, 0.0) / self.coil_decay_time_s)
        return self.coil_coupling_T_per_A_m2 * decay * jnp.asarray(dipole_A_m2, dtype=float)

    def is_corrupted(self, time_since_switch_off_s, dipole_A_m2):
        """True where the coils' residual field exceeds one LSB on some axis (reading not usable)."""
        residual = self.coil_field_residual(time_since_switch_off_s, dipole_A_m2)
        return jnp.any(jnp.abs(residual) > self.resolution_T, axis=-1)

    def _quantise(self, field_T):
        if self.quantisation == "none":
            return field_T
        rounded = self.resolution_T * jnp.round(field_T / self.resolution_T)
        if self.quantisation == "round":
            return rounded
        return field_T + jax.lax.stop_gradient(rounded - field_T)

    def measure(self, key, B_true_B, coil_field_B=None):
        """One reading (3,) [T] of the true field ``B_true_B`` (3,) [T], body axes.

        Args:
            key: a ``jax.random`` key; the noise is drawn from it alone (same key, same reading).
                Derive it by ``fold_in`` from the sensor-noise stream and the sample index.
                ``None``: no noise term at all (nothing is drawn), as for ``noise_std_T = 0``.
            B_true_B: the geomagnetic field at the satellite in body axes (3,) [T].
            coil_field_B: the coils' field at the sensor (3,) [T], usually
                :meth:`coil_field_residual` (``None``: coils off and decayed).
        """
        draw = None if key is None else jax.random.normal(key, (3,), dtype=jnp.result_type(float))
        return self.measure_drawn(draw, B_true_B, coil_field_B)

    def measure_drawn(self, standard_normal, B_true_B, coil_field_B=None):
        """:meth:`measure` with the noise's standard normal draw ``ν`` (3,) given (``None``: no noise), so
        that a caller can draw many samples' noise at once (:func:`aerostab.detumbling.simulate_detumbling`
        draws a control cycle's in one call)."""
        field = jnp.asarray(B_true_B, dtype=float) + self.bias_T
        if coil_field_B is not None:
            field = field + jnp.asarray(coil_field_B, dtype=float)
        if standard_normal is not None:
            field = field + self.noise_std_T * standard_normal
        field = jnp.clip(field, -self.range_T, self.range_T)
        return self._quantise(field)

    def measure_with_coils(self, key, B_true_B, dipole_A_m2, time_since_switch_off_s):
        """:meth:`measure` with the coils' residual of ``dipole_A_m2`` at ``time_since_switch_off_s`` added.

        ``time_since_switch_off_s < 0`` (e.g. :meth:`aerostab.control.bdot.Cyclogram.time_since_switch_off_s`
        during the control interval) means the coils are on: the reading is swamped.
        """
        return self.measure(key, B_true_B, self.coil_field_residual(time_since_switch_off_s, dipole_A_m2))
