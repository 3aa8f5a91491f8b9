"""Design synthesis (22), (23): the design parameter ``d = Δx·l·b/J_n`` [m/kg] that keeps
``α_max < α*`` with probability ``p*`` (``docs/models.md#design-synthesis``).

Derivation (checked in the tests by inverting (11), (12) numerically): with the aerodynamic
moment dominant (``c = 0``) and only the side-face term of (2) kept as the sinusoidal
coefficient, ``m0 k_s (4/π)``, the coefficient of (8) is

    a = m0 k_s (4/π) = −(Δx l b / J_n) c0 q (4/π) = −d c0 q (4/π)      (S k_s = l b)

(the least-squares fit (3) would give ``32/(3π²) ≈ 1.081`` instead of ``4/π ≈ 1.273`` for
this term and add the front face's ``4/(3π)``; the paper's bound uses ``4/π``, which
``side_face_coefficient`` can change). Then (11) reads ``F(α*) = 1 − exp(−|a|(cos α0 −
cos α*)/σ²) ≥ p*``, i.e. ``|a| ≥ σ² ln(1 − p*)/(cos α* − cos α0)``, which is (22); (12)
reads ``sqrt(2|a|(cos α0 − cos α*))/α̇0max ≥ p*``, which is (23). Both denominators'
signs are as printed: ``ln(1 − p*) < 0`` and ``cos α* − cos α0 < 0`` for ``α* > α0``, so
``d > 0``.

Units: rates [rad/s], angles [rad], q [Pa], d [m/kg].
"""

import jax.numpy as jnp

SIDE_FACE_COEFFICIENT = 4.0 / jnp.pi


def _restoring_factor(alpha_star_rad, alpha0_rad, drag_coefficient, dynamic_pressure_Pa, side_face_coefficient):
    """``k c0 (cos α0 − cos α*) q`` [Pa]: with ``|a| = d·k·c0·q``, the energy barrier per unit d
    between α0 and α* (positive for α* > α0). All four bounds below are this factor rearranged."""
    return (
        side_face_coefficient * drag_coefficient * (jnp.cos(alpha0_rad) - jnp.cos(alpha_star_rad)) * dynamic_pressure_Pa
    )


def required_design_parameter_rayleigh(
    sigma_rad_s,
    p_star,
    alpha_star_rad,
    alpha0_rad,
    drag_coefficient,
    dynamic_pressure_Pa,
    *,
    side_face_coefficient=SIDE_FACE_COEFFICIENT,
):
    """Smallest ``d`` [m/kg] with ``P(α_max ≤ α*) ≥ p*`` for Rayleigh ``|α̇0|`` of scale σ, paper eq. (22).

    ``d = π σ² ln(1 − p*) / (4 c0 (cos α* − cos α0) q)`` (for the default coefficient 4/π).
    """
    return (
        sigma_rad_s**2
        * -jnp.log1p(-p_star)
        / _restoring_factor(alpha_star_rad, alpha0_rad, drag_coefficient, dynamic_pressure_Pa, side_face_coefficient)
    )


def required_design_parameter_uniform(
    rate_max_rad_s,
    p_star,
    alpha_star_rad,
    alpha0_rad,
    drag_coefficient,
    dynamic_pressure_Pa,
    *,
    side_face_coefficient=SIDE_FACE_COEFFICIENT,
):
    """Smallest ``d`` [m/kg] for ``|α̇0|`` uniform on ``[0, α̇0max]``, paper eq. (23).

    ``d = π (α̇0max p*)² / (8 c0 (cos α0 − cos α*) q)`` (for the default coefficient 4/π).
    """
    return (rate_max_rad_s * p_star) ** 2 / (
        2.0
        * _restoring_factor(alpha_star_rad, alpha0_rad, drag_coefficient, dynamic_pressure_Pa, side_face_coefficient)
    )


def allowed_sigma_rayleigh(
    d_m_per_kg,
    p_star,
    alpha_star_rad,
    alpha0_rad,
    drag_coefficient,
    dynamic_pressure_Pa,
    *,
    side_face_coefficient=SIDE_FACE_COEFFICIENT,
):
    """Largest Rayleigh scale σ [rad/s] that a design d tolerates (inverse of (22)).

    ``σ = sqrt(4 c0 (cos α* − cos α0) q d / (π ln(1 − p*)))``.
    """
    factor = _restoring_factor(alpha_star_rad, alpha0_rad, drag_coefficient, dynamic_pressure_Pa, side_face_coefficient)
    return jnp.sqrt(factor * d_m_per_kg / -jnp.log1p(-p_star))


def allowed_rate_max_uniform(
    d_m_per_kg,
    p_star,
    alpha_star_rad,
    alpha0_rad,
    drag_coefficient,
    dynamic_pressure_Pa,
    *,
    side_face_coefficient=SIDE_FACE_COEFFICIENT,
):
    """Largest ``α̇0max`` [rad/s] of a uniform ``|α̇0|`` that a design d tolerates (inverse of (23)).

    ``α̇0max = sqrt(8 c0 (cos α0 − cos α*) q d / π) / p*``.
    """
    factor = _restoring_factor(alpha_star_rad, alpha0_rad, drag_coefficient, dynamic_pressure_Pa, side_face_coefficient)
    return jnp.sqrt(2.0 * factor * d_m_per_kg) / p_star


def design_parameter(cp_offset_m, length_m, width_m, transverse_inertia_kg_m2):
    """``d = Δx l b / J_n`` [m/kg], the design parameter of (22), (23) (``docs/models.md#design-synthesis``)."""
    return cp_offset_m * length_m * width_m / transverse_inertia_kg_m2


def design_aerodynamic_coefficient(d_m_per_kg, drag_coefficient, dynamic_pressure_Pa, *, side_face_coefficient=None):
    """The ``a`` of (8) that (22), (23) assume: ``a = −d c0 q (4/π)`` [1/s²]."""
    coefficient = SIDE_FACE_COEFFICIENT if side_face_coefficient is None else side_face_coefficient
    return -d_m_per_kg * drag_coefficient * dynamic_pressure_Pa * coefficient
