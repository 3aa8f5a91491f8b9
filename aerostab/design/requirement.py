"""The requirement P(α_max < α*) ≥ p*: the exact estimate, its smoothed surrogate and their gradients.

On n fixed realisations (common random numbers) the exact estimate ``P̂ = #{α_i < α*}/n`` is a step
function of the design, with zero gradient almost everywhere. The optimiser works on the
sigmoid-smoothed indicator

    P_τ(θ) = (1/n) Σ_i s((α* − α_i(θ))/τ),   s(x) = 1/(1 + e^(−x)),

whose gradient is the kernel-weighted mean of the realisations' own pathwise gradients,

    ∇P_τ = −(1/n) Σ_i s'((α* − α_i)/τ)/τ · ∇α_i,   ∇α_i = −∇cos α_i / sin α_i.

As τ → 0 the weights ``s'(·/τ)/τ`` tend to a δ at α_i = α*, and ``∇P_τ`` to ``f(α*)·(−∂α/∂θ | α = α*)``
averaged there: the derivative of the probability (α_i continuous in θ). The bias of P_τ against P̂
is of order τ² f'(α*), and the gradient's variance grows like 1/(n τ f(α*)): the optimiser starts
at a large τ and shrinks it (:mod:`aerostab.design.optimiser`).

Tumbling realisations (α_max near 180°) and realisations that settle far below α* get weights
≈ e^(−|α* − α_i|/τ): they carry no gradient, as they should — a small change of the design
moves none of them across α*. A failed realisation (non-finite state) counts as not meeting the
requirement and carries no gradient. Where ``sin α_i`` vanishes (α_i = 0 or 180°) the weight is
zero to round-off, and the term is dropped rather than multiplied out (∞·0).

Angles in degrees, gradients per unit of the study's units of each variable.
"""

import math

import numpy as np

from aerostab.montecarlo.statistics import clopper_pearson

#: Weights below this are dropped (their realisations are > 690 τ from α*).
_NEGLIGIBLE_WEIGHT = 1e-300


def alpha_max_deg(cos_alpha_max) -> np.ndarray:
    """α_max [deg] from cos α_max (NaN stays NaN)."""
    return np.rad2deg(np.arccos(np.clip(np.asarray(cos_alpha_max, dtype=float), -1.0, 1.0)))


def exact_probability(cos_alpha_max, failed, alpha_star_deg) -> tuple[float, float, float, int]:
    """``(P̂, ci_low, ci_high, k)``: the fraction with α_max < α*, its Clopper–Pearson 95 % interval and the count.

    Failed realisations count as not meeting the requirement.
    """
    alpha = alpha_max_deg(cos_alpha_max)
    meets = (~np.asarray(failed, dtype=bool)) & np.isfinite(alpha) & (alpha < alpha_star_deg)
    k, n = int(np.count_nonzero(meets)), int(meets.size)
    low, high = clopper_pearson(k, n)
    return k / n, low, high, k


def smoothed_probability(cos_alpha_max, jacobian, failed, alpha_star_deg, temperature_deg):
    """``(P_τ, ∇P_τ, effective count)`` of the sigmoid-smoothed requirement (module notes).

    ``jacobian`` (n, k) is ``∂ cos α_max/∂θ`` (or None: the gradient is then None). The effective count
    ``Σ 4 s'(x_i)`` is about the number of realisations within ±τ of α*: the gradient's sample size.
    """
    if not temperature_deg > 0:
        raise ValueError(f"temperature_deg must be positive, got {temperature_deg}")
    c = np.asarray(cos_alpha_max, dtype=float)
    good = ~np.asarray(failed, dtype=bool) & np.isfinite(c)
    c = np.where(good, c, -1.0)
    alpha = alpha_max_deg(c)
    x = (alpha_star_deg - alpha) / temperature_deg
    s = 0.5 * (1.0 + np.tanh(0.5 * x))  # the logistic function without overflow
    s = np.where(good, s, 0.0)
    slope = np.where(good, s * (1.0 - s), 0.0)  # s'(x)
    n = c.size
    probability = float(np.sum(s) / n)
    effective = float(4.0 * np.sum(slope))
    if jacobian is None:
        return probability, None, effective
    sin_alpha = np.sqrt(np.maximum(1.0 - c * c, 0.0))
    weight = slope / temperature_deg  # ds/dα* per degree
    use = (weight > _NEGLIGIBLE_WEIGHT) & (sin_alpha > 0.0)
    # dα/dθ [deg per unit] = −(180/π) d cos α/dθ / sin α; dP/dθ = −weight · dα/dθ
    scale = np.where(use, weight * (180.0 / math.pi) / np.where(use, sin_alpha, 1.0), 0.0)
    jac = np.where(use[:, None], np.asarray(jacobian, dtype=float), 0.0)
    gradient = np.sum(scale[:, None] * jac, axis=0) / n
    return probability, gradient, effective


def target_probability(p_star: float, n_realisations: int, safety_sigmas: float) -> float:
    """``p* + k·sqrt(p*(1 − p*)/n)``: what the optimiser aims at, ``k`` binomial standard errors of its
    own sample above p*, so that an independent verification confirms the design (capped below 1)."""
    margin = safety_sigmas * math.sqrt(p_star * (1.0 - p_star) / n_realisations)
    return min(p_star + margin, 0.5 * (p_star + 1.0))
