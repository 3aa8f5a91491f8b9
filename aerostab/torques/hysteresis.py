r"""Hysteresis rods (``docs/models.md#torques``): soft-magnetic rods that damp the rotation relative to the field.

A rod of axis ``n`` (unit, body axes) sees the component ``B_τ = B·n`` of the geomagnetic
induction [T], i.e. the external field strength ``H = B_τ/μ0`` [A/m] along it. Its material
runs around a hysteresis loop ``B_rod(H)`` [T] — the ascending branch while ``H`` grows, the
descending one while it falls — and the rod carries the dipole

    ``m = count·V·B_rod/μ0 · n``    [A·m²]

(``μ0 M ≈ B_rod`` because ``B_rod/μ0 ≫ H`` in a soft rod: ``μ0 H/B_rod ~ 1e-4``). The torque is
``m × B`` (:mod:`aerostab.torques.magnetic`).

**Energy.** For a body turning in a field fixed in inertial space, ``dB_B/dt = −ω × B_B`` and the
power of the rod's torque is ``M·ω = (m × B)·ω = m·dB_B/dt``. Over a cycle of ``B_τ`` the
torque does the work ``∮ m dB_τ = V ∮ B_rod dH = −V ∮ H dB_rod`` on the body, i.e. the body loses
``V`` times the area of the loop traversed (counter-clockwise in the (H, B) plane) — the rods'
damping (tests/unit/test_hysteresis.py checks this bookkeeping against closed forms and quadrature).

Both models below are *memoryless*: the rod's state is the limiting (major) loop's branch
chosen by ``sign(dB_τ/dt)``, so the dipole is a function of ``(B_B, dB_B/dt)`` only and adds
no state to the equations of motion. At a reversal of ``B_τ`` the rod jumps between branches at
constant ``H`` (a vertical segment of the loop). Real rods driven below saturation run on minor
loops, which these models replace by the major loop's branches: they over-estimate the loss per
cycle there. (Flatley & Henretty's full model follows minor loops by integrating ``dB/dH`` with
``B_rod`` as a state; it is not implemented here.)

Models
------

:class:`HysteresisRod` — the paper's parallelogram model::

    m = (μ·V·B_r/(μ0·H_c))·(B_τ/μ0 − H_c·sign(Ḃ_τ))·n

*Units.* ``μ0·H_c`` [N/A²·A/m = N/(A·m) = T], so ``B_r/(μ0 H_c)`` is dimensionless and the
prefactor ``μ V B_r/(μ0 H_c)`` is in m³; ``B_τ/μ0`` [T·A²/N = A/m] and ``H_c`` [A/m] match, and
``m`` is in m³·A/m = A·m². The formula is dimensionally consistent.

*Physics.* In loop form it reads ``B_rod = μ0 m/V = (μ B_r/H_c)(H − H_c sign Ḣ)``: straight
branches of slope ``μ B_r/H_c`` crossing ``B_rod = 0`` at ``H = ±H_c`` — the coercive force is
``H_c`` as it should be, but the remanence (``B_rod`` at ``H = 0``) is ``μ·B_r``, not ``B_r``. The
standard parallelogram loop through ``(±H_c, 0)`` and ``(0, ±B_r)`` is the case ``μ = 1``: its
slope ``B_r/H_c`` (relative differential permeability ``B_r/(μ0 H_c)``) already *is* the rod's
permeability, so the factor ``μ`` counts it twice. We keep the formula as written, with ``μ`` a
parameter (a user reproducing the paper sets its value); the presets and the default use
``μ = 1``, the physically consistent reading, with the rod's *apparent* ``B_r``, ``H_c`` (below).

*Saturation* (not in the paper's formula; a real rod saturates): the linear induction
``B_lin = (μ B_r/H_c)(H − H_c s)`` is limited smoothly, ``B_rod = B_s tanh(B_lin/B_s)``. tanh
keeps ``|B_rod| < B_s``, is the identity to first order (``B_lin = B_s/2`` is lowered by 8 %,
``B_lin = B_s`` by 24 %) and is smooth for integration and gradients. ``saturation_T=None``
gives the paper's unsaturated formula exactly.

:class:`FlatleyHenrettyRod` — the arctangent limiting loop of T. W. Flatley and D. A. Henretty,
"A magnetic hysteresis model", Flight Mechanics/Estimation Theory Symposium, NASA Goddard Space
Flight Center, 1995 (the model of most CubeSat passive-magnetic studies)::

    B_rod(H) = (2 B_s/π) arctan(k (H − H_c s)),    k = tan(π B_r/(2 B_s))/H_c,

``s = +1`` on the ascending branch, ``−1`` on the descending one. The loop passes through
``(±H_c, 0)`` and ``(0, ±B_r)`` and saturates at ``±B_s`` by construction (needs ``B_r < B_s``).
``H`` is the external field along the rod, ``B_τ/μ0``, by default: with the rod's apparent
(measured-on-the-rod) loop parameters the demagnetisation is already inside the loop. With bulk
material parameters give a ``demagnetising_factor`` ``N`` instead: the internal field then solves
``H_ext = H_in + N·B_rod(H_in)/μ0`` (``M ≈ B_rod/μ0``), a monotone equation solved by bisection
plus one Newton step (so that gradients are those of the implicit function), and the loop in
``H_ext`` is sheared — same coercive force, lower remanence, saturation only at
``|H_ext| ≳ N B_s/μ0``. :func:`prolate_spheroid_demagnetising_factor` gives ``N`` of the
ellipsoid that approximates a rod (``N ≈ 4.7e-4`` for length/width 95).

The smoothed sign
-----------------

``sign(Ḃ_τ)`` is replaced by ``tanh(Ḃ_τ/ε)`` so that the right-hand side and its gradients stay
defined. CubeSat field rates are ``|Ḃ| ~ 2ω|B|``: ``~1e-7`` T/s at orbital rate (ω ≈ 1.1e-3 rad/s,
``|B| ≈ 3e-5`` T, the slowest case that matters) up to ``1e-5`` T/s when tumbling at tens of
°/s. The default ``ε = 1e-9`` T/s is two orders below the slowest of these. For a drive
``B_τ = B0 cos ωt`` the branch switch then lasts ``~ε/(B0 ω²)`` around each reversal (≈ 25 s of a
1.5 h orbit-rate cycle, ≈ 1 ms at 10 °/s) and the loop area — the dissipated energy — is lower
than the hard-sign model's by the relative amount ``(π²/24)(ε/(B0 ω))²`` (for the parallelogram:
near a reversal ``Ḃ_τ ≈ −B0ω²t``, and ``∫ t (sign t − tanh(t/τ)) dt = π²τ²/12`` with
``τ = ε/(B0ω²)``), i.e. below 5e-5 for all rates of interest (the tests measure it). Far from
reversals ``tanh`` equals ±1 to machine precision: the model is the hard one there.

Parameters from published CubeSat designs
-----------------------------------------

:data:`ROD_LOOPS` (loop parameters) with :data:`CUBESAT_ROD_VOLUME_M3` (a 1 mm × 1 mm × 95 mm
rod) — see each preset's ``source``. HyMu-80 (a Ni-Fe-Mo permalloy) is the material of almost
all CubeSat rods.
"""

import abc
import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from aerostab import components, constants
from aerostab.checks import concrete_or_none
from aerostab.torques.magnetic import AbstractMagneticDipole, AbstractMagneticTorque
from aerostab.torques.rod_loops import (  # noqa: F401 - re-exported with the rod models
    CUBESAT_ROD_LENGTH_M,
    CUBESAT_ROD_VOLUME_M3,
    CUBESAT_ROD_WIDTH_M,
    ROD_LOOPS,
    RodLoop,
)

#: Default width ε of the smoothed sign ``tanh(Ḃ_τ/ε)`` [T/s] (see the module docstring).
DEFAULT_SIGN_SMOOTHING_T_S = 1e-9

#: Bisection steps of the demagnetisation solve (bracket ~3e2 in ``k·H`` units → 2e-17).
_BISECTION_STEPS = 64


def smooth_sign(x, width):
    """``tanh(x/width)``: a sign that is smooth over ``|x| ≲ width`` and ±1 (to round-off) beyond ~20 widths."""
    return jnp.tanh(x / width)


def prolate_spheroid_demagnetising_factor(aspect_ratio):
    r"""Demagnetising factor along the long axis of a prolate spheroid of length/diameter ``m ≥ 1``.

    With the eccentricity ``e = √(1 − 1/m²)``: ``N = ((1 − e²)/e²)(artanh(e)/e − 1)`` (Osborn,
    Phys. Rev. 67, 351 (1945)); ``N = 1/3`` for a sphere and ``≈ (ln 2m − 1)/m²`` for a long rod.
    Near the sphere the series ``(1 − e²)(1/3 + e²/5 + e⁴/7 + …)`` avoids the cancellation. A
    cylinder's (fluxmetric) factor is of the same order; the ellipsoid is the usual approximation
    for a rod.
    """
    m = jnp.asarray(aspect_ratio, dtype=float)
    e2 = 1.0 - 1.0 / (m * m)
    near_sphere = e2 < 0.05**2
    e2_far = jnp.where(near_sphere, 0.25, e2)  # keeps the unused branch (and its gradient) finite
    e = jnp.sqrt(e2_far)
    direct = (1.0 - e2_far) / e2_far * (jnp.arctanh(e) / e - 1.0)
    series = (1.0 - e2) * sum(e2**n / (2 * n + 3) for n in range(6))
    return jnp.where(near_sphere, series, direct)


def _check_positive(name, value):
    concrete = concrete_or_none(value)
    if concrete is not None and not (concrete.shape == () and np.isfinite(concrete) and concrete > 0):
        raise ValueError(f"{name} must be a positive finite scalar, got {concrete}")


def _unit_axis(axis_B):
    axis = jnp.asarray(axis_B, dtype=float)
    if axis.shape != (3,):
        raise ValueError(f"rod axis_B must have shape (3,), got {axis.shape}")
    return axis / jnp.sqrt(jnp.sum(axis * axis))


def _log_cosh(x):
    """``log cosh x`` without overflow."""
    a = jnp.abs(x)
    return a + jnp.log1p(jnp.exp(-2.0 * a)) - math.log(2.0)


def _arctan_antiderivative(u):
    """``∫ arctan u du = u arctan u − ½ log(1 + u²)``."""
    return u * jnp.arctan(u) - 0.5 * jnp.log1p(u * u)


class AbstractHysteresisRod(AbstractMagneticDipole):
    """A rod along ``axis_B`` whose induction ``B_rod`` [T] runs around a hysteresis loop.

    Subclasses give :meth:`branch_induction_T` (the loop); the dipole is
    ``count·V·B_rod/μ0·n`` [A·m²] with the branch picked by the smoothed sign of ``Ḃ_τ``.
    """

    axis_B: eqx.AbstractVar[jnp.ndarray]
    volume_m3: eqx.AbstractVar[jnp.ndarray]
    count: eqx.AbstractVar[int]
    sign_smoothing_T_s: eqx.AbstractVar[float]
    vacuum_permeability_N_A2: eqx.AbstractVar[float]

    @abc.abstractmethod
    def branch_induction_T(self, field_strength_A_m, branch):
        """The loop: ``B_rod`` [T] at the external field ``H`` [A/m] along the rod on ``branch``.

        ``branch`` is ``+1`` on the ascending branch (H increasing), ``−1`` on the descending one;
        values in between (the smoothed sign) interpolate the branch offset.
        """

    @abc.abstractmethod
    def cycle_energy_J(self, field_amplitude_T):
        """Energy dissipated per cycle [J] when ``B_τ`` runs between ``±field_amplitude_T`` (hard sign).

        ``count·V·∮ H dB_rod = count·V·∫_{−H0}^{H0} (B_desc − B_asc) dH``, ``H0 = B0/μ0``: the area of
        the modelled loop, in closed form.
        """

    def field_strength_A_m(self, field_B):
        """External field strength along the rod ``H = (B·n)/μ0`` [A/m]."""
        axis = components.split(self.axis_B)
        return components.dot(axis, components.split(field_B)) / self.vacuum_permeability_N_A2

    def branch(self, field_rate_B):
        """The smoothed ``sign(Ḃ_τ)``, ``tanh((Ḃ·n)/ε)`` ∈ (−1, 1)."""
        rate_along = components.dot(components.split(self.axis_B), components.split(field_rate_B))
        return smooth_sign(rate_along, self.sign_smoothing_T_s)

    def induction_T(self, field_B, field_rate_B):
        """The rod's induction ``B_rod`` [T] in the body field ``B_B`` [T] changing at ``dB_B/dt`` [T/s]."""
        return self.branch_induction_T(self.field_strength_A_m(field_B), self.branch(field_rate_B))

    def dipole_B(self, field_B, field_rate_B):
        """Dipole ``count·V·B_rod/μ0·n`` [A·m²], body axes (3,) (or (3, …) for stacked fields)."""
        magnitude = self.count * self.volume_m3 * self.induction_T(field_B, field_rate_B)
        magnitude = magnitude / self.vacuum_permeability_N_A2
        return components.stack(components.scale(magnitude, components.split(self.axis_B)))


class HysteresisRod(AbstractHysteresisRod):
    r"""The paper's parallelogram rod, with tanh saturation and a smoothed sign.

    ``B_rod = B_s tanh(B_lin/B_s)``, ``B_lin = (μ B_r/H_c)(B_τ/μ0 − H_c tanh(Ḃ_τ/ε))``, so that without
    saturation ``m = (μ V B_r/(μ0 H_c))(B_τ/μ0 − H_c sign Ḃ_τ) n`` exactly as in the paper. See the
    module docstring for the units and for why ``μ = 1`` (the default) is the consistent reading.

    Attributes:
        axis_B: unit rod axis in body axes (normalised on construction).
        volume_m3: volume of one rod [m³].
        relative_permeability: the paper's ``μ`` [-] (1: the standard parallelogram loop).
        remanence_T: ``B_r`` [T].
        coercive_force_A_m: ``H_c`` [A/m].
        saturation_T: ``B_s`` [T], or ``None`` for the paper's unsaturated formula.
        count: number of identical rods along this axis (static; their dipoles add).
        sign_smoothing_T_s: ε of ``tanh(Ḃ_τ/ε)`` [T/s] (static).
        vacuum_permeability_N_A2: μ0 [N/A²] (static; the paper's 1.2566e-6 by default).
    """

    axis_B: jnp.ndarray
    volume_m3: jnp.ndarray
    relative_permeability: jnp.ndarray
    remanence_T: jnp.ndarray
    coercive_force_A_m: jnp.ndarray
    saturation_T: jnp.ndarray | None
    count: int = eqx.field(static=True)
    sign_smoothing_T_s: float = eqx.field(static=True)
    vacuum_permeability_N_A2: float = eqx.field(static=True)

    def __init__(
        self,
        axis_B,
        volume_m3=CUBESAT_ROD_VOLUME_M3,
        relative_permeability=1.0,
        remanence_T=ROD_LOOPS["hymu80_apparent"].remanence_T,
        coercive_force_A_m=ROD_LOOPS["hymu80_apparent"].coercive_force_A_m,
        saturation_T=ROD_LOOPS["hymu80_apparent"].saturation_T,
        count=1,
        sign_smoothing_T_s=DEFAULT_SIGN_SMOOTHING_T_S,
        vacuum_permeability_N_A2=constants.VACUUM_PERMEABILITY_N_A2,
    ):
        self.axis_B = _unit_axis(axis_B)
        self.volume_m3 = jnp.asarray(volume_m3, dtype=float)
        self.relative_permeability = jnp.asarray(relative_permeability, dtype=float)
        self.remanence_T = jnp.asarray(remanence_T, dtype=float)
        self.coercive_force_A_m = jnp.asarray(coercive_force_A_m, dtype=float)
        self.saturation_T = None if saturation_T is None else jnp.asarray(saturation_T, dtype=float)
        self.count = int(count)
        self.sign_smoothing_T_s = float(sign_smoothing_T_s)
        self.vacuum_permeability_N_A2 = float(vacuum_permeability_N_A2)

    def __check_init__(self):
        for name in ("volume_m3", "relative_permeability", "remanence_T", "coercive_force_A_m"):
            _check_positive(f"HysteresisRod.{name}", getattr(self, name))
        if self.saturation_T is not None:
            _check_positive("HysteresisRod.saturation_T", self.saturation_T)
        if self.count < 1 or self.sign_smoothing_T_s <= 0:
            raise ValueError(
                f"HysteresisRod needs count ≥ 1 and sign_smoothing_T_s > 0, got {self.count}, {self.sign_smoothing_T_s}"
            )

    @classmethod
    def from_loop(cls, loop, axis_B, volume_m3=CUBESAT_ROD_VOLUME_M3, **kwargs):
        """A rod with the loop parameters of a :class:`RodLoop` (e.g. ``ROD_LOOPS["hymu80_apparent"]``); ``kwargs``
        set the other attributes (or override a loop parameter, e.g. ``saturation_T=None``)."""
        loop_kwargs = dict(
            remanence_T=loop.remanence_T, coercive_force_A_m=loop.coercive_force_A_m, saturation_T=loop.saturation_T
        )
        return cls(axis_B, volume_m3, **(loop_kwargs | kwargs))

    def branch_induction_T(self, field_strength_A_m, branch):
        linear = self.relative_permeability * self.remanence_T * (field_strength_A_m / self.coercive_force_A_m - branch)
        if self.saturation_T is None:
            return linear
        return self.saturation_T * jnp.tanh(linear / self.saturation_T)

    def cycle_energy_J(self, field_amplitude_T):
        r"""Loop energy per cycle [J] (hard sign), closed form.

        Branch slope ``a = μ B_r/H_c``; without saturation the loop is a parallelogram of width
        ``2H0`` between its vertical sides, each of height ``2 a H_c``: area ``4 a H_c H0 = 4 μ B_r H0``
        [J/m³]. With ``B_s``: ``∫(tanh(c(H+H_c)) − tanh(c(H−H_c))) dH`` with ``c = a/B_s`` gives
        ``(2B_s/c)(log cosh c(H0+H_c) − log cosh c(H0−H_c))``.
        """
        field_max = jnp.asarray(field_amplitude_T, dtype=float) / self.vacuum_permeability_N_A2
        slope = self.relative_permeability * self.remanence_T / self.coercive_force_A_m
        if self.saturation_T is None:
            area = 4.0 * slope * self.coercive_force_A_m * field_max
        else:
            c = slope / self.saturation_T
            hc = self.coercive_force_A_m
            area = 2.0 * self.saturation_T / c * (_log_cosh(c * (field_max + hc)) - _log_cosh(c * (field_max - hc)))
        return self.count * self.volume_m3 * area


class FlatleyHenrettyRod(AbstractHysteresisRod):
    r"""Flatley–Henretty arctangent limiting loop, with a smoothed branch sign and optional demagnetisation.

    ``B_rod = (2B_s/π) arctan(k(H_in − H_c s))``, ``k = tan(πB_r/(2B_s))/H_c``, ``s = tanh(Ḃ_τ/ε)``;
    ``H_in = B_τ/μ0`` without ``demagnetising_factor``, else the solution of
    ``B_τ/μ0 = H_in + N B_rod(H_in)/μ0``. See the module docstring.

    Attributes:
        axis_B: unit rod axis in body axes (normalised on construction).
        volume_m3: volume of one rod [m³].
        remanence_T: ``B_r`` [T] (< ``B_s``).
        coercive_force_A_m: ``H_c`` [A/m].
        saturation_T: ``B_s`` [T].
        demagnetising_factor: ``N`` [-] of the rod along its axis, or ``None`` (loop parameters are
            the rod's apparent ones; ``H_in = H_ext``).
        count: number of identical rods along this axis (static; their dipoles add).
        sign_smoothing_T_s: ε of ``tanh(Ḃ_τ/ε)`` [T/s] (static).
        vacuum_permeability_N_A2: μ0 [N/A²] (static).
    """

    axis_B: jnp.ndarray
    volume_m3: jnp.ndarray
    remanence_T: jnp.ndarray
    coercive_force_A_m: jnp.ndarray
    saturation_T: jnp.ndarray
    demagnetising_factor: jnp.ndarray | None
    count: int = eqx.field(static=True)
    sign_smoothing_T_s: float = eqx.field(static=True)
    vacuum_permeability_N_A2: float = eqx.field(static=True)

    def __init__(
        self,
        axis_B,
        volume_m3=CUBESAT_ROD_VOLUME_M3,
        remanence_T=ROD_LOOPS["hymu80_apparent"].remanence_T,
        coercive_force_A_m=ROD_LOOPS["hymu80_apparent"].coercive_force_A_m,
        saturation_T=ROD_LOOPS["hymu80_apparent"].saturation_T,
        demagnetising_factor=None,
        count=1,
        sign_smoothing_T_s=DEFAULT_SIGN_SMOOTHING_T_S,
        vacuum_permeability_N_A2=constants.VACUUM_PERMEABILITY_N_A2,
    ):
        self.axis_B = _unit_axis(axis_B)
        self.volume_m3 = jnp.asarray(volume_m3, dtype=float)
        self.remanence_T = jnp.asarray(remanence_T, dtype=float)
        self.coercive_force_A_m = jnp.asarray(coercive_force_A_m, dtype=float)
        self.saturation_T = jnp.asarray(saturation_T, dtype=float)
        self.demagnetising_factor = None if demagnetising_factor is None else jnp.asarray(demagnetising_factor, float)
        self.count = int(count)
        self.sign_smoothing_T_s = float(sign_smoothing_T_s)
        self.vacuum_permeability_N_A2 = float(vacuum_permeability_N_A2)

    def __check_init__(self):
        for name in ("volume_m3", "remanence_T", "coercive_force_A_m", "saturation_T"):
            _check_positive(f"FlatleyHenrettyRod.{name}", getattr(self, name))
        remanence, saturation = concrete_or_none(self.remanence_T), concrete_or_none(self.saturation_T)
        if remanence is not None and saturation is not None and not remanence < saturation:
            raise ValueError(f"FlatleyHenrettyRod needs remanence_T < saturation_T, got {remanence} ≥ {saturation}")
        demag = concrete_or_none(self.demagnetising_factor)
        if demag is not None and not (demag.shape == () and 0.0 <= demag < 1.0):
            raise ValueError(f"FlatleyHenrettyRod.demagnetising_factor must be in [0, 1), got {demag}")
        if self.count < 1 or self.sign_smoothing_T_s <= 0:
            raise ValueError(
                f"FlatleyHenrettyRod needs count ≥ 1 and sign_smoothing_T_s > 0, got {self.count}, "
                f"{self.sign_smoothing_T_s}"
            )

    @classmethod
    def from_loop(cls, loop, axis_B, volume_m3=CUBESAT_ROD_VOLUME_M3, **kwargs):
        """A rod with the loop parameters of a :class:`RodLoop` (e.g. ``ROD_LOOPS["hymu80_apparent"]``); ``kwargs``
        set the other attributes (or override a loop parameter)."""
        loop_kwargs = dict(
            remanence_T=loop.remanence_T, coercive_force_A_m=loop.coercive_force_A_m, saturation_T=loop.saturation_T
        )
        return cls(axis_B, volume_m3, **(loop_kwargs | kwargs))

    @property
    def loop_constant_m_A(self):
        """``k = tan(π B_r/(2 B_s))/H_c`` [m/A]."""
        return jnp.tan(0.5 * math.pi * self.remanence_T / self.saturation_T) / self.coercive_force_A_m

    def _arctan_argument(self, field_strength_A_m, branch):
        """``x = k(H_in − H_c s)`` with ``B_rod = (2B_s/π) arctan x``, for the external field ``H``."""
        k = self.loop_constant_m_A
        offset = self.coercive_force_A_m * branch
        if self.demagnetising_factor is None:
            return k * (field_strength_A_m - offset)
        # H_ext = x/k + H_c s + c·arctan x, c = N·(2B_s/π)/μ0: increasing in x. Bracket from |arctan| < π/2.
        c = self.demagnetising_factor * 2.0 * self.saturation_T / (math.pi * self.vacuum_permeability_N_A2)

        def residual(x, field, offset, k, c):
            return x / k + offset + c * jnp.arctan(x) - field

        def bisection(field, offset, k, c):
            def step(_, bracket):
                low, high = bracket
                middle = 0.5 * (low + high)
                above = residual(middle, field, offset, k, c) > 0.0
                return jnp.where(above, low, middle), jnp.where(above, middle, high)

            half_width = 0.5 * math.pi * c
            bracket = (k * (field - offset - half_width), k * (field - offset + half_width))
            low, high = jax.lax.fori_loop(0, _BISECTION_STEPS, step, bracket)
            return 0.5 * (low + high)

        args = (field_strength_A_m, offset, k, c)
        x0 = bisection(*jax.lax.stop_gradient(args))
        # one Newton step from the converged root: the value is unchanged, the derivatives become those of
        # the implicit function x(H, params) (∂x/∂θ = −(∂r/∂θ)/(∂r/∂x)).
        return x0 - residual(x0, *args) / (1.0 / k + c / (1.0 + x0 * x0))

    def branch_induction_T(self, field_strength_A_m, branch):
        x = self._arctan_argument(field_strength_A_m, branch)
        return (2.0 / math.pi) * self.saturation_T * jnp.arctan(x)

    def cycle_energy_J(self, field_amplitude_T):
        r"""Loop energy per cycle [J] (hard sign), closed form.

        By the symmetry ``B_desc(H) = −B_asc(−H)`` the area is ``−2∫_{−H0}^{H0} B_asc dH_ext``. Along a
        branch ``dH_ext = dH_in + (N/μ0) dB``, so ``∫B dH_ext = ∫B dH_in + (N/2μ0)[B²]``, and
        ``∫B dH_in = (2B_s/(πk))[F(x)]`` with ``F(u) = u arctan u − ½ log(1+u²)``, ``x`` the arctan
        argument at the end points. Without demagnetisation this is
        ``(4B_s/(πk))(F(k(H0+H_c)) − F(k(H0−H_c)))`` [J/m³].
        """
        field_max = jnp.asarray(field_amplitude_T, dtype=float) / self.vacuum_permeability_N_A2
        k = self.loop_constant_m_A
        x_low = self._arctan_argument(-field_max, 1.0)
        x_high = self._arctan_argument(field_max, 1.0)
        scale = 2.0 * self.saturation_T / math.pi
        integral = scale / k * (_arctan_antiderivative(x_high) - _arctan_antiderivative(x_low))
        if self.demagnetising_factor is not None:
            b_low, b_high = scale * jnp.arctan(x_low), scale * jnp.arctan(x_high)
            integral = integral + self.demagnetising_factor / (2.0 * self.vacuum_permeability_N_A2) * (
                b_high**2 - b_low**2
            )
        return self.count * self.volume_m3 * (-2.0 * integral)


class HysteresisRods(AbstractMagneticDipole):
    """A set of rods: their dipoles add (mutual interaction neglected).

    Attributes:
        rods: tuple of :class:`AbstractHysteresisRod`.
    """

    rods: tuple

    def __init__(self, rods):
        self.rods = tuple(rods)

    @classmethod
    def along_axes(cls, rod, axes_B, rods_per_axis=1):
        """Copies of ``rod`` along each of ``axes_B`` (e.g. body y and z), ``rods_per_axis`` rods on each."""
        return cls(
            tuple(dataclasses.replace(rod, axis_B=axis, count=rods_per_axis) for axis in np.asarray(axes_B, float))
        )

    def dipole_B(self, field_B, field_rate_B):
        """Total rod dipole [A·m²], body axes."""
        total = jnp.zeros_like(jnp.asarray(field_B, dtype=float))
        for rod in self.rods:
            total = total + rod.dipole_B(field_B, field_rate_B)
        return total

    def cycle_energy_J(self, field_amplitudes_T):
        """Sum of the rods' loop energies per cycle [J] for per-rod amplitudes of ``B_τ`` [T]."""
        amplitudes = jnp.broadcast_to(jnp.asarray(field_amplitudes_T, dtype=float), (len(self.rods),))
        return sum(rod.cycle_energy_J(amplitudes[i]) for i, rod in enumerate(self.rods))


class HysteresisTorque(AbstractMagneticTorque):
    """Torque ``m_rod × B`` [N·m] of hysteresis rods in the field of the environment sample.

    The rods' dipole is ``rods.dipole_B(env.field_B, env.field_rate_B)``: the branch of each rod's
    loop follows the body-frame rate of the field (``field_rate_B = C_BN dB_N/dt − ω × B_B``).

    Attributes:
        rods: a :class:`HysteresisRods` (or a single :class:`AbstractHysteresisRod`).
    """

    rods: AbstractMagneticDipole

    def __init__(self, rods):
        if isinstance(rods, AbstractHysteresisRod):
            rods = HysteresisRods((rods,))
        if not isinstance(rods, HysteresisRods):
            raise TypeError(f"HysteresisTorque needs HysteresisRods or a hysteresis rod, got {type(rods).__name__}")
        self.rods = rods

    def __call__(self, t, state, env, spacecraft):
        return self.rods.torque_B(env.field_B, env.field_rate_B)
