"""Kind ``critical_rates`` end to end: ω_xkr(H) against (19)-(21) computed here with numpy."""

import copy
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from study_issues import study_issues as _issues

import aerostab
from aerostab.results import read_table

MU, RE = 3.986004418e14, 6371.0e3
RHO0, H0, HS = 3.0e-11, 270e3, 40e3  # exponential atmosphere: ρ known in closed form
ATMOSPHERE = {"model": "exponential", "rho0_kg_m3": RHO0, "h0_km": H0 / 1e3, "scale_height_km": HS / 1e3}

STUDY = {
    "name": "test-critical",
    "kind": "critical_rates",
    "spacecraft": {"preset": "samsat-218d"},
    "environment": {"atmosphere": ATMOSPHERE},
    "critical": {"altitudes_km": {"min": 240, "max": 300, "step": 2}, "reference_roll_rate_deg_s": 0.4},
}
RELATIONS = ("omega=-4lambda", "3omega=4lambda", "omega=2lambda", "omega=4lambda")


def expected_rates_deg_s(altitude_km, dx=0.05, jx=0.005, jn=0.025, l=0.3, b=0.1, c0=2.2):
    """(19)-(21) from docs/models.md#resonances with numpy: q(H), m0 = −Δx c0 S q/J_n, m_nk = 4/(3π) + 8 k_s/(3π)."""
    h = np.asarray(altitude_km, dtype=float) * 1e3
    q = 0.5 * RHO0 * np.exp(-(h - H0) / HS) * MU / (RE + h)
    m0 = -dx * c0 * b * b * q / jn
    m_nk = 4 / (3 * np.pi) + 8 * (l / b) / (3 * np.pi)
    omega_a2 = -m0 * m_nk
    jbar = jx / jn
    with np.errstate(invalid="ignore"):
        r19 = 0.5 * np.sqrt(omega_a2 / (1 - jbar + 3 / 16 * jbar**2))
        r20 = 2.0 * np.sqrt(omega_a2 / (1 - jbar - 3 / 4 * jbar**2))
        r21 = 1.5 * np.sqrt(omega_a2 / (1 - jbar - 5 / 16 * jbar**2))
    return {name: np.degrees(r) for name, r in zip(RELATIONS, (r19, r19, r20, r21), strict=True)}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("critical") / "out")


def test_summary_matches_numpy(run):
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert len(summary["cases"]) == 31 * 4
    altitudes = np.arange(240, 301, 2.0)
    expected = expected_rates_deg_s(altitudes)
    for entry in summary["cases"]:
        assert set(entry) == {"altitude_km", "relation", "omega_xkr_deg_s"}
        assert entry["relation"] in RELATIONS and isinstance(entry["omega_xkr_deg_s"], float)
        index = int(np.argmin(np.abs(altitudes - entry["altitude_km"])))
        assert entry["omega_xkr_deg_s"] == pytest.approx(expected[entry["relation"]][index], rel=1e-10)
    table = read_table(run.out_dir / "critical_rates.csv", text_columns=("relation",))
    assert list(table) == ["altitude_km", "dynamic_pressure_Pa", "omega_a_deg_s", "relation", "omega_xkr_deg_s"]
    assert (run.out_dir / "critical_rates.png").exists()


def test_crossing_of_the_reference_roll_rate(run):
    # where (19) equals 0.4 °/s, solved here by root finding on the closed form
    root = brentq(lambda h: expected_rates_deg_s(h)["omega=-4lambda"] - 0.4, 240, 300)
    crossings = {c["relation"]: c["altitude_km"] for c in run.summary["crossings"]}
    assert set(crossings) == {"omega=-4lambda", "3omega=4lambda"}  # (20), (21) stay above 0.4 °/s here
    assert crossings["omega=-4lambda"] == pytest.approx(root, abs=0.05)  # linear interpolation on a 2 km grid


def test_undefined_relation_is_null(tmp_path):
    study = copy.deepcopy(STUDY)
    study["spacecraft"]["inertia_kg_m2"] = [0.0225, 0.025, 0.025]  # J̄x = 0.9: (20), (21) have no real root
    study["critical"] = {"altitudes_km": [250, 280]}
    run = aerostab.run_study(study, out=tmp_path / "out")
    values = {(c["altitude_km"], c["relation"]): c["omega_xkr_deg_s"] for c in run.summary["cases"]}
    expected = expected_rates_deg_s([250, 280], jx=0.0225)
    assert values[(250.0, "omega=2lambda")] is None and values[(280.0, "omega=4lambda")] is None
    assert math.isnan(expected["omega=2lambda"][0])
    assert values[(280.0, "omega=-4lambda")] == pytest.approx(expected["omega=-4lambda"][1], rel=1e-10)
    assert run.summary["crossings"] == []


def test_several_spacecraft_are_labelled(tmp_path):
    study = copy.deepcopy(STUDY)
    study["critical"] = {"altitudes_km": [250, 260]}
    study["cases"] = [{"label": "218d"}, {"label": "qb50", "spacecraft": {"preset": "samsat-qb50"}}]
    run = aerostab.run_study(study, out=tmp_path / "out")
    assert {entry["label"] for entry in run.summary["cases"]} == {"218d", "qb50"}
    qb50 = {
        (c["altitude_km"], c["relation"]): c["omega_xkr_deg_s"] for c in run.summary["cases"] if c["label"] == "qb50"
    }
    expected = expected_rates_deg_s([260], dx=0.055, jx=0.0033, jn=0.012)
    assert qb50[(260.0, "omega=4lambda")] == pytest.approx(expected["omega=4lambda"][0], rel=1e-10)
    assert list(read_table(run.out_dir / "critical_rates.csv"))[0] == "label"


@pytest.mark.parametrize(
    ("critical", "expected"),
    [
        (
            {"altitudes_km": [250, 1300]},
            "critical.altitudes_km[1]: must be between 100 and 1200 for atmosphere 'exponential'",
        ),
        ({"altitudes_km": {"min": 300, "max": 200, "step": 1}}, "critical.altitudes_km: max must be at least min"),
        ({"altitudes_km": {"min": 200, "max": 300, "step": 0}}, "critical.altitudes_km.step: must be greater than 0"),
        ({"altitudes_km": 250}, "critical.altitudes_km: must be a list of numbers or a mapping {min, max, step}"),
        ({"altitudes_km": []}, "critical.altitudes_km: must be a non-empty list of numbers"),
        (
            {"reference_roll_rate_deg_s": -1},
            "critical.reference_roll_rate_deg_s: must be greater than 0 and at most 1000, got -1",
        ),
        ({"altitude_km": [250]}, "critical.altitude_km: unknown key (did you mean 'altitudes_km'?)"),
    ],
)
def test_bad_critical_section(critical, expected):
    study = {**STUDY, "critical": critical}
    (issue,) = _issues(study)
    assert issue.startswith(expected), issue


def test_gost_range_and_required_spacecraft():
    study = {
        **STUDY,
        "environment": {"atmosphere": "us1976"},
        "critical": {"altitudes_km": {"min": 200, "max": 1100, "step": 10}},
    }
    (issue,) = _issues(study)
    assert issue == (
        "critical.altitudes_km.max: must be between 100 and 1000 for atmosphere 'us1976' (outside its range), got 1100"
    )
    study = {key: value for key, value in STUDY.items() if key != "spacecraft"}
    assert _issues(study) == ["spacecraft: required key is missing"]
    (issue,) = _issues({**STUDY, "orbit": {"altitude_km": 300}})
    assert issue.startswith("orbit: the critical_rates kind does not take this section (it takes the common sections: ")
