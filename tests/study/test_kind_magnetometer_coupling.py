"""Kind ``magnetometer_coupling`` end to end (a tiny study): its tables against closed forms, bad input refused.

The physics (the loop's dipoles, the sensor model, the closed-form bias) is checked in
tests/unit/test_coil_coupling.py and tests/unit/test_magnetometer_readings.py; here the kind's outputs are
compared with references computed independently from the saved tables.
"""

import copy

import numpy as np
import pytest
import yaml
from study_issues import study_issues

import aerostab
from aerostab import cli
from aerostab.results import read_table

STUDY = {
    "name": "test-coupling",
    "kind": "magnetometer_coupling",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 400, "inclination_deg": 51.6},
    "environment": {"magnetic_field": "dipole", "torques": ["gravity_gradient"]},
    "initial": {
        "rates": {
            "law": "tumbling",
            "frame": "inertial",
            "magnitude_deg_s": 30.0,
            "direction": "fixed",
            "axis": {"x": 0, "y": 0, "z": 1},
        }
    },
    "control": {"bdot": {"dt_measure_s": 0.3, "dt_compute_s": 0.05, "dt_control_s": 0.2, "dt_delay_s": 0.25}},
    "coupling": {"cycles": 2, "delays_s": [0.0, 0.1, 0.25, 0.4]},
    "montecarlo": {"realisations": 400, "seed": 5},
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("coupling") / "out")


def test_files_and_the_closed_forms(run):
    out, summary = run.out_dir, run.summary
    for name in ("readings.csv", "cycles.csv", "bdot_error_vs_delay.csv", "magnetometer_coupling.png"):
        assert (out / name).stat().st_size > 0
    table = read_table(out / "bdot_error_vs_delay.csv")
    np.testing.assert_allclose(table["delay_s"], [0.0, 0.1, 0.25, 0.4])
    # the noise σ‖w‖ from numpy's pseudo-inverse of the quadratic fit on the 31 samples (0.3 s at 100 Hz)
    tau = np.linspace(0.0, 0.3, 31)
    weights = np.array([0.0, 1.0, 0.6]) @ np.linalg.pinv(np.stack([np.ones_like(tau), tau, tau**2], axis=1))
    assert summary["cyclogram"]["samples"] == 31
    assert summary["noise_closed_form_nT_s"] == pytest.approx(1500.0 * np.linalg.norm(weights), rel=1e-9)
    # 400 draws: the sample std is within 4 × 1/√800 = 14 % of σ‖w‖
    for axis in "xyz":
        np.testing.assert_allclose(table[f"std_error_{axis}_nT_s"], summary["noise_closed_form_nT_s"], rtol=0.14)
    # the bias: the previous cycle's dipole (cycles.csv) through the residual κ m e^{−(τ+Δd)/τ_d} and the weights
    cycles = read_table(out / "cycles.csv")
    previous = np.array([cycles[f"dipole_{axis}_A_m2"][0] for axis in "xyz"])
    np.testing.assert_allclose(summary["previous_dipole_A_m2"], previous, rtol=1e-10)
    gain = weights @ np.exp(-tau / 0.035)
    for k, delay in enumerate(table["delay_s"]):
        expected = 1.6e-3 * previous * np.exp(-delay / 0.035) * gain * 1e9
        bias = np.array([table[f"bias_closed_form_{axis}_nT_s"][k] for axis in "xyz"])
        np.testing.assert_allclose(bias, expected, rtol=1e-8, atol=1e-9)
        # the Monte Carlo mean is truncation + bias, within 4 standard errors
        mean = np.array([table[f"mean_error_{axis}_nT_s"][k] for axis in "xyz"])
        spread = 4 * summary["noise_closed_form_nT_s"] / np.sqrt(400)
        np.testing.assert_allclose(mean, expected + np.array(summary["truncation_error_nT_s"]), atol=spread)
    axis = "xyz".index(summary["worst_axis"])
    assert abs(previous[axis]) == np.max(np.abs(previous))
    expected_delay = 0.035 * np.log(1.6e-3 * abs(previous[axis]) / 150e-9)
    assert summary["delay_residual_below_lsb_s"] == pytest.approx(expected_delay, rel=1e-9)
    level = summary["noise_closed_form_nT_s"] * 1e-9
    expected_delay = 0.035 * np.log(1.6e-3 * abs(previous[axis]) * gain / level)
    assert summary["delay_bias_below_noise_s"] == pytest.approx(expected_delay, rel=1e-9)
    assert summary["paper_min_delay_s"] == 0.25 and len(summary["by_delay"]) == 4


def test_readings_table(run):
    readings = read_table(run.out_dir / "readings.csv", text_columns=("phase",))
    cycles = read_table(run.out_dir / "cycles.csv")
    assert set(readings["phase"]) == {"measure", "compute", "control", "delay"}
    np.testing.assert_allclose(np.diff(readings["t_s"]), 0.01, atol=1e-9)  # 100 Hz through every phase
    assert np.count_nonzero(readings["in_measurement"].astype(bool)) == 2 * 31
    for k in range(2):
        on = (readings["cycle"] == k) & (readings["phase"] == "control")
        for axis in "xyz":  # while on: κ m of the cycle's dipole, in nT
            np.testing.assert_allclose(
                readings[f"coil_field_{axis}_nT"][on], 1.6e-3 * cycles[f"dipole_{axis}_A_m2"][k] * 1e9
            )
    for axis in "xyz":
        reading = readings[f"reading_{axis}_nT"]
        np.testing.assert_allclose(reading / 150.0, np.round(reading / 150.0), atol=1e-6)
        noise = reading - readings[f"field_{axis}_nT"] - readings[f"coil_field_{axis}_nT"]
        assert np.max(np.abs(noise)) < 6 * 1500.0


def test_the_resolved_study_reruns(run):
    resolved = yaml.safe_load((run.out_dir / "study.yaml").read_text(encoding="utf-8"))
    assert resolved["coupling"]["cycles"] == 2 and resolved["montecarlo"]["realisations"] == 400
    assert resolved["magnetometer"]["coil_decay_time_s"] == 0.035


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (["coupling.delays_s=[-0.1, 0.2]"], "coupling.delays_s: each must be in [0, 10]"),
        (["coupling.cycles=1"], "coupling.cycles:"),
        (["control.mode=none"], "control.mode: the coils must switch"),
        (["environment.magnetic_field=none"], "environment.magnetic_field:"),
        (["montecarlo.chunk_size=4"], "montecarlo.chunk_size: unknown key"),
        (["environment.torques=[hysteresis_rods]"], "environment.torques:"),
        (["control.bdot.dt_measure_s=0.01"], "control.bdot.dt_measure_s:"),
    ],
)
def test_bad_input_names_the_key(overrides, expected):
    issues = study_issues(copy.deepcopy(STUDY), overrides)
    assert any(issue.startswith(expected) for issue in issues), issues


def test_several_cases_are_refused():
    study = copy.deepcopy(STUDY)
    study["sweep"] = {"initial.rates.magnitude_deg_s": [10, 30]}
    issues = study_issues(study)
    assert any(issue.startswith("cases: the magnetometer_coupling kind runs one case") for issue in issues), issues


def test_cli_exits_2_on_a_bad_delay(tmp_path, capsys):
    study = copy.deepcopy(STUDY)
    study["coupling"]["delays_s"] = {"min": 0.0, "max": 20.0, "step": 1.0}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(study, allow_unicode=True), encoding="utf-8")
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "coupling.delays_s" in err and "internal error" not in err
