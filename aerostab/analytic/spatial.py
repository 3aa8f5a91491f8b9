"""Spatial motion with the sinusoidal characteristic (7): precession, elliptic solution (13)-(14),
frequencies (15)-(16) (``docs/models.md#analytic-laws``).

With ``M_α = m0 m_nk sin α`` and the flow direction fixed in inertial space (the orbit's
rotation ``ω_orb ≪ ω_a`` is neglected), a dynamically symmetric satellite is a Lagrange top
with potential ``−J_n ω_a² cos α``, ``ω_a² = −m0 m_nk`` [1/s²]. Its integrals (per J_n):

- ``R = J̄x ω_x`` (momentum along body x), ``G = R cos α + (ω_y sin φ + ω_z cos φ) sin α``
  (momentum along the flow ê of ``docs/models.md#spacecraft-and-frames``) [rad/s];
- energy, which gives, in ``u = cos α``,
  ``u̇² = f(u) = (1 − u²)(C + 2ω_a² u) − (G − R u)² = 2ω_a² (u − x)(x2 − u)(u − u3)``,
  ``C = α̇² + (G − R u)²/(1 − u²) − 2ω_a² u``.

f has three real roots ``u3 < −1 ≤ x = cos α_max ≤ x2 = cos α_min ≤ 1``; with
``η = (x2 − u3)/2`` and ``S = (a_s − b_s x)/(1 − x²) = −(x2 + u3)/2`` the paper's
``x2 = η − S`` and ``η² = 1 − 2(a_s x − b_s)/(1 − x²) + S²`` follow from Vieta's formulas
(``a_s = (R² + G²)/(4ω_a²)``, ``b_s = RG/(2ω_a²)``), and the standard reduction gives (13):
``cos α = x + (x2 − x) cn²(β(t − t0) + K, k)``, ``k² = (x2 − x)/(2η)``, ``β = ω_a sqrt(η)``;
t0 is a time of α_max; cos α has period ``2K/β``, i.e. angular frequency ``ω = πβ/K``.

Small-α limit: ``ν² − R ν − ω_a² = 0`` gives the two precession modes
``ν = R/2 ± sqrt(ω_a² + R²/4)``; α beats at ``ν₊ − ν₋`` — (16) — and the spin angle φ
turns at ``ω_x − ν`` of the dominant mode — (15), the sign picked by ``sign(R − G)``
(``G > R``: the ``+`` mode, "direct" precession).
"""

from typing import NamedTuple

import jax.numpy as jnp

from aerostab.analytic.elliptic import ellipf, ellipk, jacobi_cn, jacobi_dn, jacobi_elliptic, jacobi_sn

__all__ = [
    "EllipticParameters",
    "alpha_rate",
    "cos_alpha_extrema",
    "elliptic_initial_value_solution",
    "elliptic_parameters",
    "elliptic_solution",
    "ellipf",
    "ellipk",
    "jacobi_cn",
    "jacobi_dn",
    "jacobi_elliptic",
    "jacobi_sn",
    "momentum_projections",
    "omega_a",
    "oscillation_frequency",
    "precession_type",
    "small_k_solution",
    "spin_rate_lambda",
    "time_of_alpha_max",
]


def omega_a(m0, m_nk):
    """``ω_a = sqrt(−m0 m_nk)`` [rad/s], the aerodynamic frequency of characteristic (7) (paper (15)-(16))."""
    return jnp.sqrt(-m0 * m_nk)


def momentum_projections(inertia_ratio_x, omega_B, alpha, phi):
    """``(R, G)`` [rad/s]: angular momentum / J_n on body x and on the flow direction.

    ``R = J̄x ω_x``, ``G = R cos α + (ω_y sin φ + ω_z cos φ) sin α``; ``omega_B`` (..., 3) are
    the body rates relative to inertial space [rad/s], ``J̄x = J_x/J_n``, α, φ of
    ``docs/models.md#spacecraft-and-frames``.
    """
    omega_B = jnp.asarray(omega_B, dtype=float)
    wx, wy, wz = omega_B[..., 0], omega_B[..., 1], omega_B[..., 2]
    R = inertia_ratio_x * wx
    G = R * jnp.cos(alpha) + (wy * jnp.sin(phi) + wz * jnp.cos(phi)) * jnp.sin(alpha)
    return R, G


def precession_type(R, G):
    """+1 for direct precession (``G > R``), −1 for reverse (``R ≥ G``)."""
    return jnp.where(G > R, 1, -1)


def alpha_rate(omega_B, phi):
    """``α̇ = ω_y cos φ − ω_z sin φ`` [rad/s] for a flow direction fixed in inertial space.

    From ``dê_B/dt = ê_B × ω_B`` and ``ê = (cos α, sin α sin φ, sin α cos φ)``.
    """
    omega_B = jnp.asarray(omega_B, dtype=float)
    return omega_B[..., 1] * jnp.cos(phi) - omega_B[..., 2] * jnp.sin(phi)


def spin_rate_lambda(R, G, inertia_ratio_x, omega_a):
    """Mean spin rate ``λ ≈ R(1/J̄x − 1/2) + sign(R − G) sqrt(ω_a² + R²/4)`` [rad/s], paper eq. (15).

    The mean of dφ/dt; exact in the limit of small α. ``sign(R − G)`` is −1 for direct precession
    (G > R) and +1 otherwise (ties count as reverse, like :func:`precession_type`).
    """
    sign = -precession_type(R, G)
    return R * (1.0 / inertia_ratio_x - 0.5) + sign * jnp.sqrt(omega_a**2 + 0.25 * R**2)


def oscillation_frequency(R, omega_a):
    """Angle-of-attack oscillation frequency ``ω ≈ 2 sqrt(ω_a² + R²/4)`` [rad/s], paper eq. (16).

    Exact for small α; the exact frequency of (13) is ``πβ/K`` (:func:`elliptic_parameters`).
    """
    return 2.0 * jnp.sqrt(omega_a**2 + 0.25 * R**2)


class EllipticParameters(NamedTuple):
    """Intermediate quantities of solution (13); frequencies in rad/s, period in s."""

    cos_alpha_max: jnp.ndarray  # x
    cos_alpha_min: jnp.ndarray  # x2 = η − (a_s − b_s x)/(1 − x²)
    eta: jnp.ndarray  # η
    a_s: jnp.ndarray
    b_s: jnp.ndarray
    amplitude: jnp.ndarray  # A1 = x2 − x
    modulus: jnp.ndarray  # k = sqrt(A1/(2η))
    beta: jnp.ndarray  # β = sqrt(−m0 m_nk η)
    complete_integral: jnp.ndarray  # K(k)
    frequency: jnp.ndarray  # ω = πβ/K
    period: jnp.ndarray  # 2π/ω = 2K/β


def elliptic_parameters(m0, m_nk, R, G, cos_alpha_max):
    """The x2, η, a_s, b_s, A1, k, β, K, ω and period of solution (13), paper eq. (13).

    ``m0`` [1/s²] (< 0), ``m_nk`` [-], ``R, G`` [rad/s], ``cos_alpha_max`` = x, the smaller root
    of f in [−1, 1) (from :func:`cos_alpha_extrema`, or a measured α_max).
    """
    x = jnp.asarray(cos_alpha_max, dtype=float)
    wa2 = -m0 * m_nk
    a_s = (R**2 + G**2) / (4.0 * wa2)
    b_s = R * G / (2.0 * wa2)
    one_minus_x2 = (1.0 - x) * (1.0 + x)
    shift = (a_s - b_s * x) / one_minus_x2
    eta = jnp.sqrt(1.0 - 2.0 * (a_s * x - b_s) / one_minus_x2 + shift**2)
    x2 = eta - shift
    amplitude = x2 - x
    modulus = jnp.sqrt(jnp.maximum(amplitude, 0.0) / (2.0 * eta))
    beta = jnp.sqrt(wa2 * eta)
    K = ellipk(modulus)
    frequency = jnp.pi * beta / K
    return EllipticParameters(x, x2, eta, a_s, b_s, amplitude, modulus, beta, K, frequency, 2.0 * K / beta)


def elliptic_solution(t, t0, m0, m_nk, R, G, cos_alpha_max):
    """``cos α(t) = A1 cn²(y K/π + K, k) + x``, ``y = ω(t − t0)``, paper eq. (13).

    t, t0 [s] (t0: a time of α_max); other arguments as :func:`elliptic_parameters`.
    """
    p = elliptic_parameters(m0, m_nk, R, G, cos_alpha_max)
    y = p.frequency * (t - t0)
    cn = jacobi_cn(y * p.complete_integral / jnp.pi + p.complete_integral, p.modulus)
    return p.amplitude * cn**2 + p.cos_alpha_max


def small_k_solution(t, t0, m0, m_nk, R, G, cos_alpha_max):
    """Small-modulus form of (13): ``cos α ≈ a1 + b1 cos y``, ``a1 = (x + x2)/2``, ``b1 = −(x2 − x)/2``, eq. (14).

    ``y = ω(t − t0)`` with the ω of (13); error O(k²) in cos α.
    """
    p = elliptic_parameters(m0, m_nk, R, G, cos_alpha_max)
    y = p.frequency * (t - t0)
    a1 = 0.5 * (p.cos_alpha_max + p.cos_alpha_min)
    b1 = -0.5 * p.amplitude
    return a1 + b1 * jnp.cos(y)


def _cubic_coefficients_about(u0, m0, m_nk, R, G, alpha_dot0):
    """Monic cubic ``p(w) = w³ + B w² + C w + D = −f(u0 + w)/(2ω_a²)`` about the initial ``u0 = cos α0``.

    ``D = −α̇0² (1 − u0²)/(2ω_a²)`` exactly, so a small nutation keeps its precision.
    """
    wa2 = -m0 * m_nk
    s2 = (1.0 - u0) * (1.0 + u0)
    momentum = G - R * u0
    c_plus_u = 0.5 * alpha_dot0**2 / wa2 + momentum**2 / (2.0 * wa2 * s2)  # C/(2ω_a²) + u0
    # g(u) = −p(u): g(u0) = s2 (c' + u0) − momentum²/(2ω_a²); g'(u0), g''(u0)/2 from the expansion
    g1 = -2.0 * u0 * c_plus_u + s2 + R * momentum / wa2
    g2 = -(c_plus_u - u0) - 3.0 * u0 - 0.5 * R**2 / wa2  # ½ g''(u0) = −c' − 3u0 − R²/(2ω_a²)
    D = -0.5 * alpha_dot0**2 * s2 / wa2
    return -g2, -g1, D


def cos_alpha_extrema(m0, m_nk, R, G, alpha0, alpha_dot0):
    """``(cos α_max, cos α_min)`` = (x, x2): the roots of f around ``cos α0`` (from the energy integral).

    The far root ``u3 < −1`` is found first (trigonometric formula, a simple root), then the
    cubic is deflated and the remaining quadratic solved without cancellation; the constant
    term ``−α̇0² sin² α0/(2ω_a²)`` is exact, so x, x2 keep their precision for small nutation.
    α0 [rad], α̇0 [rad/s] (e.g. :func:`alpha_rate`), the rest as :func:`elliptic_parameters`.
    """
    u0 = jnp.cos(alpha0)
    B, C, D = _cubic_coefficients_about(u0, m0, m_nk, R, G, alpha_dot0)
    # depressed cubic t³ + p t + q, w = t − B/3; three real roots (f(±1) ≤ 0 ≤ f(u0))
    p = C - B * B / 3.0
    q = 2.0 * B**3 / 27.0 - B * C / 3.0 + D
    p_neg = jnp.minimum(p, -1e-300)
    scale = 2.0 * jnp.sqrt(-p_neg / 3.0)
    angle = jnp.arccos(jnp.clip(1.5 * q / p_neg * jnp.sqrt(-3.0 / p_neg), -1.0, 1.0))
    w3 = scale * jnp.cos(angle / 3.0 + 2.0 * jnp.pi / 3.0) - B / 3.0  # the smallest root
    for _ in range(2):  # Newton polish of the simple root
        value = ((w3 + B) * w3 + C) * w3 + D
        slope = (3.0 * w3 + 2.0 * B) * w3 + C
        w3 = w3 - value / slope
    # p(w) = (w − w3)(w² + e1 w + e0)
    e1 = B + w3
    e0 = -D / w3
    root = jnp.sqrt(jnp.maximum(e1 * e1 - 4.0 * e0, 0.0))
    big = -0.5 * (e1 + jnp.where(e1 >= 0.0, root, -root))
    small = jnp.where(big != 0.0, e0 / jnp.where(big != 0.0, big, 1.0), 0.0)
    w_low = jnp.minimum(big, small)
    w_high = jnp.maximum(big, small)
    return u0 + w_low, u0 + w_high


def time_of_alpha_max(m0, m_nk, R, G, alpha0, alpha_dot0):
    """The time t0 [s] of the α_max nearest t = 0 (|t0| ≤ half a period), for solution (13).

    Inverts (13) at t = 0: ``(u0 − x)/A1 = cn²(τ + K) = k'² sn² τ / dn² τ``, so
    ``sn² τ = w/(k'² + k² w)`` and ``|τ| = F(arcsin sn τ, k)``; α̇0 > 0 (α still growing) puts the
    maximum ahead, ``t0 = |τ|/β > 0``.
    """
    x, _ = cos_alpha_extrema(m0, m_nk, R, G, alpha0, alpha_dot0)
    p = elliptic_parameters(m0, m_nk, R, G, x)
    k = p.modulus
    nutates = p.amplitude > 0.0  # a steady cone (x = x2) has no α maximum to locate: t0 = 0
    w = jnp.where(nutates, jnp.clip((jnp.cos(alpha0) - x) / jnp.where(nutates, p.amplitude, 1.0), 0.0, 1.0), 0.0)
    kp2 = (1.0 - k) * (1.0 + k)
    sn2 = jnp.clip(w / (kp2 + k * k * w), 0.0, 1.0)
    tau = ellipf(jnp.arcsin(jnp.sqrt(sn2)), k)
    direction = jnp.where(alpha_dot0 >= 0.0, 1.0, -1.0)
    return direction * tau / p.beta


def elliptic_initial_value_solution(t, m0, m_nk, R, G, alpha0, alpha_dot0):
    """``cos α(t)`` of (13) from initial values (α0 [rad], α̇0 [rad/s] at t = 0) and R, G [rad/s]."""
    x, _ = cos_alpha_extrema(m0, m_nk, R, G, alpha0, alpha_dot0)
    t0 = time_of_alpha_max(m0, m_nk, R, G, alpha0, alpha_dot0)
    return elliptic_solution(t, t0, m0, m_nk, R, G, x)
