"""Scaling relations, the aerodynamic vs gravity-gradient moment map, and orbit decay
(``docs/models.md#analytic-laws``, ``docs/models.md#orbit-and-atmosphere``).

- Ballistic coefficient ``σ_x = c0 A / m`` [m²/kg] with the projected area
  ``A = S(|cos α| + k_s sin α (|sin φ| + |cos φ|))`` of a square box (the general box below).
- Moment map (paper Fig. 2): the maximum over attitude of the aerodynamic moment over the
  maximum of the gravity-gradient moment; the ratio is linear in Δx, so the boundary
  ``ratio = 1`` is a closed-form relative margin ``Δx̄(H)``.
- Similar satellites N times larger (lengths ×N, mass ×N³γ, inertia ×N⁵γ, γ the ratio of
  volumetric densities large/small): the *small* satellite's ballistic coefficient is
  ``N γ`` times the large one's, its aerodynamic angular accelerations ``N² γ`` times
  (the paper: ``σ_c/σ_m = N γ_m/γ_c``, accelerations ``N² γ_m/γ_c``, c = CubeSat, m = the large one).
- Decay of a circular orbit ``da/dt = −σ_x ρ(h) sqrt(μ a)``, ``a = R_E + h``.
"""

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aerostab.constants import EARTH_MU_M3_S2, EARTH_RADIUS_M


def ballistic_coefficient(drag_coefficient, area_m2, mass_kg):
    """``σ_x = c0 A / m`` [m²/kg], the ballistic coefficient."""
    return drag_coefficient * area_m2 / mass_kg


def projected_area(size_m, alpha, phi):
    """Area of the box normal to the flow [m²] at attitude (α, φ) (``docs/models.md#orbit-and-atmosphere``).

    ``A = b_y b_z |cos α| + l b_z |sin α sin φ| + l b_y |sin α cos φ|`` for sides
    ``size_m = (l, b_y, b_z)`` (..., 3); for a square base (b_y = b_z = b) this is
    ``S(|cos α| + k_s sin α (|sin φ| + |cos φ|))`` with S = b², k_s = l/b.
    """
    size_m = jnp.asarray(size_m, dtype=float)
    l, by, bz = size_m[..., 0], size_m[..., 1], size_m[..., 2]
    sa = jnp.sin(alpha)
    return by * bz * jnp.abs(jnp.cos(alpha)) + l * bz * jnp.abs(sa * jnp.sin(phi)) + l * by * jnp.abs(sa * jnp.cos(phi))


def mean_projected_area(size_m):
    """Projected area averaged over all orientations [m²].

    A quarter of the surface (Cauchy's formula for a convex body): ``(l b_y + l b_z + b_y b_z)/2``.
    """
    size_m = jnp.asarray(size_m, dtype=float)
    l, by, bz = size_m[..., 0], size_m[..., 1], size_m[..., 2]
    return 0.5 * (l * by + l * bz + by * bz)


def _side_term(size_m, moment):
    size_m = jnp.asarray(size_m, dtype=float)
    l, by, bz = size_m[..., 0], size_m[..., 1], size_m[..., 2]
    if moment == "spatial":  # max over φ of l b_z |sin φ| + l b_y |cos φ|
        return by * bz, l * jnp.sqrt(by**2 + bz**2)
    if moment == "averaged":  # mean over φ: (2/π) l (b_y + b_z) = (4/π) l b for a square base
        return by * bz, (2.0 / jnp.pi) * l * (by + bz)
    raise ValueError(f"moment must be 'spatial' or 'averaged', got {moment!r}")


def max_aerodynamic_moment(cp_offset_m, size_m, drag_coefficient, dynamic_pressure_Pa, *, moment="spatial"):
    """Largest aerodynamic moment over attitude [N·m] (moment (1), or (2) with ``moment="averaged"``).

    ``|M| = Δx c0 q A(α, φ) sin α``; with ``A sin α = S |cos α| sin α + L sin² α`` (L the side
    term maximised over φ: ``l sqrt(b_y² + b_z²)``, i.e. ``√2 k_s S``), the maximum over α is
    ``(L + sqrt(S² + L²))/2``, at ``tan 2α = −S/L`` (α between 45° and 90°, and its mirror).
    """
    front, side = _side_term(size_m, moment)
    return cp_offset_m * drag_coefficient * dynamic_pressure_Pa * 0.5 * (side + jnp.sqrt(front**2 + side**2))


def max_gravity_gradient_moment(inertia_x, inertia_n, orbital_rate_rad_s):
    """Largest gravity-gradient moment over attitude [N·m]: ``3 |J_n − J_x| ω_orb²/2`` (max of ``|c sin 2α| J_n``)."""
    return 1.5 * jnp.abs(inertia_n - inertia_x) * orbital_rate_rad_s**2


def max_aero_to_max_gravity_ratio(
    cp_offset_m,
    size_m,
    inertia_x,
    inertia_n,
    drag_coefficient,
    dynamic_pressure_Pa,
    orbital_rate_rad_s,
    *,
    moment="spatial",
):
    """``max M_a / max M_g`` (paper Fig. 2) for a dynamically symmetric box.

    The aerodynamic maximum is that of the spatial characteristic (1) over α **and** φ (the
    worst spin angle φ = 45°; ``moment="averaged"`` uses (2), averaged over φ, instead); the
    gravity-gradient maximum is ``3|J_n − J_x| ω_orb²/2`` (at 45° from the radius). Units:
    Δx [m], sides [m], J [kg·m²], q [Pa], ω_orb [rad/s]; the ratio is dimensionless.
    """
    aero = max_aerodynamic_moment(cp_offset_m, size_m, drag_coefficient, dynamic_pressure_Pa, moment=moment)
    return aero / max_gravity_gradient_moment(inertia_x, inertia_n, orbital_rate_rad_s)


def margin_boundary(
    size_m, inertia_x, inertia_n, drag_coefficient, dynamic_pressure_Pa, orbital_rate_rad_s, *, moment="spatial"
):
    """Relative margin ``Δx̄ = Δx/l`` at which :func:`max_aero_to_max_gravity_ratio` equals 1 [-].

    The ratio is linear in Δx (the inertia is held fixed), so
    ``Δx̄ = max M_g / (l · max M_a(Δx = 1 m))``. Above it the aerodynamic moment dominates.
    """
    size_m = jnp.asarray(size_m, dtype=float)
    unit = max_aerodynamic_moment(1.0, size_m, drag_coefficient, dynamic_pressure_Pa, moment=moment)
    return max_gravity_gradient_moment(inertia_x, inertia_n, orbital_rate_rad_s) / (unit * size_m[..., 0])


class ScaledSpacecraft(NamedTuple):
    """Parameters of a geometrically similar satellite (SI units)."""

    size_m: jnp.ndarray
    mass_kg: jnp.ndarray
    inertia_kg_m2: jnp.ndarray
    cp_offset_m: jnp.ndarray


def scale_spacecraft_parameters(size_m, mass_kg, inertia, cp_offset_m, factor, density_ratio=1.0):
    """A satellite ``factor`` = N times larger in every dimension (``docs/models.md#analytic-laws``, scaling).

    Lengths and Δx ×N (equal relative margin Δx̄), mass ×N³γ, inertia ×N⁵γ, with
    ``γ = density_ratio`` the volumetric density of the large satellite over the small one's.
    """
    volume_factor = factor**3 * density_ratio
    return ScaledSpacecraft(
        jnp.asarray(size_m, dtype=float) * factor,
        jnp.asarray(mass_kg, dtype=float) * volume_factor,
        jnp.asarray(inertia, dtype=float) * volume_factor * factor**2,
        jnp.asarray(cp_offset_m, dtype=float) * factor,
    )


def ballistic_coefficient_ratio(factor, density_ratio=1.0):
    """σ_x of the small satellite over that of one N times larger: ``N γ`` (area ×N², mass ×N³γ)."""
    return factor * density_ratio


def angular_acceleration_ratio(factor, density_ratio=1.0):
    """Aerodynamic angular acceleration (m0) of the small satellite over the large one's: ``N² γ``.

    ``m0 ∝ Δx S / J_n ∝ N·N²/(N⁵γ)`` at equal Δx̄ and q.
    """
    return factor**2 * density_ratio


def _density(atmosphere_or_fn, altitude_m):
    if hasattr(atmosphere_or_fn, "density"):
        return atmosphere_or_fn.density(altitude_m)
    return atmosphere_or_fn(altitude_m)


def decay_rate(altitude_m, ballistic_coefficient, density_fn, mu=EARTH_MU_M3_S2, earth_radius=EARTH_RADIUS_M):
    """``dh/dt = da/dt = −σ_x ρ(h) sqrt(μ (R_E + h))`` [m/s] for a circular orbit.

    The decay law of ``docs/models.md#orbit-and-atmosphere``.

    ``density_fn``: a callable ``ρ(h)`` [kg/m³] or an :class:`aerostab.environment.AbstractAtmosphere`.
    """
    return -ballistic_coefficient * _density(density_fn, altitude_m) * jnp.sqrt(mu * (earth_radius + altitude_m))


def integrate_decay(
    altitude0_m,
    ballistic_coefficient,
    atmosphere,
    duration_s: float,
    step_s: float = 86400.0,
    *,
    mu=EARTH_MU_M3_S2,
    earth_radius=EARTH_RADIUS_M,
    min_altitude_m=100e3,
):
    """Altitude history of a decaying circular orbit: RK4 in ``lax.scan`` with a large step.

    Returns ``(t_s, altitude_m)`` of length ``ceil(duration/step) + 1``. ``duration_s`` and
    ``step_s`` are static (Python floats); the altitude becomes NaN (and stays NaN) once it
    falls below ``min_altitude_m`` or leaves the atmosphere model's range. The decay is slow
    (days per km above ~250 km), so a one-day step is accurate to ~1e-9 relative there; near
    re-entry pass a smaller step.
    """
    n_steps = max(1, math.ceil(float(duration_s) / float(step_s) - 1e-9))
    h = float(step_s)

    def rate(alt):
        return decay_rate(alt, ballistic_coefficient, atmosphere, mu, earth_radius)

    def step(alt, _):
        k1 = rate(alt)
        k2 = rate(alt + 0.5 * h * k1)
        k3 = rate(alt + 0.5 * h * k2)
        k4 = rate(alt + h * k3)
        new = alt + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        new = jnp.where(new >= min_altitude_m, new, jnp.nan)
        return new, new

    alt0 = jnp.asarray(altitude0_m, dtype=float)
    _, alts = jax.lax.scan(step, alt0, None, length=n_steps)
    return jnp.arange(n_steps + 1) * h, jnp.concatenate([alt0[None], alts])


_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)


def lifetime(
    altitude0_m,
    ballistic_coefficient,
    atmosphere,
    end_altitude_m=150e3,
    *,
    mu=EARTH_MU_M3_S2,
    earth_radius=EARTH_RADIUS_M,
    panels: int = 512,
):
    """Time [s] for a circular orbit to decay from ``altitude0_m`` to ``end_altitude_m`` (150 km default).

    The decay ODE integrated exactly in altitude: ``T = ∫_{h_end}^{h0} dh / (σ_x ρ(h) sqrt(μ(R_E + h)))``,
    composite 8-point Gauss–Legendre on ``panels`` equal panels (static). Differentiable in
    σ_x and the altitudes.
    """
    h0 = jnp.asarray(altitude0_m, dtype=float)
    h1 = jnp.asarray(end_altitude_m, dtype=float)
    width = (h0 - h1) / panels
    nodes = jnp.asarray(_GL_NODES)
    weights = jnp.asarray(_GL_WEIGHTS)
    starts = h1[..., None] + width[..., None] * jnp.arange(panels)  # (..., panels)
    alt = starts[..., None] + 0.5 * width[..., None, None] * (nodes + 1.0)  # (..., panels, 8)
    sigma = jnp.asarray(ballistic_coefficient)[..., None, None]
    integrand = -1.0 / decay_rate(alt, sigma, atmosphere, mu, earth_radius)
    return jnp.sum(0.5 * width[..., None, None] * weights * integrand, axis=(-2, -1))
