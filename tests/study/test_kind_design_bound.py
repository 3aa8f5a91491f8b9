"""Kind ``design_bound`` end to end: d from (22), (23) and the tolerated rate, computed here with numpy."""

import copy
import json
import math

import numpy as np
import pytest
from study_issues import study_issues as _issues

import aerostab
from aerostab.results import read_table

MU, RE = 3.986004418e14, 6371.0e3
RHO0, H0, HS = 4.0e-12, 380e3, 55e3
ATMOSPHERE = {"model": "exponential", "rho0_kg_m3": RHO0, "h0_km": H0 / 1e3, "scale_height_km": HS / 1e3}
D_QB50 = 0.055 * 0.3 * 0.1 / 0.012

STUDY = {
    "name": "test-design",
    "kind": "design_bound",
    "spacecraft": {"preset": "samsat-qb50"},
    "environment": {"atmosphere": ATMOSPHERE},
    "design": {
        "altitude_km": [300, 380, 450],
        "alpha_star_deg": [20, 30],
        "p_star": 0.95,
        "alpha0_deg": 0,
        "rates": {"law": "rayleigh", "sigma_deg_s": [0.05, 0.2]},
        "report_altitude_km": 380,
        "nomogram": {"cp_offset_m": {"min": 0, "max": 0.06, "step": 0.02}, "transverse_inertia_kg_m2": [0.01, 0.02]},
    },
}


def q_of(altitude_km):
    h = np.asarray(altitude_km, dtype=float) * 1e3
    return 0.5 * RHO0 * np.exp(-(h - H0) / HS) * MU / (RE + h)


def d_rayleigh(sigma_deg_s, p_star, alpha_star_deg, alpha0_deg, q, c0=2.2):  # paper eq. (22)
    sigma = np.radians(sigma_deg_s)
    gap = np.cos(np.radians(alpha_star_deg)) - np.cos(np.radians(alpha0_deg))
    return np.pi * sigma**2 * np.log(1 - p_star) / (4 * c0 * gap * q)


def d_uniform(max_deg_s, p_star, alpha_star_deg, alpha0_deg, q, c0=2.2):  # paper eq. (23)
    gap = np.cos(np.radians(alpha0_deg)) - np.cos(np.radians(alpha_star_deg))
    return np.pi * (np.radians(max_deg_s) * p_star) ** 2 / (8 * c0 * gap * q)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("design") / "out")


def test_required_d_and_tolerated_sigma(run):
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert len(summary["cases"]) == 3 * 2 * 2
    for case in summary["cases"]:
        for key in ("label", "altitude_km", "alpha_star_deg", "p_star", "d_required_m_per_kg", "sigma_allowed_deg_s"):
            assert key in case
        assert isinstance(case["label"], str) and isinstance(case["d_required_m_per_kg"], float)
        q = q_of(case["altitude_km"])
        expected = d_rayleigh(case["sigma_deg_s"], 0.95, case["alpha_star_deg"], 0.0, q)
        assert case["d_required_m_per_kg"] == pytest.approx(expected, rel=1e-10)
        # the σ that makes SamSat-QB50's own d exactly sufficient: (22) solved for σ
        sigma = case["sigma_allowed_deg_s"]
        assert d_rayleigh(sigma, 0.95, case["alpha_star_deg"], 0.0, q) == pytest.approx(D_QB50, rel=1e-10)
        assert case["meets_requirement"] is bool(D_QB50 >= expected)
    assert summary["spacecraft"][0]["d_m_per_kg"] == pytest.approx(D_QB50)


def test_bound_is_the_planar_law_at_p_star(run):
    # (11) with c = 0 and a = -d c0 q (4/π): F(α*) = 1 - exp(-|a| (cos α0 - cos α*) / σ²) equals p* at d_required
    for case in run.summary["cases"]:
        a = case["d_required_m_per_kg"] * 2.2 * q_of(case["altitude_km"]) * 4 / np.pi
        sigma = np.radians(case["sigma_deg_s"])
        cdf = 1 - np.exp(-a * (1 - np.cos(np.radians(case["alpha_star_deg"]))) / sigma**2)
        assert cdf == pytest.approx(0.95, rel=1e-10)


def test_tolerated_at_the_report_altitude_and_nomogram(run):
    tolerated = {entry["alpha_star_deg"]: entry for entry in run.summary["tolerated"]}
    assert set(tolerated) == {20.0, 30.0}
    for alpha_star, entry in tolerated.items():
        assert entry["altitude_km"] == 380 and entry["p_star"] == 0.95
        sigma = math.sqrt(
            4 * 2.2 * (1 - math.cos(math.radians(alpha_star))) * q_of(380) * D_QB50 / (-math.pi * math.log(0.05))
        )
        assert entry["sigma_allowed_deg_s"] == pytest.approx(math.degrees(sigma), rel=1e-10)
    nomogram = read_table(run.out_dir / "design_nomogram.csv")
    np.testing.assert_allclose(
        nomogram["d_m_per_kg"], nomogram["cp_offset_m"] * 0.3 * 0.1 / nomogram["transverse_inertia_kg_m2"]
    )
    assert len(nomogram["d_m_per_kg"]) == 4 * 2
    assert (run.out_dir / "design_nomogram.png").exists() and (run.out_dir / "design_tolerated.csv").exists()


def test_uniform_law(tmp_path):
    study = copy.deepcopy(STUDY)
    study["design"]["rates"] = {"law": "uniform", "max_deg_s": [0.1]}
    study["design"]["alpha0_deg"] = 5
    del study["design"]["report_altitude_km"]
    run = aerostab.run_study(study, out=tmp_path / "out")
    for case in run.summary["cases"]:
        q = q_of(case["altitude_km"])
        assert case["d_required_m_per_kg"] == pytest.approx(
            d_uniform(0.1, 0.95, case["alpha_star_deg"], 5, q), rel=1e-10
        )
        assert case["sigma_allowed_deg_s"] is None
        assert d_uniform(case["max_allowed_deg_s"], 0.95, case["alpha_star_deg"], 5, q) == pytest.approx(
            D_QB50, rel=1e-10
        )
    assert run.summary["tolerated"] == []


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (
            {"alpha_star_deg": [20, 0]},
            "design.alpha_star_deg[1]: must be greater than alpha0_deg = 0 and at most 180, got 0",
        ),
        ({"p_star": 1}, "design.p_star: must be greater than 0 and less than 1, got 1"),
        ({"rates": {"law": "normal"}}, "design.rates.law: must be one of 'rayleigh', 'uniform', got 'normal'"),
        ({"rates": {"law": "rayleigh", "max_deg_s": [1]}}, "design.rates.sigma_deg_s: required key is missing"),
        (
            {"rates": {"law": "rayleigh", "sigma_deg_s": [0.1, -1]}},
            "design.rates.sigma_deg_s[1]: must be greater than 0 and at most 1000, got -1",
        ),
        (
            {"altitude_km": {"min": 250, "max": 1300, "step": 50}},
            "design.altitude_km.max: must be between 100 and 1200",
        ),
        ({"report_altitude_km": 50}, "design.report_altitude_km: must be between 100 and 1200, got 50"),
        (
            {"nomogram": {"transverse_inertia_kg_m2": []}},
            "design.nomogram.transverse_inertia_kg_m2: must list at least one value",
        ),
    ],
)
def test_bad_design_section(change, expected):
    study = copy.deepcopy(STUDY)
    study["design"].update(change)
    issues = _issues(study)
    assert any(issue.startswith(expected) for issue in issues), issues


def test_spacecraft_is_required():
    study = {key: value for key, value in STUDY.items() if key != "spacecraft"}
    assert _issues(study) == ["spacecraft: required key is missing"]
