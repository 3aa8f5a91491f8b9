"""aerostab.run_study from Python: the trajectory kind end to end (short horizons)."""

import json

import equinox as eqx
import numpy as np
import pytest

import aerostab
from aerostab.results import read_table
from aerostab.simulate import simulate
from aerostab.study.kinds import trajectory


@pytest.fixture
def compile_once(monkeypatch):
    """Cases that differ only in values must share one compiled simulation."""
    _, alpha_and_spin = trajectory._compiled()
    counted = eqx.filter_jit(eqx.debug.assert_max_traces(simulate, max_traces=1))
    monkeypatch.setattr(trajectory, "_compiled", lambda: (counted, alpha_and_spin))


def test_run_study_several_cases(base_study, tmp_path, compile_once):
    base_study["cases"] = [
        {"label": "330 km"},
        {"label": "380 km", "orbit.altitude_km": 380, "spacecraft": {"cp_offset_m": 0.04}},
    ]
    run = aerostab.run_study(base_study, out=tmp_path / "out")
    assert run.out_dir == tmp_path / "out"
    names = sorted(p.name for p in run.out_dir.iterdir())
    assert names == [
        "provenance.json",
        "study.yaml",
        "summary.json",
        "trajectory.csv",
        "trajectory.png",
        "trajectory_cases.csv",
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no partial folder left

    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert summary == json.loads(json.dumps(run.summary))
    assert summary["name"] == "test-trajectory" and summary["kind"] == "trajectory"
    assert summary["wall_time_s"] > 0
    assert [case["label"] for case in summary["cases"]] == ["330 km", "380 km"]
    for case in summary["cases"]:
        assert set(case) >= {
            "label",
            "alpha_max_deg",
            "alpha_max_time_s",
            "crossings",
            "unlocated_crossings",
            "failed",
            "final_rates_deg_s",
        }
        assert case["failed"] is False and case["unlocated_crossings"] == 0
        assert case["final_rates_deg_s"]["x"] == pytest.approx(0.5)  # no torque about the symmetry axis
    worst = max(summary["cases"], key=lambda case: case["alpha_max_deg"])
    assert summary["alpha_max_deg"] == worst["alpha_max_deg"]
    assert summary["alpha_max_case"] == worst["label"]

    table = read_table(run.out_dir / "trajectory.csv")
    assert list(table) == ["t_s", "alpha_deg", "phi_deg", "wx_deg_s", "wy_deg_s", "wz_deg_s", "altitude_km", "case"]
    for index, case in enumerate(summary["cases"]):
        rows = table["case"] == case["label"]
        grid_max = table["alpha_deg"][rows].max()
        # the summary holds the maximum over the motion, the table a 1 s grid of it
        assert case["alpha_max_deg"] >= grid_max - 1e-9
        assert case["alpha_max_deg"] - grid_max < 0.05
        np.testing.assert_allclose(run.arrays["alpha_deg"][index], table["alpha_deg"][rows], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(table["altitude_km"][table["case"] == "380 km"], 380.0)

    assert run.arrays["t_s"].shape == (2, 301)
    assert run.arrays["case_labels"].tolist() == ["330 km", "380 km"]
    np.testing.assert_allclose(run.arrays["t_s"][0], np.arange(301.0))
    assert run.arrays["alpha_deg"][0, 0] == pytest.approx(15.0)
    provenance = json.loads((run.out_dir / "provenance.json").read_text())
    assert provenance["aerostab_version"] == aerostab.__version__
    assert provenance["jax_enable_x64"] is True and provenance["jax_devices"]
    assert "xla_cpu_use_multi_output_fusion" in provenance["xla_flags"]  # configured as the CLI does
    assert provenance["seeds"] == {"330 km": 1, "380 km": 1}
    assert set(provenance["versions"]) >= {"jax", "jaxlib", "equinox", "numpy"}
    for key in ("git", "python", "platform", "wall_time_s", "command_line", "start_time_utc"):
        assert key in provenance


def test_run_study_single_case_from_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    study_file = tmp_path / "one.yaml"
    study_file.write_text(
        "name: one\nkind: trajectory\nspacecraft: {preset: samsat-qb50}\norbit: {altitude_km: 330}\n"
        "initial: {alpha0_deg: 15, rates: {law: fixed, deg_s: {x: 0.5, y: 0.8, z: 0.8}}}\n"
        "simulation: {horizon_s: 300, output_step_s: 2.5}\n"
    )
    run = aerostab.run_study(study_file, overrides=["initial.alpha0_deg=10"])
    assert run.out_dir == tmp_path / "results" / "one"  # default folder: results/<name>
    table = read_table(run.out_dir / "trajectory.csv")
    assert "case" not in table
    assert table["t_s"][-1] == 300.0 and table["t_s"][1] == 2.5
    assert table["alpha_deg"][0] == pytest.approx(10.0)
    assert run.summary["alpha_max_deg"] >= table["alpha_deg"].max() - 1e-9
    assert run.summary["alpha_max_case"] == "one"
    resolved = (run.out_dir / "study.yaml").read_text()
    assert "alpha0_deg: 10.0" in resolved and "output_step_s: 2.5" in resolved


def test_run_study_rejects_bad_study_before_writing(base_study, tmp_path):
    base_study["orbit"]["altitude_km"] = -5
    with pytest.raises(aerostab.StudyError, match="orbit.altitude_km: must be between 100 and 1200, got -5"):
        aerostab.run_study(base_study, out=tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_output_grid_ends_on_the_horizon():
    np.testing.assert_allclose(trajectory.output_grid(10.0, 3.0), [0, 3, 6, 9, 10])
    np.testing.assert_allclose(trajectory.output_grid(9.0, 3.0), [0, 3, 6, 9])


def test_failed_realisation_is_reported(base_study, tmp_path):
    # a dense exponential atmosphere: the decaying orbit falls below its 100 km floor within the horizon
    base_study["orbit"].update(altitude_km=150, decay=True)
    base_study["environment"] = {
        "atmosphere": {"model": "exponential", "rho0_kg_m3": 1.0e-6, "h0_km": 150, "scale_height_km": 20}
    }
    base_study["cases"] = [{"label": "falls"}, {"label": "holds", "environment.atmosphere.rho0_kg_m3": 1.0e-12}]
    run = aerostab.run_study(base_study, out=tmp_path / "out")
    falls, holds = run.summary["cases"]
    assert falls["failed"] is True and falls["alpha_max_deg"] is None
    assert 0.0 < falls["failed_time_s"] < 300.0
    assert holds["failed"] is False and holds["failed_time_s"] is None
    assert 149.9 < holds["final_altitude_km"] < 150.0  # decays, slowly
    assert run.summary["failed_cases"] == 1
    assert run.summary["alpha_max_case"] == "holds"
    assert json.loads((run.out_dir / "summary.json").read_text())["cases"][0]["final_rates_deg_s"]["x"] is None
    cases = read_table(run.out_dir / "trajectory_cases.csv")
    assert cases["failed"].tolist() == [True, False]
    assert (run.out_dir / "trajectory.png").exists()
