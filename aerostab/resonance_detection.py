"""Resonances found in the motion itself: ω and λ from a simulated α(t), φ(t), the detunings of (17)
and the jumps of the α envelope (``docs/models.md#resonances``). numpy only: post-processing of a
kept history (e.g. a ``trajectory`` study's output).

Estimators, on samples ``t`` [s], α [rad] and the spin angle φ [rad]
(:func:`aerostab.dynamics.angle_of_attack_and_spin`):

- **extrema of α**: sign changes of the sampled slope, each refined by the vertex of the parabola
  through the three samples around it (error O(Δt³) for a smooth extremum);
- **oscillation frequency ω**: ``2π/(t_{k+1} − t_k)`` between successive maxima of α, at the
  midpoint of each period (the exact ``πβ/K`` of the elliptic solution (13) for the Lagrange top);
- **mean spin rate λ**: the mean rate of the unwrapped φ over the same period,
  ``(φ(t_{k+1}) − φ(t_k))/(t_{k+1} − t_k)`` (φ interpolated linearly at the refined maxima; the
  small-α limit is (15));
- **envelope**: α at each maximum (the swing of that period) and at the minima;
- **detunings** ``m ω − n λ`` of each relation (17) of :data:`aerostab.analytic.resonance.RESONANCE_RELATIONS`;
- **jumps**: the envelope changes by more than ``threshold_deg`` within ``window_s``; reported with
  the time, the envelope before and after, and the relation the motion dwelt at before it: the one
  whose relative detuning ``|m ω − n λ|/(|m| ω)`` has the smallest median over the periods of the
  ``window_s`` before the jump, if that median is below ``RELATION_TOLERANCE``. (Not the relation
  whose detuning changes sign nearest the jump: after the jump α passes close to 0, λ of single
  periods flips by a turn per period, and every detuning changes sign there.)

φ is undefined where α passes through 0 (the flow along body x), and close to it φ turns fast: a
step of more than a quarter turn between two samples is not resolved (the unwrapping may have gone
either way), so λ of that period is NaN, and so are its detunings; sample more finely to resolve it.
Tested against the Lagrange top's elliptic solution in ``tests/unit/test_resonance_detection.py``.
"""

import math
from typing import NamedTuple

import numpy as np

#: ``(name, m, n)`` of the resonance relations (17), as :data:`aerostab.analytic.resonance.RESONANCE_RELATIONS`
#: (repeated here without JAX: tests check that the two agree).
RELATIONS = (
    ("omega=-4lambda", 1, -4),
    ("3omega=4lambda", 3, 4),
    ("omega=2lambda", 1, 2),
    ("omega=4lambda", 1, 4),
)


class Extrema(NamedTuple):
    """Refined extrema of a sampled signal: times [s] and values."""

    t: np.ndarray
    value: np.ndarray


def extrema(t, x, kind: str = "max") -> Extrema:
    """Local maxima (``kind="max"``) or minima of samples ``x(t)``, refined by a parabola through three samples."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    sign = 1.0 if kind == "max" else -1.0
    y = sign * x
    inner = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    h0, h2 = t[inner - 1] - t[inner], t[inner + 1] - t[inner]
    r0, r2 = y[inner - 1] - y[inner], y[inner + 1] - y[inner]
    # y ≈ y1 + b (t − t1) + c (t − t1)² through the three samples; the vertex at t1 − b/(2c)
    c = (r2 / h2 - r0 / h0) / (h2 - h0)
    b = r2 / h2 - c * h2
    curved = c < 0.0
    dt = np.where(curved, np.clip(-b / (2.0 * np.where(curved, c, -1.0)), h0, h2), 0.0)
    peak = y[inner] + b * dt + c * dt * dt
    return Extrema(t[inner] + dt, sign * np.where(curved, peak, y[inner]))


class MotionFrequencies(NamedTuple):
    """Per α period (between successive maxima): midpoint time, ω, λ and the envelope.

    Attributes:
        t_s: midpoint of each period [s].
        omega_rad_s: oscillation frequency ω [rad/s].
        lambda_rad_s: mean spin rate λ [rad/s].
        alpha_max_rad: α at the maximum that ends the period [rad] (the envelope).
        alpha_min_rad: the smallest α within the period [rad].
        maxima: the refined maxima of α.
    """

    t_s: np.ndarray
    omega_rad_s: np.ndarray
    lambda_rad_s: np.ndarray
    alpha_max_rad: np.ndarray
    alpha_min_rad: np.ndarray
    maxima: Extrema


def motion_frequencies(t, alpha, phi) -> MotionFrequencies:
    """ω, λ and the α envelope per period of a sampled motion (module notes). Needs ≥ 2 maxima of α."""
    t, alpha = np.asarray(t, dtype=float), np.asarray(alpha, dtype=float)
    phi_unwrapped = np.unwrap(np.asarray(phi, dtype=float))
    maxima = extrema(t, alpha, "max")
    if maxima.t.size < 2:
        raise ValueError(f"need at least two maxima of α to measure a period, found {maxima.t.size}")
    start, stop = maxima.t[:-1], maxima.t[1:]
    period = stop - start
    phi_at = np.interp(maxima.t, t, phi_unwrapped)
    # a step of φ over a quarter turn between two samples is not resolved (α passed close to 0):
    # the unwrapped φ may have gone either way, so λ of that period is unknown (NaN)
    unresolved = t[1:][np.abs(np.diff(phi_unwrapped)) > 0.5 * math.pi]
    blind = np.array([np.any((unresolved > a) & (unresolved <= b)) for a, b in zip(start, stop, strict=True)])
    minima = extrema(t, alpha, "min")
    alpha_min = np.array(
        [
            np.min(minima.value[(minima.t > a) & (minima.t < b)], initial=np.inf)
            if np.any((minima.t > a) & (minima.t < b))
            else np.min(alpha[(t >= a) & (t <= b)])
            for a, b in zip(start, stop, strict=True)
        ]
    )
    return MotionFrequencies(
        t_s=0.5 * (start + stop),
        omega_rad_s=2.0 * math.pi / period,
        lambda_rad_s=np.where(blind, np.nan, np.diff(phi_at) / period),
        alpha_max_rad=maxima.value[1:],
        alpha_min_rad=alpha_min,
        maxima=maxima,
    )


def detunings(frequencies: MotionFrequencies) -> dict[str, np.ndarray]:
    """``m ω − n λ`` [rad/s] per period for each relation (17) (name → array)."""
    return {name: m * frequencies.omega_rad_s - n * frequencies.lambda_rad_s for name, m, n in RELATIONS}


#: A jump is attributed to a relation (17) only where the motion before it kept the relation's
#: relative detuning ``|m ω − n λ|/(|m| ω)`` below this (median over the window before the jump).
RELATION_TOLERANCE = 0.1


class Jump(NamedTuple):
    """An amplitude jump of α: where it happens, the envelope before and after, and the resonance before it.

    ``relative_detuning`` is the median ``|m ω − n λ|/(|m| ω)`` of ``relation`` over the window
    before the jump (of the closest relation when none is within :data:`RELATION_TOLERANCE`;
    NaN when λ is unresolved throughout), ``omega_over_lambda`` the median ω/λ there: it names a
    combination outside (17) when ``relation`` is None.
    """

    t_s: float
    envelope_before_deg: float
    envelope_after_deg: float
    relation: str | None
    relative_detuning: float
    omega_over_lambda: float


def amplitude_jumps(frequencies: MotionFrequencies, threshold_deg: float, window_s: float) -> list[Jump]:
    """Jumps of the envelope (α at the maxima) by more than ``threshold_deg`` within ``window_s``.

    For each period end k, the envelope is compared with the one ``window_s`` earlier; a run of
    periods that exceed the threshold is one jump, reported at its first period. ``relation`` is the
    relation (17) the motion dwelt at over the ``window_s`` before the jump (module notes; None when
    no relative detuning stayed below :data:`RELATION_TOLERANCE`).
    """
    t = frequencies.t_s
    envelope = np.rad2deg(frequencies.alpha_max_rad)
    relative = {
        name: np.abs(m * frequencies.omega_rad_s - n * frequencies.lambda_rad_s) / (abs(m) * frequencies.omega_rad_s)
        for name, m, n in RELATIONS
    }
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = frequencies.omega_rad_s / frequencies.lambda_rad_s
    jumps, k = [], 0
    while k < t.size:
        earlier = np.flatnonzero(t <= t[k] - window_s)
        if earlier.size:
            before_index = earlier[-1]
            change = envelope[k] - envelope[before_index]
            if abs(change) > threshold_deg:
                end = k
                while end + 1 < t.size and abs(envelope[end + 1] - envelope[before_index]) > threshold_deg:
                    end += 1
                before = (t >= t[k] - window_s) & (t < t[k])
                relation, detuning = _dwelt_relation(relative, before)
                ratio = ratios[before & np.isfinite(ratios)]
                jumps.append(
                    Jump(
                        float(t[k]),
                        float(envelope[before_index]),
                        float(envelope[end]),
                        relation,
                        detuning,
                        float(np.median(ratio)) if ratio.size else math.nan,
                    )
                )
                k = end + 1
                continue
        k += 1
    return jumps


def _dwelt_relation(relative, before) -> tuple[str | None, float]:
    """The relation of smallest median relative detuning over the periods ``before`` (mask), and that median."""
    medians = {}
    for name, values in relative.items():
        known = values[before & np.isfinite(values)]
        medians[name] = float(np.median(known)) if known.size else math.nan
    finite = {name: value for name, value in medians.items() if math.isfinite(value)}
    if not finite:
        return None, math.nan
    best = min(finite, key=finite.get)
    return (best if finite[best] < RELATION_TOLERANCE else None), finite[best]


def first_envelope_jump(envelope_deg, lag: int, threshold_deg: float) -> np.ndarray:
    """Per row of windowed envelopes ``envelope_deg (n, W)``: the first window ``k`` whose envelope exceeds
    the one ``lag`` windows earlier (the first window, for ``k < lag``) by more than ``threshold_deg``;
    −1 where none does. NaN windows (a failed realisation) never jump."""
    envelope = np.asarray(envelope_deg, dtype=float)
    windows = envelope.shape[1]
    earlier = envelope[:, np.maximum(np.arange(windows) - int(lag), 0)]
    return _first_true(envelope - earlier > threshold_deg)


def first_exceedance(envelope_deg, alpha_star_deg: float) -> np.ndarray:
    """Per row of ``envelope_deg (n, W)``: the first window whose envelope exceeds α*; −1 where none does."""
    return _first_true(np.asarray(envelope_deg, dtype=float) > alpha_star_deg)


def _first_true(mask: np.ndarray) -> np.ndarray:
    return np.where(mask.any(axis=1), np.argmax(mask, axis=1), -1)
