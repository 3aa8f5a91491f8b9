"""Kind ``torque_ratio`` end to end: against a brute-force maximum of the box torques over the attitude."""

import copy
import json

import numpy as np
import pytest
from study_issues import study_issues as _issues

import aerostab

MU, RE = 3.986004418e14, 6371.0e3
RHO0, H0, HS = 3.0e-12, 400e3, 60e3
ATMOSPHERE = {"model": "exponential", "rho0_kg_m3": RHO0, "h0_km": H0 / 1e3, "scale_height_km": HS / 1e3}
QB50 = dict(size=(0.3, 0.1, 0.1), inertia=(0.0033, 0.012, 0.012), dx=0.055)
D218 = dict(size=(0.3, 0.1, 0.1), inertia=(0.005, 0.025, 0.025), dx=0.05)

STUDY = {
    "name": "test-torque-ratio",
    "kind": "torque_ratio",
    "environment": {"atmosphere": ATMOSPHERE},
    "map": {
        "spacecraft": {"preset": "samsat-qb50"},
        "altitude_km": [300, 400, 50],
        "relative_margin": [0.01, 0.2, 0.01],
        "scale": [1, 10],
    },
    "cases": [
        {"label": "218D", "spacecraft": {"preset": "samsat-218d"}, "orbit": {"altitude_km": 486}},
        {"label": "QB50", "spacecraft": {"preset": "samsat-qb50"}, "orbit": {"altitude_km": 405}},
    ],
}


def flow(altitude_km):
    h = altitude_km * 1e3
    q = 0.5 * RHO0 * np.exp(-(h - H0) / HS) * MU / (RE + h)
    return q, np.sqrt(MU / (RE + h) ** 3)


def brute_force_ratio(dx, size, inertia, altitude_km, c0=2.2):
    """max |M_aero| / max |M_gg| over a grid of attitudes, from the torque formulas of docs/models.md#torques."""
    q, omega = flow(altitude_km)
    alpha, phi = np.meshgrid(np.radians(np.linspace(0, 180, 1801)), np.radians(np.arange(0, 360, 1.0)))
    e = np.stack([np.cos(alpha), np.sin(alpha) * np.sin(phi), np.sin(alpha) * np.cos(phi)], axis=-1)
    l, by, bz = size
    area = np.abs(e) @ np.array([by * bz, l * bz, l * by])
    force = -c0 * q * area[..., None] * e
    aero = np.linalg.norm(np.cross(np.array([-dx, 0.0, 0.0]), force), axis=-1).max()
    theta, psi = np.meshgrid(np.radians(np.linspace(0, 180, 361)), np.radians(np.arange(0, 360, 0.5)))
    r = np.stack([np.cos(theta), np.sin(theta) * np.cos(psi), np.sin(theta) * np.sin(psi)], axis=-1)
    gravity = np.linalg.norm(3 * omega**2 * np.cross(r, r * np.array(inertia)), axis=-1).max()
    return aero / gravity


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("torque") / "out")


def test_case_ratios_match_the_brute_force(run):
    summary = json.loads((run.out_dir / "summary.json").read_text())
    cases = {case["label"]: case for case in summary["cases"]}
    assert set(cases) == {"218D", "QB50"}
    for label, box, altitude in (("218D", D218, 486.0), ("QB50", QB50, 405.0)):
        case = cases[label]
        assert {"label", "altitude_km", "ratio_max_aero_to_max_gravity"} <= set(case)
        assert case["altitude_km"] == altitude and isinstance(case["ratio_max_aero_to_max_gravity"], float)
        expected = brute_force_ratio(box["dx"], box["size"], box["inertia"], altitude)
        assert case["ratio_max_aero_to_max_gravity"] == pytest.approx(expected, rel=1e-4)
        # the boundary margin is where the ratio is 1
        dx_boundary = case["relative_margin_boundary"] * box["size"][0]
        assert brute_force_ratio(dx_boundary, box["size"], box["inertia"], altitude) == pytest.approx(1.0, rel=1e-4)
        assert case["aero_dominates"] is bool(expected > 1)


def test_map_and_the_10x_satellite(run):
    names = sorted(p.name for p in run.out_dir.iterdir())
    assert names == [
        "provenance.json",
        "study.yaml",
        "summary.json",
        "torque_ratio.png",
        "torque_ratio_boundary.csv",
        "torque_ratio_cases.csv",
        "torque_ratio_map.npz",
    ]
    with np.load(run.out_dir / "torque_ratio_map.npz") as data:
        np.testing.assert_allclose(data["altitude_km"], [300, 350, 400])
        np.testing.assert_allclose(data["relative_margin"], np.arange(1, 21) / 100)
        ratio = data["ratio"]
    assert ratio.shape == (2, 3, 20)
    # 3U at 350 km, Δx̄ = 0.05
    assert ratio[0, 1, 4] == pytest.approx(brute_force_ratio(0.05 * 0.3, QB50["size"], QB50["inertia"], 350), rel=1e-4)
    # 10x larger, same density: sides x10, inertia x1e5, Δx x10 at equal Δx̄
    big = brute_force_ratio(0.05 * 3.0, (3.0, 1.0, 1.0), tuple(np.array(QB50["inertia"]) * 1e5), 350)
    assert ratio[1, 1, 4] == pytest.approx(big, rel=1e-4)
    assert ratio[1, 1, 4] == pytest.approx(ratio[0, 1, 4] / 100, rel=1e-12)  # accelerations scale as N^-2
    boundary = run.summary["map"]["boundary_at_altitudes_km"]
    assert boundary["altitude_km"] == [300.0, 350.0, 400.0]
    np.testing.assert_allclose(np.array(boundary["scale 10"]) / np.array(boundary["scale 1"]), 100.0, rtol=1e-12)
    np.testing.assert_allclose(ratio[0, 1, :], np.arange(1, 21) / 100 / boundary["scale 1"][1], rtol=1e-10)


def test_map_only_and_single_spacecraft(tmp_path):
    study = {key: value for key, value in STUDY.items() if key != "cases"}
    run = aerostab.run_study(study, out=tmp_path / "map")
    assert run.summary["cases"] == [] and "map" in run.summary
    single = {key: value for key, value in STUDY.items() if key not in ("cases", "map")}
    single.update(spacecraft={"preset": "samsat-218d"}, orbit={"altitude_km": 486})
    run = aerostab.run_study(single, out=tmp_path / "one")
    (case,) = run.summary["cases"]
    assert case["label"] == "test-torque-ratio" and "map" not in run.summary
    assert not (run.out_dir / "torque_ratio_map.npz").exists()


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        (
            "altitude_km",
            [300, 200, 10],
            "map.altitude_km: must be [min, max, step] (or {min, max, step}) with min <= max and step > 0: "
            "max must be at least min, got [300, 200, 10]",
        ),
        ("altitude_km", [300, 1300, 10], "map.altitude_km[1]: must be between 100 and 1200 for atmosphere"),
        ("relative_margin", [0, 0.5, 0.1], "map.relative_margin: must lie in (0, 0.5]"),
        ("scale", [0, 10], "map.scale[0]: must be greater than 0 and at most 100, got 0"),
        ("spacecraft", {"preset": "samsat-qb50", "cp_offset_m": 0.2}, "map.spacecraft.cp_offset_m: must be between"),
        ("spacecraft", {"mass_kg": 2}, "map.spacecraft.size_m: required when no preset is given"),
        ("altitude", [1, 2, 3], "map.altitude: unknown key (did you mean 'altitude_km'?)"),
    ],
)
def test_bad_map(key, value, expected):
    study = copy.deepcopy(STUDY)
    study["map"][key] = value
    issues = _issues(study)
    assert issues[0].startswith(expected), issues


def test_missing_parts():
    study = {key: value for key, value in STUDY.items() if key not in ("cases", "map")}
    assert _issues(study) == [
        "map: the torque_ratio kind needs a map, or a spacecraft and an orbit (per case), or both"
    ]
    study = copy.deepcopy(STUDY)
    del study["cases"][0]["orbit"]
    assert _issues(study) == [
        "cases[0] (218D): orbit: required with a spacecraft: the altitude at which its ratio is computed"
    ]
    study = copy.deepcopy(STUDY)
    study["cases"][1]["map.scale"] = [1, 5]
    assert _issues(study) == ["map: must be the same in every case (the map is drawn once)"]
