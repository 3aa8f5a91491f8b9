"""Moment characteristics of the box in free-molecular flow and their reduced forms, paper eqs. (1)-(7)
(``docs/models.md#torques``).

All functions broadcast (``jnp`` elementwise) and differentiate. Angles in rad, the moments
are *angular accelerations* about the axis normal to the angle-of-attack plane [1/s²],
positive when they increase α (so ``m0 < 0`` restores for a CP behind the CM).

- (1) spatial: ``M_α = m0 (|cos α| + k_s sin α (|sin φ| + |cos φ|)) sin α``
- (2) averaged over φ: ``m0 (|cos α| + k_s (4/π) sin α) sin α`` (the mean of
  ``|sin φ| + |cos φ|`` over a period is 4/π)
- (3) sinusoidal fit of (2): ``m0 a_nk sin α``
- (4)-(6) resonant decomposition with ``|sin φ| + |cos φ| ≈ 1 + |sin 2φ|/(1 + √2)``
- (7) sinusoidal fit of (5): ``m0 m_nk sin α``

The least-squares coefficient of ``sin α`` fitted to ``g(α)`` over ``[0, π]`` is
``∫ g sin α dα / ∫ sin² α dα``; it is computed here by Gauss–Legendre quadrature on
``[0, π/2]`` and ``[π/2, π]`` (``|cos α|`` has its kink at π/2; on each half the integrands
are trigonometric polynomials, so 24 nodes are exact to rounding). Closed forms, derived in
the tests from ``∫|cos α| sin² α = 2/3``, ``∫ sin³ α = 4/3``, ``∫ sin² α = π/2``:
``a_nk = 4/(3π) + 32 k_s/(3π²)``, ``m_nk = 4/(3π) + 8 k_s/(3π)``.
"""

import jax.numpy as jnp
import numpy as np

#: Gauss–Legendre nodes/weights on [-1, 1] (numpy at import; no SciPy at run time).
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(24)

_SQRT2 = float(np.sqrt(2.0))


def moment_coefficient_m0(
    cp_offset_m, drag_coefficient, reference_area_m2, transverse_inertia_kg_m2, dynamic_pressure_Pa
):
    """``m0 = −Δx c0 S q / J_n`` [1/s²], the scale of moment (1) (paper eq. (1)).

    Args: Δx [m] (CP behind the CM > 0), c0 [-], S = b² [m²], J_n [kg·m²], q [Pa].
    """
    return -cp_offset_m * drag_coefficient * reference_area_m2 * dynamic_pressure_Pa / transverse_inertia_kg_m2


def moment_spatial(alpha, phi, m0, k_s):
    """Spatial moment characteristic, paper eq. (1) [1/s²].

    ``M_α(α, φ) = m0 (|cos α| + k_s sin α (|sin φ| + |cos φ|)) sin α``; α ∈ [0, π], φ [rad].
    """
    sa = jnp.sin(alpha)
    return m0 * (jnp.abs(jnp.cos(alpha)) + k_s * sa * (jnp.abs(jnp.sin(phi)) + jnp.abs(jnp.cos(phi)))) * sa


def moment_averaged(alpha, m0, k_s):
    """Moment averaged over the spin angle φ (non-resonant motion), paper eq. (2) [1/s²].

    ``M_α(α) = m0 (|cos α| + k_s (4/π) sin α) sin α``.
    """
    sa = jnp.sin(alpha)
    return m0 * (jnp.abs(jnp.cos(alpha)) + k_s * (4.0 / jnp.pi) * sa) * sa


def moment_resonant_mean(alpha, m0, k_s):
    """Unperturbed part of the resonant decomposition, paper eq. (5) [1/s²].

    ``M_α(α) = m0 (|cos α| + k_s sin α) sin α`` (the "1" of ``1 + |sin 2φ|/(1+√2)``).
    """
    sa = jnp.sin(alpha)
    return m0 * (jnp.abs(jnp.cos(alpha)) + k_s * sa) * sa


def moment_resonant_perturbation(alpha, phi, m0, k_s):
    """Perturbation ``ε Φ_α`` of the resonant decomposition, paper eqs. (4), (6) [1/s²].

    ``ε Φ_α(α, φ) = m0 k_s (|sin 2φ|/(1 + √2)) sin² α``; (5) + (6) approximates (1) with the
    error bounded by :func:`approximation_max_error` times ``|m0| k_s sin² α``.
    """
    return m0 * k_s * (jnp.abs(jnp.sin(2.0 * phi)) / (1.0 + _SQRT2)) * jnp.sin(alpha) ** 2


def moment_sinusoidal(alpha, m0, coefficient):
    """Sinusoidal characteristic ``m0·coefficient·sin α`` [1/s²], paper eqs. (3) and (7).

    ``coefficient = a_nk`` gives (3) (``a(H) = m0 a_nk``), ``coefficient = m_nk`` gives (7).
    """
    return m0 * coefficient * jnp.sin(alpha)


def _sin_fit_coefficient(shape_fn, k_s):
    """Least-squares coefficient of sin α fitted to ``shape_fn(α, k_s)`` on [0, π].

    ``∫₀^π g sin α dα / (π/2)``, Gauss–Legendre on each half of [0, π] (kink of |cos α| at π/2).
    """
    k_s = jnp.asarray(k_s, dtype=float)
    half = 0.5 * jnp.pi
    nodes = jnp.asarray(_GL_NODES)
    weights = jnp.asarray(_GL_WEIGHTS)
    total = 0.0
    for lower in (0.0, half):
        alpha = lower + 0.5 * half * (nodes + 1.0)  # (n,)
        values = shape_fn(alpha, k_s[..., None]) * jnp.sin(alpha)  # (..., n)
        total = total + 0.5 * half * jnp.sum(weights * values, axis=-1)
    return total / half


def fit_coefficient_a_nk(k_s):
    """``a_nk``: least-squares coefficient of sin α fitted to (2)/m0 over α ∈ [0, π] (paper eq. (3)).

    Dimensionless; ``k_s`` (side-face ratio l/b) may be an array. Computed by quadrature; equals
    ``4/(3π) + 32 k_s/(3π²)`` (0.424 + 1.081 k_s).
    """
    return _sin_fit_coefficient(lambda alpha, ks: moment_averaged(alpha, 1.0, ks), k_s)


def fit_coefficient_m_nk(k_s):
    """``m_nk``: least-squares coefficient of sin α fitted to (5)/m0 over α ∈ [0, π] (paper eq. (7)).

    Dimensionless; ``k_s`` may be an array. Computed by quadrature; equals
    ``4/(3π) + 8 k_s/(3π)`` (0.424 + 0.849 k_s).
    """
    return _sin_fit_coefficient(lambda alpha, ks: moment_resonant_mean(alpha, 1.0, ks), k_s)


def approximation_max_error():
    """Maximum absolute error of ``|sin φ| + |cos φ| ≈ 1 + |sin 2φ|/(1 + √2)`` (paper eq. (4)).

    Returns ``(max_error, phi_rad)``: the error and the first φ ∈ [0, π/4] where it occurs.
    Both sides have period π/2 and are even about π/4. On [0, π/2], with
    ``s = sin φ + cos φ ∈ [1, √2]`` and ``sin 2φ = s² − 1``, the error is
    ``(s − 1)(√2 − s)/(1 + √2) ≥ 0``: zero at φ = 0, π/4, π/2 (the approximation is exact
    there) and largest at ``s = (1 + √2)/2``, where it is ``(√2 − 1)³/4 ≈ 0.017767``, at
    ``φ = arcsin((1 + √2)/(2√2)) − π/4 ≈ 13.60°`` (and 76.40°); that is 1.47 % of the exact
    value there (the largest relative error, 1.48 %, is at φ ≈ 12.2°). Checked against a dense
    grid in the tests.
    """
    root2 = jnp.sqrt(2.0)
    max_error = (root2 - 1.0) ** 3 / 4.0
    phi = jnp.arcsin((1.0 + root2) / (2.0 * root2)) - 0.25 * jnp.pi
    return max_error, phi
