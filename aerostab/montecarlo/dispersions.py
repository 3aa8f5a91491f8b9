"""Tip-off dispersions and the random keys of a Monte Carlo ensemble
(``docs/models.md#monte-carlo-conventions``).

Tip-off laws (initial angular velocity ``ω0`` in body axes, relative to the orbital frame or,
with ``frame="inertial"``, to inertial space — see :func:`aerostab.dynamics.initial_state`):

- :class:`NormalRates` — independent normal components, ``ω_i ~ N(0, σ_i²)`` with
  ``σ_i = (3σ)_i / 3`` (the deployer law of the paper's Fig. 3);
- :class:`RayleighRates` — transverse rate ``(ω_y, ω_z) = r (cos ψ, sin ψ)`` with
  ``r ~ Rayleigh(σ)`` (density ``r/σ² exp(−r²/2σ²)``) and ``ψ ~ U[0, 2π)``; a fixed roll rate ω_x.
  This is the same law as independent ``N(0, σ²)`` transverse components; drawing ``r`` and ``ψ``
  keeps the magnitude that law (11) is written in explicit;
- :class:`UniformRates` — the same with ``r ~ U[0, ω_max]`` (law (12));
- :class:`MagnitudeRates` — a given magnitude ``|ω0|`` about a fixed body direction, or about a
  direction uniform on the unit sphere (the ``tumbling`` law of the magnetic study kinds);
- :class:`FixedRates` — no randomness.

The initial attitude is set by :class:`AngleDispersion`: the tilt ``α0`` of body x from the
flow and the plane of that tilt (``plane_angle_rad`` about body x; 0 puts α0 in the orbit
plane), fixed or drawn uniformly on ``[0, 2π)``. :class:`TipOff` bundles the two.

Randomness is explicit: one ``seed`` per study, a stream per purpose and a key per
realisation, ``key_i = fold_in(fold_in(key(seed), STREAMS[stream]), i)``. Realisation ``i``
therefore depends only on ``(seed, stream, i)`` — never on the chunk it is drawn in, the
chunk size or the device count — and any realisation can be replayed alone.
"""

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab.checks import as_float_array, concrete_or_none

#: Named random streams → the integer folded into the study key. The numbers are part of the
#: reproducibility contract (a saved ``samples.npz`` is replayed from them): append new
#: streams, never renumber.
STREAMS = {
    "tip_off": 0,
    "sensor_noise": 1,
    "sensor_bias": 2,
    "environment": 3,
}

#: Frames the initial rates may be relative to (``initial.rates.frame``).
RATE_FRAMES = ("orbital", "inertial")


def _check_shape_and_sign(name, value, shape):
    concrete = concrete_or_none(value)
    if concrete is None:
        return
    if concrete.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {concrete.shape}")
    if not np.all(np.isfinite(concrete)) or np.any(concrete < 0.0):
        raise ValueError(f"{name} must be finite and non-negative, got {concrete}")


def stream_key(seed, stream: str):
    """``fold_in(key(seed), STREAMS[stream])``: the key of one named stream of a study."""
    if stream not in STREAMS:
        raise ValueError(f"unknown random stream {stream!r}; known streams: {sorted(STREAMS)}")
    return jax.random.fold_in(jax.random.key(seed), STREAMS[stream])


def realisation_key(seed, stream: str, index):
    """Key of realisation ``index`` in ``stream``: ``fold_in(fold_in(key(seed), STREAMS[stream]), index)``.

    ``seed`` is an integer (Python or array), ``index`` an integer that may be traced (vmap).
    """
    return jax.random.fold_in(stream_key(seed, stream), index)


def realisation_keys(seed, stream: str, indices):
    """:func:`realisation_key` for a 1-D array of realisation indices (vmapped)."""
    base = stream_key(seed, stream)
    return jax.vmap(lambda index: jax.random.fold_in(base, index))(jnp.asarray(indices))


class AbstractRateDispersion(eqx.Module):
    """A tip-off law: ``sample(key) -> ω0 (3,)`` [rad/s], body axes, relative to ``frame``.

    ``frame`` (static) is ``"orbital"`` (rates relative to the orbital frame, the default) or
    ``"inertial"``; it is passed on to :func:`aerostab.dynamics.initial_state` as ``rates_frame``.
    """

    frame: eqx.AbstractVar[str]

    @abc.abstractmethod
    def sample(self, key) -> jnp.ndarray:
        """One draw of the body rates ω0 (3,) [rad/s] from ``key``."""

    def __check_init__(self):
        if self.frame not in RATE_FRAMES:
            raise ValueError(f"rate dispersion frame must be one of {RATE_FRAMES}, got {self.frame!r}")


class NormalRates(AbstractRateDispersion):
    """Independent normal components ``ω_i ~ N(0, ((3σ)_i/3)²)`` [rad/s] (paper Fig. 3).

    Attributes:
        three_sigma_rad_s: ``(3σ_x, 3σ_y, 3σ_z)`` [rad/s].
        frame: ``"orbital"`` or ``"inertial"`` (static).
    """

    three_sigma_rad_s: jnp.ndarray = eqx.field(converter=as_float_array)
    frame: str = eqx.field(static=True, default="orbital")

    def __check_init__(self):
        _check_shape_and_sign("NormalRates.three_sigma_rad_s", self.three_sigma_rad_s, (3,))

    def sample(self, key):
        return (self.three_sigma_rad_s / 3.0) * jax.random.normal(key, (3,))


class RayleighRates(AbstractRateDispersion):
    """Transverse rate of Rayleigh magnitude and uniform direction in the body y–z plane (law (11)).

    ``ω0 = (ω_roll, r cos ψ, r sin ψ)`` with ``r ~ Rayleigh(σ)``, ``ψ ~ U[0, 2π)`` independent.

    Attributes:
        sigma_rad_s: Rayleigh scale σ [rad/s] (the mode of r; ``E r = σ sqrt(π/2)``).
        roll_rad_s: fixed roll rate ω_x [rad/s].
        frame: ``"orbital"`` or ``"inertial"`` (static).
    """

    sigma_rad_s: jnp.ndarray = eqx.field(converter=as_float_array)
    roll_rad_s: jnp.ndarray = eqx.field(converter=as_float_array, default=0.0)
    frame: str = eqx.field(static=True, default="orbital")

    def __check_init__(self):
        _check_shape_and_sign("RayleighRates.sigma_rad_s", self.sigma_rad_s, ())
        if (roll := concrete_or_none(self.roll_rad_s)) is not None and (roll.shape != () or not np.isfinite(roll)):
            raise ValueError(f"RayleighRates.roll_rad_s must be a finite scalar, got {roll}")

    def sample(self, key):
        key_magnitude, key_direction = jax.random.split(key)
        magnitude = jax.random.rayleigh(key_magnitude, self.sigma_rad_s)
        direction = jax.random.uniform(key_direction, (), minval=0.0, maxval=2.0 * math.pi)
        return _transverse(self.roll_rad_s, magnitude, direction)


class UniformRates(AbstractRateDispersion):
    """Transverse rate of magnitude uniform on ``[0, ω_max]`` and uniform direction (law (12)).

    ``ω0 = (ω_roll, r cos ψ, r sin ψ)`` with ``r ~ U[0, ω_max]``, ``ψ ~ U[0, 2π)`` independent.

    Attributes:
        max_rad_s: ω_max [rad/s].
        roll_rad_s: fixed roll rate ω_x [rad/s].
        frame: ``"orbital"`` or ``"inertial"`` (static).
    """

    max_rad_s: jnp.ndarray = eqx.field(converter=as_float_array)
    roll_rad_s: jnp.ndarray = eqx.field(converter=as_float_array, default=0.0)
    frame: str = eqx.field(static=True, default="orbital")

    def __check_init__(self):
        _check_shape_and_sign("UniformRates.max_rad_s", self.max_rad_s, ())
        if (roll := concrete_or_none(self.roll_rad_s)) is not None and (roll.shape != () or not np.isfinite(roll)):
            raise ValueError(f"UniformRates.roll_rad_s must be a finite scalar, got {roll}")

    def sample(self, key):
        key_magnitude, key_direction = jax.random.split(key)
        magnitude = jax.random.uniform(key_magnitude, (), minval=0.0, maxval=self.max_rad_s)
        direction = jax.random.uniform(key_direction, (), minval=0.0, maxval=2.0 * math.pi)
        return _transverse(self.roll_rad_s, magnitude, direction)


class FixedRates(AbstractRateDispersion):
    """The same body rates ``rates_rad_s`` (3,) [rad/s] for every realisation (the key is unused)."""

    rates_rad_s: jnp.ndarray = eqx.field(converter=as_float_array)
    frame: str = eqx.field(static=True, default="orbital")

    def __check_init__(self):
        concrete = concrete_or_none(self.rates_rad_s)
        if concrete is not None and (concrete.shape != (3,) or not np.all(np.isfinite(concrete))):
            raise ValueError(f"FixedRates.rates_rad_s must be 3 finite values, got {concrete}")

    def sample(self, key):
        del key
        return self.rates_rad_s


class MagnitudeRates(AbstractRateDispersion):
    """Rates of given magnitude along a fixed body direction, or along a uniformly random one.

    The ``tumbling`` law of ``initial.rates``: ``ω0 = |ω0|·u`` with ``u = axis/|axis|``, or
    ``u = g/|g|``, ``g ~ N(0, I₃)`` (isotropic: uniform on the unit sphere) when ``random``.

    Attributes:
        magnitude_rad_s: |ω0| [rad/s].
        axis_B: the fixed direction (3,) (normalised here; ignored when ``random``).
        random: draw the direction per realisation (static).
        frame: ``"orbital"`` or ``"inertial"`` (static).
    """

    magnitude_rad_s: jnp.ndarray
    axis_B: jnp.ndarray
    random: bool = eqx.field(static=True, default=False)
    frame: str = eqx.field(static=True, default="orbital")

    def __check_init__(self):
        _check_shape_and_sign("MagnitudeRates.magnitude_rad_s", self.magnitude_rad_s, ())
        axis = concrete_or_none(self.axis_B)
        if self.random or axis is None:
            return
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.any(axis != 0.0):
            raise ValueError(f"MagnitudeRates.axis_B must be 3 finite values, not all zero, got {axis}")

    def sample(self, key):
        if self.random:
            direction = jax.random.normal(key, (3,))
        else:
            direction = jnp.asarray(self.axis_B, dtype=float)
        return self.magnitude_rad_s * direction / jnp.linalg.norm(direction)


def _transverse(roll, magnitude, direction):
    return jnp.stack([roll, magnitude * jnp.cos(direction), magnitude * jnp.sin(direction)])


class AngleDispersion(eqx.Module):
    """Initial tilt α0 and the plane it lies in: ``sample(key) -> (α0, plane angle)`` [rad].

    The plane angle is the turn about body x applied before the tilt about body z
    (:func:`aerostab.dynamics.initial_state`); 0 puts α0 in the orbit plane.

    Attributes:
        alpha0_rad: α0 in [0, π] [rad] (the same for every realisation).
        plane: ``"fixed"`` (use ``plane_angle_rad``) or ``"random"`` (uniform on ``[0, 2π)``), static.
        plane_angle_rad: the plane angle when ``plane == "fixed"`` [rad].
    """

    alpha0_rad: jnp.ndarray = eqx.field(converter=as_float_array)
    plane: str = eqx.field(static=True, default="fixed")
    plane_angle_rad: jnp.ndarray = eqx.field(converter=as_float_array, default=0.0)

    def __check_init__(self):
        if self.plane not in ("fixed", "random"):
            raise ValueError(f"AngleDispersion.plane must be 'fixed' or 'random', got {self.plane!r}")
        alpha0 = concrete_or_none(self.alpha0_rad)
        if alpha0 is not None and (alpha0.shape != () or not (0.0 <= alpha0 <= math.pi)):
            raise ValueError(f"AngleDispersion.alpha0_rad must be a scalar in [0, pi], got {alpha0}")
        plane_angle = concrete_or_none(self.plane_angle_rad)
        if plane_angle is not None and (plane_angle.shape != () or not np.isfinite(plane_angle)):
            raise ValueError(f"AngleDispersion.plane_angle_rad must be a finite scalar, got {plane_angle}")

    def sample(self, key):
        if self.plane == "random":
            plane_angle = jax.random.uniform(key, (), minval=0.0, maxval=2.0 * math.pi)
        else:
            plane_angle = self.plane_angle_rad
        return self.alpha0_rad, plane_angle


class TipOff(eqx.Module):
    """Initial conditions of one realisation: ``sample(key) -> (α0, plane angle, ω0 (3,))``.

    The key is split into an angle key and a rate key, so the rates drawn for a given key do not
    depend on whether the plane angle is random. The result feeds
    ``initial_state(model, alpha0, rates, rates_frame=tip_off.frame, plane_angle_rad=plane)``.
    """

    rates: AbstractRateDispersion
    angle: AngleDispersion

    @property
    def frame(self) -> str:
        """Frame the sampled rates are relative to (``"orbital"`` or ``"inertial"``)."""
        return self.rates.frame

    def sample(self, key):
        key_angle, key_rates = jax.random.split(key)
        alpha0, plane_angle = self.angle.sample(key_angle)
        return alpha0, plane_angle, self.rates.sample(key_rates)


def sample_batch(tip_off: TipOff, seed, indices, stream: str = "tip_off"):
    """Draws of realisations ``indices`` (1-D integers): ``(α0 (n,), plane (n,), ω0 (n, 3))``.

    ``vmap`` of :meth:`TipOff.sample` over :func:`realisation_key` — row ``j`` is realisation
    ``indices[j]`` bit for bit, whatever else is in the batch. Not jitted here: call it inside the
    chunk's compiled function (or wrap it with ``eqx.filter_jit``).
    """
    keys = realisation_keys(seed, stream, indices)
    return jax.vmap(tip_off.sample)(keys)
