"""Distribution-free statistics of a Monte Carlo ensemble
(``docs/models.md#monte-carlo-conventions``); numpy and the standard library only.

- Empirical CDF ``F_n(x) = #{X_i ≤ x}/n`` and its Dvoretzky–Kiefer–Wolfowitz band: with
  probability at least ``1 − δ``, ``sup_x |F_n(x) − F(x)| ≤ ε = sqrt(ln(2/δ)/(2n))``
  (Massart's constant, valid for every n and every F).
- Quantiles with order-statistic confidence intervals: for the p-quantile ξ_p of a continuous
  law, ``B = #{X_i ≤ ξ_p} ~ Binomial(n, p)`` and ``P(X_(r) ≤ ξ_p < X_(s)) = P(r ≤ B ≤ s − 1)``;
  r and s are chosen from the binomial CDF so that this is at least the confidence.
- Kolmogorov–Smirnov distance to an analytic, possibly *defective* CDF, restricted to
  ``x < upper`` (α_max < 180°, where the missing mass of the planar laws is the
  tumbling probability), and the two-sample KS distance with its asymptotic p-value.
- ``P(X ≤ x*)`` and the tumbling fraction with Clopper–Pearson (exact binomial) intervals:
  for k successes in n, ``[B⁻¹(δ/2; k, n−k+1), B⁻¹(1−δ/2; k+1, n−k)]`` with the beta quantile
  B⁻¹, the lower end 0 when k = 0 and the upper end 1 when k = n.

SciPy is not a run-time dependency: the regularised incomplete beta function is evaluated by
its continued fraction (modified Lentz), its inverse by bisection; both are tested against
``scipy.stats``. Samples with NaN (failed realisations) are rejected: drop them and report
their count (numerical failures are reported, never swallowed) before calling these functions.
"""

import math

import numpy as np

_CF_TINY = 1e-300
_CF_EPS = 1e-15


def _as_sample(sample, name="sample"):
    x = np.asarray(sample, dtype=float).ravel()
    if x.size == 0:
        raise ValueError(f"{name} is empty")
    if np.isnan(x).any():
        raise ValueError(
            f"{name} contains {int(np.isnan(x).sum())} NaN value(s) (failed realisations?): "
            "drop them and report their count before computing statistics"
        )
    return x


def _check_confidence(confidence):
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")


# --- special functions ----------------------------------------------------------------------


def _beta_continued_fraction(a, b, x):
    """Continued fraction of I_x(a, b) (Numerical Recipes §6.4), modified Lentz; x < (a+1)/(a+b+2)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > _CF_TINY else _CF_TINY)
    h = d
    # converges in O(sqrt(max(a, b))) terms
    max_terms = 200 + 20 * int(math.sqrt(max(a, b)))
    for m in range(1, max_terms + 1):
        m2 = 2 * m
        for numerator in (
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
        ):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > _CF_TINY else _CF_TINY)
            c = 1.0 + numerator / c
            c = c if abs(c) > _CF_TINY else _CF_TINY
            delta = c * d
            h *= delta
        if abs(delta - 1.0) < _CF_EPS:
            return h
    raise ArithmeticError(f"incomplete beta continued fraction did not converge (a={a}, b={b}, x={x})")


def _stirling_remainder(x):
    """``δ(x) = ln Γ(x) − ((x − ½) ln x − x + ½ ln 2π)``, by its asymptotic series for x ≥ 10."""
    if x < 10.0:
        return math.lgamma(x) - ((x - 0.5) * math.log(x) - x + 0.5 * math.log(2.0 * math.pi))
    inverse_square = 1.0 / (x * x)
    series = 1.0 / 12 - inverse_square * (
        1.0 / 360 - inverse_square * (1.0 / 1260 - inverse_square * (1.0 / 1680 - inverse_square / 1188))
    )
    return series / x


def _log_beta_front(a, b, x):
    """``ln(x^a (1−x)^b / B(a, b))`` without the cancellation of ``ln Γ`` differences at large a, b.

    With Stirling's formula for the three Γ: ``a ln(x(a+b)/a) + b ln((1−x)(a+b)/b) + ½ ln(ab/(2π(a+b)))
    − δ(a) − δ(b) + δ(a+b)``; the first two terms are ``log1p`` of the distance from the mode.
    """
    total = a + b
    shift = x * b - (1.0 - x) * a  # x (a + b) − a
    # log1p near the mode (where it avoids the cancellation), the plain ratio far from it
    log_ratio_a = math.log1p(shift / a) if abs(shift) < 0.5 * a else math.log(x * total / a)
    log_ratio_b = math.log1p(-shift / b) if abs(shift) < 0.5 * b else math.log((1.0 - x) * total / b)
    return (
        a * log_ratio_a
        + b * log_ratio_b
        + 0.5 * math.log(a * b / (2.0 * math.pi * total))
        - _stirling_remainder(a)
        - _stirling_remainder(b)
        + _stirling_remainder(total)
    )


def regularized_incomplete_beta(a, b, x):
    """``I_x(a, b) = B(x; a, b)/B(a, b)`` for a, b > 0 and x in [0, 1] (scalar floats).

    ``I_x = x^a (1−x)^b / (a B(a, b)) · CF`` with the continued fraction of NR §6.4, used for
    ``x < (a+1)/(a+b+2)`` and through the symmetry ``I_x(a, b) = 1 − I_{1−x}(b, a)`` otherwise.
    """
    a, b, x = float(a), float(b), float(x)
    if a <= 0.0 or b <= 0.0:
        raise ValueError(f"incomplete beta needs a, b > 0, got a={a}, b={b}")
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"incomplete beta needs x in [0, 1], got {x}")
    if x == 0.0 or x == 1.0:
        return x
    log_front = _log_beta_front(a, b, x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _beta_continued_fraction(a, b, x) / a
    return 1.0 - math.exp(log_front) * _beta_continued_fraction(b, a, 1.0 - x) / b


def beta_quantile(q, a, b):
    """Inverse of ``x ↦ I_x(a, b)``: the q-quantile of Beta(a, b), by bisection to float resolution."""
    q = float(q)
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"beta quantile needs q in [0, 1], got {q}")
    if q == 0.0 or q == 1.0:
        return q
    low, high = 0.0, 1.0
    for _ in range(1100):  # enough halvings to reach the smallest subnormal
        middle = 0.5 * (low + high)
        if middle <= low or middle >= high:
            break
        if regularized_incomplete_beta(a, b, middle) < q:
            low = middle
        else:
            high = middle
    return 0.5 * (low + high)


def binomial_cdf(k, n, p):
    """``P(B ≤ k)`` for ``B ~ Binomial(n, p)``: ``I_{1−p}(n − k, k + 1)`` (0 for k < 0, 1 for k ≥ n)."""
    if k < 0:
        return 0.0
    if k >= n:
        return 1.0
    if p <= 0.0:
        return 1.0
    if p >= 1.0:
        return 0.0
    return regularized_incomplete_beta(n - k, k + 1, 1.0 - p)


def _smallest_integer(predicate, low, high):
    """Smallest integer k in [low, high] with ``predicate(k)`` true (predicate monotone; high if none)."""
    while low < high:
        middle = (low + high) // 2
        if predicate(middle):
            high = middle
        else:
            low = middle + 1
    return low


def kolmogorov_survival(lam):
    """``Q_KS(λ) = 2 Σ_{k≥1} (−1)^{k−1} exp(−2k²λ²)``, the asymptotic law of ``sqrt(n) D_n``.

    For small λ the dual (Jacobi theta) series ``1 − sqrt(2π)/λ Σ exp(−(2k−1)²π²/(8λ²))`` is used.
    """
    lam = float(lam)
    if lam <= 0.0:
        return 1.0
    if lam < 1.0:
        total = sum(math.exp(-((2 * k - 1) ** 2) * math.pi**2 / (8.0 * lam * lam)) for k in range(1, 20))
        return min(max(1.0 - math.sqrt(2.0 * math.pi) / lam * total, 0.0), 1.0)
    total = sum((-1) ** (k - 1) * math.exp(-2.0 * k * k * lam * lam) for k in range(1, 101))
    return min(max(2.0 * total, 0.0), 1.0)


# --- ensemble statistics --------------------------------------------------------------------


def empirical_cdf(sample):
    """``(x, F)``: the sorted sample and ``F_n(x_(i)) = i/n`` (right-continuous steps, ties repeated)."""
    x = np.sort(_as_sample(sample))
    return x, np.arange(1, x.size + 1) / x.size


def dkw_band(n, confidence=0.95):
    """Half-width ε of the DKW band: ``P(sup|F_n − F| > ε) ≤ 2 exp(−2nε²) = 1 − confidence``."""
    _check_confidence(confidence)
    if n < 1:
        raise ValueError(f"DKW band needs n >= 1, got {n}")
    return math.sqrt(math.log(2.0 / (1.0 - confidence)) / (2.0 * n))


def empirical_cdf_band(sample, confidence=0.95):
    """``(x, F, lower, upper)``: the empirical CDF and its DKW band clipped to [0, 1] (for plots and tables)."""
    x, cdf = empirical_cdf(sample)
    epsilon = dkw_band(x.size, confidence)
    return x, cdf, np.clip(cdf - epsilon, 0.0, 1.0), np.clip(cdf + epsilon, 0.0, 1.0)


def quantile_order_statistics(n, p, confidence=0.95):
    """1-based ranks ``(r, s)`` with ``P(X_(r) ≤ ξ_p < X_(s)) ≥ confidence`` for a continuous law.

    ``P(X_(r) ≤ ξ_p < X_(s)) = F_B(s−1) − F_B(r−1)`` with ``B ~ Binomial(n, p)``; r is the largest
    rank with ``F_B(r−1) ≤ δ/2`` and s the smallest with ``F_B(s−1) ≥ 1 − δ/2`` (``δ = 1 −
    confidence``). ``r = 0`` or ``s = n + 1`` mean the interval is open on that side (n too small
    for the tail quantile).
    """
    _check_confidence(confidence)
    tail = 0.5 * (1.0 - confidence)
    # r − 1 is the largest k with F_B(k) <= tail, i.e. r is the smallest k >= 0 with F_B(k) > tail
    r = _smallest_integer(lambda k: binomial_cdf(k, n, p) > tail, 0, n)
    s = _smallest_integer(lambda k: binomial_cdf(k - 1, n, p) >= 1.0 - tail, 1, n + 1)
    return r, s


def quantiles_with_ci(sample, probabilities=(0.5, 0.9, 0.95, 0.99), confidence=0.95):
    """``{p: (value, low, high)}``: sample quantiles with distribution-free confidence intervals.

    The value is the order statistic ``X_(⌈np⌉)`` (the inverse of the empirical CDF, numpy's
    ``inverted_cdf``); ``(low, high) = (X_(r), X_(s))`` from :func:`quantile_order_statistics`,
    ``−inf``/``+inf`` where the sample is too small to bound that side.
    """
    x = np.sort(_as_sample(sample))
    n = x.size
    result = {}
    for p in np.atleast_1d(probabilities):
        p = float(p)
        if not 0.0 < p < 1.0:
            raise ValueError(f"quantile probabilities must be in (0, 1), got {p}")
        value = x[max(math.ceil(n * p - 1e-12), 1) - 1]
        r, s = quantile_order_statistics(n, p, confidence)
        low = x[r - 1] if r >= 1 else -math.inf
        high = x[s - 1] if s <= n else math.inf
        result[p] = (float(value), float(low), float(high))
    return result


#: Sample points per evaluation of the law in :func:`sup_distance_below`.
_SUP_BLOCK = 2**18


def sup_distance_below(sample, analytic_cdf, upper=math.inf):
    """``sup_{x < upper} |F_n(x) − F(x)|`` with ``F_n`` counting *all* n realisations.

    ``analytic_cdf`` is a vectorised callable, non-decreasing and continuous on ``(−∞, upper]``;
    it may be defective (``F(upper) < 1``, e.g. law (11) at α = π, whose missing mass is the
    tumbling probability). Realisations at or above ``upper`` stay in the denominator, so the
    comparison measures the shape of the law on ``x < upper`` and not the tumbling fraction
    (compare that separately with :func:`tumbling_fraction`).

    Exact for step-function ``F_n``: the supremum is reached at a jump, on either side of it
    (``F_n(x_j−)`` and ``F_n(x_j)``, ties counted), or just below ``upper`` (``F(upper)`` is
    evaluated there; with ``upper = inf`` the limit ``F(+∞)`` is taken as 1).
    """
    x = np.sort(_as_sample(sample))
    n = x.size
    below_upper_count = int(np.searchsorted(x, upper, side="left"))
    distance = 0.0
    # the jumps x_j < upper, a block at a time: the law's values and both sides of each jump held
    # for one block only, so the memory beyond the sorted sample is bounded at 10⁷ realisations
    for start in range(0, below_upper_count, _SUP_BLOCK):
        block = x[start : min(start + _SUP_BLOCK, below_upper_count)]
        values = block[np.concatenate(([start == 0 or block[0] != x[start - 1]], block[1:] != block[:-1]))]
        if not values.size:  # the block repeats the previous block's last value
            continue
        cdf = np.asarray(analytic_cdf(values), dtype=float)
        before = np.searchsorted(x, values, side="left") / n
        after = np.searchsorted(x, values, side="right") / n
        distance = max(distance, float(np.max(np.maximum(np.abs(after - cdf), np.abs(before - cdf)))))
    below_upper = below_upper_count / n
    if math.isfinite(upper):
        end = float(np.asarray(analytic_cdf(np.asarray([upper], dtype=float)), dtype=float)[0])
        distance = max(distance, abs(below_upper - end))
    else:
        distance = max(distance, abs(below_upper - 1.0))
    return distance


def ks_two_sample(a, b):
    """Two-sample Kolmogorov–Smirnov ``(D, p)``: ``D = sup|F_a − F_b|``, p its asymptotic p-value.

    ``p = Q_KS(sqrt(n m/(n + m)) D)`` (:func:`kolmogorov_survival`; SciPy's ``kstwobign.sf``), the
    classical limit law. For a few hundred values per sample it is a little conservative: SciPy's
    ``ks_2samp(method="asymp")`` evaluates the finite-n one-sample law at ``n = round(nm/(n+m))``
    instead and gives p-values a few percent (up to ~10 % in the far tail) smaller.
    """
    a = np.sort(_as_sample(a, "a"))
    b = np.sort(_as_sample(b, "b"))
    pooled = np.concatenate([a, b])
    distance = float(
        np.max(
            np.abs(
                np.searchsorted(a, pooled, side="right") / a.size - np.searchsorted(b, pooled, side="right") / b.size
            )
        )
    )
    effective_n = a.size * b.size / (a.size + b.size)
    return distance, kolmogorov_survival(math.sqrt(effective_n) * distance)


def clopper_pearson(k, n, confidence=0.95):
    """Exact (Clopper–Pearson) interval ``(low, high)`` for a binomial proportion with k successes in n.

    ``low = B⁻¹(δ/2; k, n − k + 1)`` (0 for k = 0), ``high = B⁻¹(1 − δ/2; k + 1, n − k)`` (1 for k = n).
    """
    _check_confidence(confidence)
    k, n = int(k), int(n)
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"Clopper-Pearson needs 0 <= k <= n and n >= 1, got k={k}, n={n}")
    tail = 0.5 * (1.0 - confidence)
    low = 0.0 if k == 0 else beta_quantile(tail, k, n - k + 1)
    high = 1.0 if k == n else beta_quantile(1.0 - tail, k + 1, n - k)
    return low, high


def probability_below(sample, threshold, confidence=0.95):
    """``(p, low, high)``: the fraction ``#{X_i ≤ threshold}/n`` and its Clopper–Pearson interval."""
    x = _as_sample(sample)
    k = int(np.count_nonzero(x <= threshold))
    low, high = clopper_pearson(k, x.size, confidence)
    return k / x.size, low, high


def tumbling_fraction(alpha_max_rad, threshold_rad=math.pi - 1e-6, confidence=0.95):
    """``(fraction, low, high)``: share of realisations with ``α_max ≥ threshold_rad`` and its Clopper–Pearson CI.

    The planar laws put a tumbling satellite at exactly π; a spatial run reports the largest α
    reached, which for a turn-over can fall short of π: pick ``threshold_rad`` accordingly.
    """
    x = _as_sample(alpha_max_rad, "alpha_max_rad")
    k = int(np.count_nonzero(x >= threshold_rad))
    low, high = clopper_pearson(k, x.size, confidence)
    return k / x.size, low, high
