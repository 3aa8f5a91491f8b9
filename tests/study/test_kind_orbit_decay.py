"""Kind ``orbit_decay`` end to end: against SciPy integrations of dh/dt = −σ_x ρ sqrt(μ (R_E + h))."""

import copy
import json

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from study_issues import study_issues as _issues

import aerostab
from aerostab.results import read_table

MU, RE = 3.986004418e14, 6371.0e3
RHO0, H0, HS = 1.0e-12, 450e3, 50e3
ATMOSPHERE = {"model": "exponential", "rho0_kg_m3": RHO0, "h0_km": H0 / 1e3, "scale_height_km": HS / 1e3}
DAY = 86400.0

STUDY = {
    "name": "test-decay",
    "kind": "orbit_decay",
    "environment": {"atmosphere": ATMOSPHERE},
    "decay": {
        "altitude0_km": 450,
        "duration_days": 250,
        "end_altitude_km": 200,
        "step_days": 0.25,
        "reference": "big",
        "satellites": [
            {"label": "3U nose-first", "spacecraft": {"preset": "samsat-218d"}, "attitude": "stabilised"},
            {"label": "3U tumbling", "spacecraft": {"preset": "samsat-218d"}, "attitude": "tumbling", "mass_kg": 1.4},
            {"label": "big", "mass_kg": 600, "area_m2": 3.0, "drag_coefficient": 2.4, "source": "test"},
        ],
    },
}
SIGMA = {"3U nose-first": 2.2 * 0.01 / 2.0, "3U tumbling": 2.2 * 0.035 / 1.4, "big": 2.4 * 3.0 / 600}


def rate_m_s(h, sigma):
    return -sigma * RHO0 * np.exp(-(h - H0) / HS) * np.sqrt(MU * (RE + h))


def lifetime_days(sigma, h0=450e3, h1=200e3):
    value, _ = quad(lambda h: -1.0 / rate_m_s(h, sigma), h1, h0, epsabs=0, epsrel=1e-12, limit=200)
    return value / DAY


def altitude_after_km(sigma, days):
    solution = solve_ivp(
        lambda t, h: rate_m_s(h, sigma), (0, days * DAY), [450e3], method="DOP853", rtol=1e-12, atol=1e-6
    )
    return solution.y[0, -1] / 1e3


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("decay") / "out")


def test_satellites_match_scipy(run):
    summary = json.loads((run.out_dir / "summary.json").read_text())
    satellites = {entry["label"]: entry for entry in summary["satellites"]}
    assert list(satellites) == ["3U nose-first", "3U tumbling", "big"]
    for label, sigma in SIGMA.items():
        entry = satellites[label]
        assert {"label", "ballistic_coefficient_m2_kg", "lifetime_days", "altitude_after_days"} <= set(entry)
        assert entry["ballistic_coefficient_m2_kg"] == pytest.approx(sigma, rel=1e-12)
        assert entry["lifetime_days"] == pytest.approx(lifetime_days(sigma), rel=1e-7)
        if lifetime_days(sigma) > 250:
            assert entry["altitude_after_days"] == pytest.approx(altitude_after_km(sigma, 250), abs=1e-4)
        else:
            assert entry["altitude_after_days"] is None
    assert satellites["3U tumbling"]["area_m2"] == pytest.approx((2 * 0.3 * 0.1 + 0.1 * 0.1) / 2)  # surface / 4
    assert satellites["3U tumbling"]["altitude_after_days"] is None  # falls to 200 km within 250 days
    assert satellites["big"]["source"] == "test"


def test_decay_rate_ratios(run):
    ratios = run.summary["decay_rate_ratio"]
    assert set(ratios) == {"3U nose-first / big", "3U tumbling / big"} and run.summary["decay_rate_reference"] == "big"
    mean_big = (450 - altitude_after_km(SIGMA["big"], 250)) / 250
    mean_3u = (450 - altitude_after_km(SIGMA["3U nose-first"], 250)) / 250
    assert ratios["3U nose-first / big"] == pytest.approx(mean_3u / mean_big, rel=1e-6)
    mean_tumbling = (450 - 200) / lifetime_days(SIGMA["3U tumbling"])
    assert ratios["3U tumbling / big"] == pytest.approx(mean_tumbling / mean_big, rel=1e-6)
    initial = run.summary["initial_decay_rate_ratio"]
    assert initial["3U tumbling / big"] == pytest.approx(SIGMA["3U tumbling"] / SIGMA["big"], rel=1e-12)


def test_history_table(run):
    table = read_table(run.out_dir / "orbit_decay.csv")
    assert list(table) == ["label", "t_days", "t_months", "altitude_km"]
    rows = table["label"] == "big"
    assert table["t_days"][rows][-1] == 250 and len(table["t_days"][rows]) == 1001
    np.testing.assert_allclose(table["t_months"][rows], table["t_days"][rows] / (365.2425 / 12))
    tumbling = table["label"] == "3U tumbling"
    assert table["altitude_km"][tumbling][-1] == 200.0
    assert table["t_days"][tumbling][-1] == pytest.approx(lifetime_days(SIGMA["3U tumbling"]), rel=1e-7)
    assert np.all(np.diff(table["altitude_km"][tumbling]) < 0)
    assert (run.out_dir / "orbit_decay.png").exists()


def _with_satellite(**entry):
    study = copy.deepcopy(STUDY)
    study["decay"]["satellites"][2] = {"label": "big", **entry}
    return study


@pytest.mark.parametrize(
    ("study", "expected"),
    [
        (
            _with_satellite(mass_kg=600),
            ["decay.satellites[2].area_m2: required without spacecraft (the mean projected area)"],
        ),
        (_with_satellite(area_m2=3), ["decay.satellites[2].mass_kg: required without spacecraft"]),
        (
            _with_satellite(spacecraft={"preset": "samsat-qb50"}, area_m2=3),
            [
                "decay.satellites[2].area_m2: give either area_m2 or spacecraft + attitude, not both",
                "decay.satellites[2].attitude: required with spacecraft: 'stabilised' or 'tumbling'",
            ],
        ),
        (
            _with_satellite(spacecraft={"preset": "samsat-qb50"}, attitude="spinning"),
            ["decay.satellites[2].attitude: must be one of 'stabilised', 'tumbling', got 'spinning'"],
        ),
        (
            _with_satellite(mass_kg=-1, area_m2=3),
            ["decay.satellites[2].mass_kg: must be between 0.01 and 100000, got -1"],
        ),
        (_with_satellite(mass_kg=600, area_m2=3, colour="red"), None),
    ],
)
def test_bad_satellites(study, expected):
    issues = _issues(study)
    if expected is None:
        assert issues[0].startswith("decay.satellites[2].colour: unknown key; allowed keys: label, mass_kg, area_m2")
    else:
        assert issues == expected


def test_bad_decay_section():
    study = copy.deepcopy(STUDY)
    study["decay"].update(end_altitude_km=500, reference="nobody")
    study["decay"]["satellites"][1]["label"] = "3U nose-first"
    assert _issues(study) == [
        "decay.end_altitude_km: must be below altitude0_km = 450, got 500",
        "decay.satellites[1].label: repeats the label of satellites[0], got '3U nose-first'",
        "decay.reference: must be one of the satellite labels ('3U nose-first', 'big'), got 'nobody'",
    ]
    assert _issues({key: value for key, value in STUDY.items() if key != "decay"}) == ["decay: required key is missing"]
    study = copy.deepcopy(STUDY)
    study["environment"] = {"atmosphere": "us1976"}
    study["decay"]["end_altitude_km"] = 80
    assert _issues(study) == [
        "decay.end_altitude_km: must be between 100 and 1000 for atmosphere 'us1976' (outside its range), got 80"
    ]
    study = copy.deepcopy(STUDY)
    study["sweep"] = {"decay.duration_days": [100, 200]}
    assert _issues(study)[0].startswith("cases: the orbit_decay kind runs one case")
