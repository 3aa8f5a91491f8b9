"""Resonances of the perturbed spatial motion: relations (17) and critical roll rates (19)-(21)
(``docs/models.md#resonances``).

A resonance ``m ω − n λ = 0`` (17) of the oscillation frequency ω (16) and the mean spin rate
λ (15) with the ``|sin 2φ|`` perturbation (6). The critical roll rate ``ω_xkr`` of each
relation follows by putting ``R = J̄x ω_x`` in the small-α forms (15), (16):
``ω = sqrt(4ω_a² + R²)``, ``λ = R(1/J̄x − 1/2) + s ω/2`` with ``s = sign(R − G)``:

- ``ω = −4λ``, direct (s = −1): ``ω = ω_x (4 − 2J̄x)`` → (19)
- ``3ω = 4λ``, reverse (s = +1): ``ω = ω_x (4 − 2J̄x)`` → (19) (the same rate)
- ``ω = 2λ``, direct: ``ω = ω_x (1 − J̄x/2)`` → (20)
- ``ω = 4λ``, direct: ``3ω = ω_x (4 − 2J̄x)`` → (21)

Squaring and using ``ω² = 4ω_a² + J̄x² ω_x²`` gives the printed closed forms. They hold for
``ω_x > 0`` (J̄x < 2); where the radicand is negative the relation cannot be met (NaN).
"""

import jax.numpy as jnp

#: ``(name, m, n)`` of the relations ``m ω − n λ = 0`` (paper eq. (17)) that the exciting power (18) selects.
RESONANCE_RELATIONS = (
    ("omega=-4lambda", 1, -4),
    ("3omega=4lambda", 3, 4),
    ("omega=2lambda", 1, 2),
    ("omega=4lambda", 1, 4),
)

#: Precession type in which each relation occurs: +1 direct (G > R), −1 reverse (R > G).
RESONANCE_PRECESSION = {
    "omega=-4lambda": 1,
    "3omega=4lambda": -1,
    "omega=2lambda": 1,
    "omega=4lambda": 1,
}


def _rate(factor, omega_a, denominator):
    """``factor·sqrt(ω_a²/denominator)``, NaN where the radicand is negative (no critical rate)."""
    radicand = omega_a**2 / denominator
    ok = radicand >= 0.0
    return jnp.where(ok, factor * jnp.sqrt(jnp.where(ok, radicand, 0.0)), jnp.nan)


def critical_roll_rates(omega_a, inertia_ratio_x):
    """Critical roll rates ``ω_xkr`` [rad/s] of the resonances, paper eqs. (19)-(21).

    ``omega_a = sqrt(−m0 m_nk)`` [rad/s] (an array of altitudes gives the curves ω_xkr(H)),
    ``inertia_ratio_x = J̄x = J_x/J_n``. Returns a dict keyed like :data:`RESONANCE_RELATIONS`:

    - "omega=-4lambda", "3omega=4lambda": ``½ sqrt(ω_a² / (1 − J̄x + (3/16) J̄x²))``  (19)
    - "omega=2lambda": ``2 sqrt(ω_a² / (1 − J̄x − (3/4) J̄x²))``  (20)
    - "omega=4lambda": ``(3/2) sqrt(ω_a² / (1 − J̄x − (5/16) J̄x²))``  (21)

    NaN where the radicand is negative.
    """
    jx = jnp.asarray(inertia_ratio_x, dtype=float)
    rate_19 = _rate(0.5, omega_a, 1.0 - jx + (3.0 / 16.0) * jx**2)
    return {
        "omega=-4lambda": rate_19,
        "3omega=4lambda": rate_19,
        "omega=2lambda": _rate(2.0, omega_a, 1.0 - jx - 0.75 * jx**2),
        "omega=4lambda": _rate(1.5, omega_a, 1.0 - jx - (5.0 / 16.0) * jx**2),
    }


def resonance_detuning(omega, lam, m, n):
    """``m ω − n λ`` [rad/s], the left side of relation (17); zero at an exact resonance."""
    return m * omega - n * lam
