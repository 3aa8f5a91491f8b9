"""What the figures call things (aerostab.plotting.names) and the wording of α_max in the trajectory figure."""

import numpy as np
import pytest

from aerostab.plotting.detumbling import _running_extremes
from aerostab.plotting.names import (
    atmosphere_name,
    case_value,
    orbital_period_s,
    orbits_text,
    rates_text,
    readable_label,
    spacecraft_name,
)
from aerostab.plotting.trajectory import swing_text

STUDY = {
    "name": "fig3-horizon-growth",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 330.0, "mu_m3_s2": 398600441800000.0, "earth_radius_km": 6371.0},
    "environment": {"atmosphere": "gost4401-81"},
    "initial": {"rates": {"law": "normal", "three_sigma_deg_s": {"x": 0.5, "y": 2.5, "z": 2.5}}},
    "simulation": {"horizon_s": 1350.0},
    "cases": [{"label": "horizon = 1350 s"}, {"label": "horizon = 16200 s", "simulation": {"horizon_s": 16200.0}}],
}


def test_names_not_code_names():
    assert spacecraft_name(STUDY) == "SamSat-QB50"
    assert atmosphere_name(STUDY) == "GOST 4401-81"
    assert atmosphere_name({"environment": {"atmosphere": "us1976"}}) == "US 1976"
    assert atmosphere_name({"environment": {"atmosphere": {"model": "exponential"}}}) == "exponential atmosphere"
    assert rates_text(STUDY) == "3σ_ω = (0.5, 2.5, 2.5) °/s (x, y, z)"


def test_case_values_and_horizons_in_orbits():
    assert case_value(STUDY, "horizon = 16200 s", "simulation.horizon_s") == 16200.0
    assert case_value(STUDY, "horizon = 1350 s", "simulation.horizon_s") == 1350.0
    period = orbital_period_s(STUDY)
    assert period == pytest.approx(5459.1, abs=0.1)  # 2π √((6701 km)³/μ)
    assert orbits_text(1350.0, period) == "≈ 0.25 orbit"
    assert orbits_text(period, period) == "1 orbit"
    assert orbits_text(3 * period, period) == "3 orbits"
    assert orbits_text(0.4 * period, period) == "0.4 orbit"
    assert readable_label(STUDY, "horizon = 16200 s") == "horizon ≈ 3 orbits (16200 s)"
    # the one case of a study without cases is labelled with the study's name: no label in a legend
    assert readable_label({"name": "quickstart"}, "quickstart") == ""


def test_tumbling_follows_the_threshold():
    assert swing_text(148.86, 175.0) == "swings to 148.9°, below the 175° tumbling threshold"
    assert swing_text(175.0, 175.0).startswith("tumbles")


def test_running_extremes():
    low, high = _running_extremes(np.array([0.0, 5.0, 1.0, 3.0, 2.0]), 3)
    np.testing.assert_array_equal(low, [0.0, 0.0, 1.0, 1.0, 2.0])
    np.testing.assert_array_equal(high, [5.0, 5.0, 5.0, 3.0, 3.0])
