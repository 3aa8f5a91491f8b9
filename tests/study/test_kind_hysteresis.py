"""Kind ``hysteresis`` end to end (tiny runs): rods alone and B-dot with rods, settling angle, residual rate."""

import copy
import json
import math

import numpy as np
import pytest
from study_issues import study_issues as _issues

import aerostab
from aerostab.plotting.detumbling import read_detumbling
from aerostab.results import read_table

MU, RE = 3.986004418e14, 6371.0e3

STUDY = {
    "name": "test-hysteresis",
    "kind": "hysteresis",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 400, "inclination_deg": 51.6},
    "environment": {"magnetic_field": "dipole", "torques": ["aerodynamic", "gravity_gradient", "hysteresis_rods"]},
    "initial": {"rates": {"law": "tumbling", "frame": "inertial", "magnitude_deg_s": 20.0}},
    "control": {"bdot": {"dt_measure_s": 0.2, "dt_compute_s": 0.05, "dt_control_s": 0.25}},
    "magnetometer": {"sample_interval_s": 0.05, "noise_std_nT": 0.0},
    "rods": {"axes": ["y", "z"], "per_axis": 2},
    "simulation": {"horizon_s": 100.0, "output_step_s": 5.0, "max_step_s": 0.1},
    "detumbling": {"settling_window_s": 50.0},
    "cases": [
        {
            "label": "rods alone",
            "control.mode": "none",
            "initial": {
                "alpha0_deg": 30,
                "rates": {"frame": "orbital", "magnitude_deg_s": 0.5, "axis": {"x": 0, "y": 1, "z": 1}},
            },
            "simulation": {"horizon_s": 600.0, "output_step_s": 10.0, "max_step_s": 1.0},
        },
        {"label": "B-dot with rods"},
    ],
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("hysteresis") / "out")


def test_summary_keys_and_settling(run):
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert summary["kind"] == "hysteresis" and [c["label"] for c in summary["cases"]] == [
        "rods alone",
        "B-dot with rods",
    ]
    alone, bdot = summary["cases"]
    for case in summary["cases"]:
        assert {"damping_time_s", "final_rate_deg_s", "spun_up", "trim_angle_deg", "settling_angle_deg"} <= set(case)
        assert "residual_rate_deg_s" in case
        assert case["rods"] is True and case["failed"] == 0 and case["settling_window_s"] == 50.0
        expected = math.degrees(math.sqrt(MU / (RE + 400e3) ** 3))
        assert case["orbital_rate_deg_s"] == pytest.approx(expected, rel=1e-12)
    assert alone["control"] == "none" and bdot["control"] == "bdot"
    assert alone["omega0_deg_s"] == 0.5 and alone["damping_time_s"] == 0.0  # below 2 °/s from the start
    assert bdot["final_rate_deg_s"] < 20.0

    _, (rods_alone, with_bdot) = read_detumbling(run.out_dir, "hysteresis_cases.csv")
    t, alpha, rate = rods_alone["t_s"], rods_alone["alpha_deg"], rods_alone["rate_deg_s"]
    np.testing.assert_allclose(np.diff(t), 10.0, rtol=1e-9)  # without coils the records are output_step_s apart
    assert alpha[0] == pytest.approx(30.0, abs=1e-6)
    window = t >= 600.0 - 50.0
    assert alone["settling_angle_deg"] == pytest.approx(np.max(alpha[window]), rel=1e-9)
    assert alone["residual_rate_deg_s"] == pytest.approx(np.mean(rate[window]), rel=1e-9)
    assert alone["trim_angle_deg"] == pytest.approx(np.median(alpha[window]), rel=1e-9)  # one realisation
    assert np.min(alpha[window]) <= alone["trim_angle_deg"] <= alone["settling_angle_deg"]
    for axis in "xyz":  # no coils, no dipole
        assert np.all(rods_alone[f"dipole_{axis}_A_m2"] == 0.0)
    window = with_bdot["t_s"] >= 100.0 - 50.0
    assert with_bdot["t_s"][-1] == pytest.approx(100.0)
    assert np.max(with_bdot["alpha_deg"][window]) <= bdot["settling_angle_deg"] + 1e-9  # rows are a subset


def test_tables_and_figure(run):
    cases = read_table(run.out_dir / "hysteresis_cases.csv")
    assert list(cases["case_index"]) == [0.0, 1.0] and list(cases["label"]) == ["rods alone", "B-dot with rods"]
    assert list(cases["control"]) == ["none", "bdot"]
    shared = read_table(run.out_dir / "detumbling_cases.csv")
    assert list(shared["case_index"]) == [0.0, 1.0] and list(shared["label"]) == list(cases["label"])
    assert list(shared["control"]) == ["none", "bdot"] and "label" not in read_table(run.out_dir / "detumbling.csv")
    assert (run.out_dir / "hysteresis.png").stat().st_size > 0
    with np.load(run.out_dir / "samples.npz") as samples:
        assert samples["damping_time_s"].shape == (2, 1)


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (["detumbling.settling_window_s=1000"], "detumbling.settling_window_s: must be at most"),
        (["rods.axes=[]"], "rods.axes: must name at least one body axis"),
        (["rods.material=mumetal"], "rods.material: must be one of"),
        (["rods.demagnetising_factor=0.001"], "rods.demagnetising_factor: applies to loop_model flatley_henretty"),
        (["environment.magnetic_field=none"], "environment.magnetic_field: the torques hysteresis_rods need"),
    ],
)
def test_schema_errors(overrides, expected):
    study = copy.deepcopy(STUDY)
    del study["cases"]
    issues = _issues(study, overrides)
    assert any(issue.startswith(expected) for issue in issues), issues


def test_record_interval_without_coils_is_checked():
    study = copy.deepcopy(STUDY)
    del study["cases"]
    issues = _issues(study, ["control.mode=none", "simulation.output_step_s=0.3"])
    assert any(issue.startswith("simulation.output_step_s: with control.mode none") for issue in issues), issues
