"""Ensemble statistics against scipy.stats, brute force and coverage by simulation (each statistic
against something independent)."""

import math

import numpy as np
import pytest
from scipy import stats

from aerostab.montecarlo import (
    beta_quantile,
    binomial_cdf,
    clopper_pearson,
    dkw_band,
    empirical_cdf,
    empirical_cdf_band,
    kolmogorov_survival,
    ks_two_sample,
    probability_below,
    quantile_order_statistics,
    quantiles_with_ci,
    regularized_incomplete_beta,
    sup_distance_below,
    tumbling_fraction,
)


def test_empirical_cdf_steps_and_ties():
    x, cdf = empirical_cdf([3.0, 1.0, 2.0, 2.0])
    np.testing.assert_array_equal(x, [1.0, 2.0, 2.0, 3.0])
    np.testing.assert_array_equal(cdf, [0.25, 0.5, 0.75, 1.0])
    with pytest.raises(ValueError, match="NaN"):
        empirical_cdf([1.0, np.nan])
    _, _, lower, upper = empirical_cdf_band(np.arange(10.0))
    assert lower.min() == 0.0 and upper.max() == 1.0


def test_dkw_band_formula_and_coverage_by_simulation():
    assert dkw_band(500, 0.95) == pytest.approx(math.sqrt(math.log(40.0) / 1000.0), rel=1e-15)
    rng = np.random.default_rng(8)
    epsilon = dkw_band(500, 0.95)
    law = stats.gamma(2.0)
    inside = [sup_distance_below(law.rvs(500, random_state=rng), law.cdf) <= epsilon for _ in range(200)]
    assert np.mean(inside) >= 0.93


@pytest.mark.parametrize("a, b", [(0.5, 0.5), (1.0, 3.0), (2.5, 7.0), (30.0, 4.0), (400.0, 9600.0), (2.0, 1e5)])
def test_incomplete_beta_and_its_quantile_match_scipy(a, b):
    for x in (1e-6, 1e-3, 0.01, 0.2, 0.5, 0.8, 0.99, 1 - 1e-9):
        assert regularized_incomplete_beta(a, b, x) == pytest.approx(stats.beta.cdf(x, a, b), rel=1e-11, abs=1e-300)
    for q in (1e-6, 0.025, 0.5, 0.975, 1 - 1e-6):
        assert beta_quantile(q, a, b) == pytest.approx(stats.beta.ppf(q, a, b), rel=1e-10)


def test_binomial_cdf_matches_scipy():
    for n, p in [(10, 0.3), (500, 0.9), (100_000, 0.01)]:
        for k in np.unique(np.linspace(-1, n, 9).astype(int)):
            assert binomial_cdf(int(k), n, p) == pytest.approx(stats.binom.cdf(k, n, p), rel=1e-10, abs=1e-300)


@pytest.mark.parametrize(
    "k, n", [(0, 10), (10, 10), (1, 10), (3, 17), (0, 1), (1, 1), (50, 100), (372, 1000), (5, 100_000), (9990, 10_000)]
)
@pytest.mark.parametrize("confidence", [0.95, 0.99])
def test_clopper_pearson_matches_scipy_exact_interval(k, n, confidence):
    low, high = clopper_pearson(k, n, confidence)
    reference = stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="exact")
    assert low == pytest.approx(reference.low, rel=1e-10, abs=1e-300)
    assert high == pytest.approx(reference.high, rel=1e-10)
    if k == 0:
        assert low == 0.0 and high == pytest.approx(1.0 - ((1.0 - confidence) / 2.0) ** (1.0 / n), rel=1e-12)
    if k == n:
        assert high == 1.0 and low == pytest.approx(((1.0 - confidence) / 2.0) ** (1.0 / n), rel=1e-12)


def test_probability_below_and_tumbling_fraction():
    sample = np.concatenate([np.linspace(0.1, 2.0, 600), np.full(400, math.pi)])
    p, low, high = probability_below(sample, 1.0)
    k = int(np.sum(sample <= 1.0))
    assert p == k / 1000
    reference = stats.binomtest(k, 1000).proportion_ci(method="exact")
    assert (low, high) == pytest.approx((reference.low, reference.high), rel=1e-10)
    fraction, low, high = tumbling_fraction(sample)
    assert fraction == 0.4 and low < 0.4 < high
    assert probability_below(sample, 10.0)[0:2] == (1.0, clopper_pearson(1000, 1000)[0])
    assert tumbling_fraction(np.zeros(20))[0:2] == (0.0, 0.0)


def test_quantile_ranks_are_the_binomial_ones():
    for n, p in [(200, 0.5), (200, 0.9), (10_000, 0.99), (20, 0.95)]:
        r, s = quantile_order_statistics(n, p)
        tail = 0.025
        if r >= 1:
            assert stats.binom.cdf(r - 1, n, p) <= tail < stats.binom.cdf(r, n, p)
        if s <= n:
            assert stats.binom.cdf(s - 2, n, p) < 1.0 - tail <= stats.binom.cdf(s - 1, n, p)
        coverage = stats.binom.cdf(s - 1, n, p) - stats.binom.cdf(r - 1, n, p)
        assert coverage >= 0.95
    # n = 20 cannot bound the 0.95-quantile from above: the interval is open there
    assert quantile_order_statistics(20, 0.95)[1] == 21
    values = quantiles_with_ci(np.arange(1.0, 21.0), [0.95])[0.95]
    assert values[0] == 19.0 and values[2] == math.inf


def test_quantile_values_are_the_inverse_empirical_cdf():
    sample = np.random.default_rng(1).normal(size=1001)
    result = quantiles_with_ci(sample, [0.5, 0.9, 0.99])
    for p, (value, low, high) in result.items():
        assert value == np.quantile(sample, p, method="inverted_cdf")
        assert low <= value <= high


def test_quantile_interval_coverage_by_simulation():
    rng = np.random.default_rng(5)
    law = stats.expon()
    probabilities = (0.5, 0.9)
    hits = {p: 0 for p in probabilities}
    trials = 400
    for _ in range(trials):
        result = quantiles_with_ci(law.rvs(300, random_state=rng), probabilities)
        for p in probabilities:
            _, low, high = result[p]
            hits[p] += low <= law.ppf(p) <= high
    for p in probabilities:
        # exact coverage is >= 0.95 (a little above, the ranks are integers); 3 binomial sd below
        assert 0.93 <= hits[p] / trials <= 0.995


def _brute_force_sup_distance(sample, cdf, upper):
    """|F_n − F| on a fine grid plus the points just left and right of every jump, x < upper."""
    sample = np.sort(sample)
    n = sample.size
    grid = np.concatenate(
        [np.linspace(sample.min() - 1.0, min(sample.max(), upper), 20_000), np.nextafter(sample, -np.inf), sample]
    )
    grid = grid[grid < upper]
    empirical = np.searchsorted(sample, grid, side="right") / n
    return np.max(np.abs(empirical - cdf(grid)))


@pytest.mark.parametrize("upper", [math.inf, 1.5, 0.3])
def test_sup_distance_matches_brute_force(upper):
    rng = np.random.default_rng(11)
    sample = np.round(rng.gamma(2.0, 0.5, size=300), 2)  # rounding makes ties
    law = stats.gamma(2.0, scale=0.55)  # not the sampling law: a visible distance
    distance = sup_distance_below(sample, law.cdf, upper)
    assert distance == pytest.approx(_brute_force_sup_distance(sample, law.cdf, upper), abs=2e-4)
    if upper == math.inf:
        assert distance == pytest.approx(stats.kstest(sample, law.cdf).statistic, rel=1e-12)


@pytest.mark.parametrize("upper", [math.inf, 1.5])
def test_sup_distance_in_blocks_equals_one_block(upper, monkeypatch):
    """The law evaluated a few points at a time (blocks of 7, ties across their edges) gives the
    one-block distance, which scipy's kstest confirms without an upper limit."""
    from aerostab.montecarlo import statistics

    rng = np.random.default_rng(12)
    sample = np.round(rng.gamma(2.0, 0.5, size=300), 1)  # many ties, some across block edges
    law = stats.gamma(2.0, scale=0.55)
    whole = sup_distance_below(sample, law.cdf, upper)
    monkeypatch.setattr(statistics, "_SUP_BLOCK", 7)
    assert sup_distance_below(sample, law.cdf, upper) == whole
    if upper == math.inf:
        assert whole == pytest.approx(stats.kstest(sample, law.cdf).statistic, rel=1e-12)


def test_defective_cdf_is_compared_below_pi_only():
    # analytic law: 60 % spread uniformly on [0, pi), the other 40 % tumble (F(pi) = 0.6)
    def analytic(x):
        return 0.6 * np.clip(np.asarray(x) / math.pi, 0.0, 1.0)

    rng = np.random.default_rng(3)
    sample = np.concatenate([rng.uniform(0.0, math.pi, 600), np.full(400, math.pi)])
    rng.shuffle(sample)
    distance = sup_distance_below(sample, analytic, math.pi)
    assert distance < dkw_band(1000, 0.95)
    # the brute force agrees, and the naive comparison that includes the atom at pi sees the 40 %
    assert distance == pytest.approx(_brute_force_sup_distance(sample, analytic, math.pi), abs=2e-4)
    assert sup_distance_below(sample, analytic) == pytest.approx(0.4)
    assert tumbling_fraction(sample)[0] == pytest.approx(1.0 - analytic(math.pi))
    # a sample that misses the tumbling mass is seen below pi
    no_tumbling = rng.uniform(0.0, math.pi, 1000)
    assert sup_distance_below(no_tumbling, analytic, math.pi) > 0.3


@pytest.mark.parametrize("shift, n, m", [(0.0, 400, 700), (0.15, 500, 500), (0.4, 300, 1000)])
def test_two_sample_ks_matches_scipy(shift, n, m):
    rng = np.random.default_rng(int(shift * 100) + n)
    a = rng.normal(size=n)
    b = rng.normal(loc=shift, size=m)
    b[:50] = a[:50]  # shared values: ties across the samples
    distance, p_value = ks_two_sample(a, b)
    reference = stats.ks_2samp(a, b, method="asymp")
    assert distance == pytest.approx(reference.statistic, rel=1e-12)
    effective_n = n * m / (n + m)
    assert p_value == pytest.approx(stats.kstwobign.sf(math.sqrt(effective_n) * distance), rel=1e-10)
    # SciPy's "asymp" uses the finite-n one-sample law at round(effective_n): close, a bit smaller
    assert reference.pvalue <= p_value <= 1.15 * reference.pvalue


def test_kolmogorov_survival_matches_scipy():
    for lam in (0.05, 0.3, 0.8, 0.99, 1.0, 1.2, 2.0, 4.0):
        assert kolmogorov_survival(lam) == pytest.approx(stats.kstwobign.sf(lam), rel=1e-10, abs=1e-300)
