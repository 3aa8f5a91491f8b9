"""Critical roll rates (19)-(21): substituted back into the small-α laws (15), (16) they satisfy their
resonance relation (17); and they agree with a numerical root of m ω − n λ = 0 found by brentq.

Which R, G: (15), (16) are the α → 0 forms, where only the *sign* of R − G enters (through
sign(R − G) in (15)); R = J̄x ω_x. The relations ω = −4λ, ω = 2λ, ω = 4λ are met in direct
precession (G > R: sign(R − G) = −1), 3ω = 4λ in reverse precession (R > G: +1), docs/models.md#resonances.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from aerostab import analytic as an

OMEGA_A = np.array([0.002, 0.01, 0.05])  # rad/s
INERTIA_RATIOS = np.array([0.2, 0.275, 0.5])


def laws_at(omega_x, omega_a, jx, precession):
    R = jx * omega_x
    G = R + 1e-3 if precession > 0 else R - 1e-3
    omega = an.oscillation_frequency(R, omega_a)
    lam = an.spin_rate_lambda(R, G, jx, omega_a)
    return float(omega), float(lam)


@pytest.mark.parametrize("name, m, n", an.RESONANCE_RELATIONS)
def test_critical_rate_satisfies_its_relation(name, m, n):
    precession = an.RESONANCE_PRECESSION[name]
    for jx in INERTIA_RATIOS:
        rates = np.asarray(an.critical_roll_rates(OMEGA_A, jx)[name])
        assert rates.shape == OMEGA_A.shape and np.all(rates > 0)
        for omega_a, rate in zip(OMEGA_A, rates, strict=True):
            omega, lam = laws_at(rate, omega_a, jx, precession)
            assert abs(float(an.resonance_detuning(omega, lam, m, n))) < 1e-13 * omega
            # the other precession type does not resonate at this rate
            omega, lam = laws_at(rate, omega_a, jx, -precession)
            assert abs(m * omega - n * lam) > 0.1 * omega


@pytest.mark.parametrize("name, m, n", an.RESONANCE_RELATIONS)
def test_critical_rate_is_the_numerical_root(name, m, n):
    precession = an.RESONANCE_PRECESSION[name]
    omega_a, jx = 0.01, 0.2
    detuning = lambda wx: np.subtract(*np.multiply((m, n), laws_at(wx, omega_a, jx, precession)))  # noqa: E731
    root = brentq(detuning, 1e-6, 1.0, xtol=1e-16, rtol=1e-15)
    assert float(an.critical_roll_rates(omega_a, jx)[name]) == pytest.approx(root, rel=1e-12)


def test_printed_forms_and_nan_where_no_resonance():
    omega_a, jx = 0.01, 0.2
    rates = {k: float(v) for k, v in an.critical_roll_rates(omega_a, jx).items()}
    assert (
        rates["omega=-4lambda"]
        == rates["3omega=4lambda"]
        == pytest.approx(0.5 * np.sqrt(omega_a**2 / (1 - jx + 3 / 16 * jx**2)), rel=1e-15)
    )
    assert rates["omega=2lambda"] == pytest.approx(2 * np.sqrt(omega_a**2 / (1 - jx - 0.75 * jx**2)), rel=1e-15)
    assert rates["omega=4lambda"] == pytest.approx(1.5 * np.sqrt(omega_a**2 / (1 - jx - 5 / 16 * jx**2)), rel=1e-15)
    # 1 − J̄x − (3/4)J̄x² < 0 for J̄x > 2/3; 1 − J̄x − (5/16)J̄x² < 0 for J̄x > 0.8
    high = an.critical_roll_rates(omega_a, 0.9)
    assert np.isnan(float(high["omega=2lambda"])) and np.isnan(float(high["omega=4lambda"]))
    assert np.isfinite(float(high["omega=-4lambda"]))
    assert [r[0] for r in an.RESONANCE_RELATIONS] == [
        "omega=-4lambda",
        "3omega=4lambda",
        "omega=2lambda",
        "omega=4lambda",
    ]
