"""Planar model (8) and the distribution laws (11), (12) of the maximum angle of attack
(``docs/models.md#equations-of-motion``, ``docs/models.md#analytic-laws``).

Model (8), motion in the orbit plane at constant altitude: ``α̈ = a sin α + c sin 2α`` with
``a = m0·a_nk`` (aerodynamic, sinusoidal fit (3); ``a < 0`` restores) and
``c = 3(J_n − J_x) ω_orb²/(2 J_n)`` (gravity gradient; ``c > 0`` for a long body) [1/s²].

Energy integral (9): ``α̇²/2 + U(α) = E0`` with the potential ``U = a cos α + c cos² α``.
In ``x = cos α`` the potential is the quadratic ``U(x) = a x + c x²``, and the turning point
that ends the first swing (α increasing from α0, or, by the evenness of U, the amplitude of
the oscillation) is the largest root ``x ≤ cos α0`` of ``c x² + a x − E0 = 0``: that is
the root ``(−a − sqrt(a² + 4 c E0))/(2c)`` of (10) for either sign of c. When no such
root lies in ``[−1, cos α0]`` the satellite tumbles (α reaches π).

Distribution laws: when only ``|α̇0|`` is random, ``α_max`` is a non-decreasing function of
``|α̇0|``, and ``α_max ≤ A`` exactly when ``α̇0²/2 ≤ B(A)``, the potential barrier
``B(A) = max_{α0 ≤ α ≤ A} U(α) − U(α0)``. For the usual case (U increasing on [α0, π], e.g.
``a < 0``, ``a + 2c < 0``) ``B(A) = a(cos A − cos α0) + c(cos² A − cos² α0)``, which is the
exponent of (11) and the radicand of (12). The CDFs are therefore ``F(A) = P(|α̇0| ≤
sqrt(2 B(A)))``: zero below α0, and *defective* at π (``F(π) < 1`` is the probability of not
tumbling). The quantile of α_max is ``α_max`` of the rate quantile.
"""

import jax.numpy as jnp


def _safe_sqrt(value):
    """sqrt with a finite (zero) gradient at and below 0."""
    positive = value > 0.0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, value, 1.0)), 0.0)


def _potential(x, a, c):
    """``U(x) = a x + c x²`` with ``x = cos α`` [1/s²] (the potential of (9))."""
    return a * x + c * x * x


def coefficient_a(m0, a_nk):
    """``a(H) = m0(H)·a_nk`` [1/s²], aerodynamic coefficient of model (8) (paper eq. (3))."""
    return m0 * a_nk


def coefficient_c(inertia_x_kg_m2, transverse_inertia_kg_m2, orbital_rate_rad_s):
    """``c(H) = 3 (J_n − J_x) ω_orb² / (2 J_n)`` [1/s²], gravity-gradient coefficient of (8)."""
    return 3.0 * (transverse_inertia_kg_m2 - inertia_x_kg_m2) * orbital_rate_rad_s**2 / (2.0 * transverse_inertia_kg_m2)


def energy(alpha, alpha_dot, a, c):
    """Energy integral (9) of model (8): ``α̇²/2 + a cos α + c cos² α`` [1/s²] (α [rad], α̇ [rad/s])."""
    x = jnp.cos(alpha)
    return 0.5 * alpha_dot**2 + _potential(x, a, c)


def cos_alpha_max(a, c, alpha0, alpha_dot0):
    """``cos α_max`` of (10) without cancellation, and whether it is a turning point in [−1, cos α0].

    Returns ``(x, turns)``. With ``s = sqrt(a² + 4 c E0)`` the root of (10) is
    ``x = (−a − s)/(2c)``. For ``a < 0`` this difference cancels when c → 0 (``s → |a|``), so
    it is evaluated as the equal conjugate form ``x = −2 E0/(s − a)`` (the product of the two
    roots is ``−E0/c``), whose denominator is ``≥ 2|a|`` there: exact at ``c = 0``
    (``x = −E0/|a| = cos α0 − α̇0²/(2|a|)``), smooth and differentiable through it. For
    ``a ≥ 0`` the printed form has no cancellation and is used (it tends to −∞ as c → 0: the
    body tumbles).

    ``turns`` is False when α reaches π instead: the root is below −1, or (c < 0 only) the
    potential falls off on both sides of α0 (``a + 2c cos α0 > 0``) or has no turning point
    (negative discriminant).
    """
    x0 = jnp.cos(alpha0)
    e0 = energy(alpha0, alpha_dot0, a, c)
    discriminant = a * a + 4.0 * c * e0
    s = _safe_sqrt(discriminant)
    restoring = a < 0.0
    conjugate_den = jnp.where(restoring, s - a, 1.0)
    conjugate = -2.0 * e0 / conjugate_den
    has_c = c != 0.0
    direct = jnp.where(has_c, (-a - s) / jnp.where(has_c, 2.0 * c, 1.0), -jnp.inf)
    x = jnp.where(restoring, conjugate, direct)
    concave_ok = (discriminant >= 0.0) & (a + 2.0 * c * x0 <= 0.0)
    turns = (x >= -1.0) & ((c >= 0.0) | concave_ok)
    return x, turns


def alpha_max(a, c, alpha0, alpha_dot0):
    """Maximum angle of attack of model (8), paper eq. (10) [rad], in [0, π].

    ``cos α_max = −a/(2c) − sqrt((a/(2c))² + (a/c) cos α0 + cos² α0 + α̇0²/(2c))``, evaluated
    without cancellation (see :func:`cos_alpha_max`); its c → 0 limit is
    ``cos α_max = cos α0 − α̇0²/(2|a|)``. Returns π when the satellite tumbles (α̇0 above
    :func:`tumbling_rate_threshold`). ``a, c`` [1/s²], ``alpha0`` [rad], ``alpha_dot0`` [rad/s]
    (its sign does not matter). Assumes a restoring aerodynamic term ``a < 0`` for the
    cancellation-free branch; any sign of c.
    """
    x, turns = cos_alpha_max(a, c, alpha0, alpha_dot0)
    return jnp.where(turns, jnp.arccos(jnp.clip(x, -1.0, 1.0)), jnp.pi)


def _barrier_candidates(cos_upper, a, c, x0):
    """Values of U at the ends of ``[cos_upper, x0]`` and at the clipped vertex ``−a/(2c)``."""
    has_c = c != 0.0
    vertex = jnp.where(has_c, -a / jnp.where(has_c, 2.0 * c, 1.0), x0)
    vertex = jnp.clip(vertex, jnp.minimum(cos_upper, x0), x0)
    return _potential(cos_upper, a, c), _potential(x0, a, c), _potential(vertex, a, c)


def potential_barrier(alpha_max_rad, a, c, alpha0):
    """``B(A) = max_{α0 ≤ α ≤ A} U(α) − U(α0)`` [1/s²] and ``dB/dA`` (0 below α0; A capped at π).

    The kinetic energy ``α̇0²/2`` that brings α exactly to A. U is quadratic in ``cos α``, so
    its maximum on an interval is at an end or at the vertex. For U increasing on [α0, A]
    (the usual case) ``B(A) = a(cos A − cos α0) + c(cos² A − cos² α0)``, paper (11)-(12).
    """
    capped = jnp.minimum(alpha_max_rad, jnp.pi)
    x0 = jnp.cos(alpha0)
    x = jnp.cos(capped)
    at_end, at_start, at_vertex = _barrier_candidates(x, a, c, x0)
    barrier = jnp.maximum(jnp.maximum(at_end, at_start), at_vertex) - at_start
    above = capped >= alpha0
    barrier = jnp.where(above, barrier, 0.0)
    end_is_max = (at_end >= at_start) & (at_end >= at_vertex) & above & (alpha_max_rad <= jnp.pi)
    slope = jnp.where(end_is_max, -(a + 2.0 * c * x) * jnp.sin(capped), 0.0)
    return barrier, slope


def tumbling_rate_threshold(a, c, alpha0):
    """The ``|α̇0|`` [rad/s] above which α reaches π (the separatrix of (8)).

    ``sqrt(2 B(π))``: for ``c ≥ 0`` it is ``sqrt(2(−a(1 + cos α0) + c(1 − cos² α0)))``.
    """
    barrier, _ = potential_barrier(jnp.pi, a, c, alpha0)
    return _safe_sqrt(2.0 * barrier)


def rayleigh_cdf(alpha_max_rad, a, c, alpha0, sigma):
    """CDF of α_max when ``|α̇0|`` is Rayleigh with scale σ [rad/s], paper eq. (11).

    ``F(A) = 1 − exp((−a(cos A − cos α0) − c(cos² A − cos² α0))/σ²)`` (= ``1 − exp(−B(A)/σ²)``),
    0 below α0; ``F(π) < 1`` is the probability of not tumbling (no mass is put at π).
    """
    barrier, _ = potential_barrier(alpha_max_rad, a, c, alpha0)
    return -jnp.expm1(-barrier / sigma**2)


def rayleigh_pdf(alpha_max_rad, a, c, alpha0, sigma):
    """Density [1/rad] of the continuous part of (11): ``exp(−B/σ²) B'(A)/σ²`` (0 outside [α0, π])."""
    barrier, slope = potential_barrier(alpha_max_rad, a, c, alpha0)
    return jnp.exp(-barrier / sigma**2) * slope / sigma**2


def rayleigh_quantile(p, a, c, alpha0, sigma):
    """Inverse of (11) [rad]: α_max of the rate quantile ``σ sqrt(−2 ln(1 − p))``; π for p ≥ F(π)."""
    p = jnp.clip(p, 0.0, 1.0)
    below_one = p < 1.0
    rate = sigma * jnp.sqrt(-2.0 * jnp.log1p(-jnp.where(below_one, p, 0.0)))
    return jnp.where(below_one, alpha_max(a, c, alpha0, rate), jnp.pi)


def uniform_cdf(alpha_max_rad, a, c, alpha0, rate_max):
    """CDF of α_max when ``|α̇0|`` is uniform on ``[0, α̇0max]`` [rad/s], paper eq. (12).

    ``F(A) = sqrt(2a(cos A − cos α0) + 2c(cos² A − cos² α0))/α̇0max`` (= ``sqrt(2 B(A))/α̇0max``),
    capped at 1; 0 below α0; defective at π when ``α̇0max`` exceeds the tumbling threshold.
    """
    barrier, _ = potential_barrier(alpha_max_rad, a, c, alpha0)
    return jnp.minimum(_safe_sqrt(2.0 * barrier) / rate_max, 1.0)


def uniform_pdf(alpha_max_rad, a, c, alpha0, rate_max):
    """Density [1/rad] of (12): ``B'(A)/(α̇0max sqrt(2B))`` where F < 1, else 0 (integrable at α0)."""
    barrier, slope = potential_barrier(alpha_max_rad, a, c, alpha0)
    rate = _safe_sqrt(2.0 * barrier)
    inside = (rate > 0.0) & (rate < rate_max)
    return jnp.where(inside, slope / (rate_max * jnp.where(inside, rate, 1.0)), 0.0)


def uniform_quantile(p, a, c, alpha0, rate_max):
    """Inverse of (12) [rad]: ``α_max(p·α̇0max)``; π for p above F(π)."""
    p = jnp.clip(p, 0.0, 1.0)
    return alpha_max(a, c, alpha0, p * rate_max)
