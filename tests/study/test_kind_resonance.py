"""Kind resonance through run_study: the Fig. 4 descent's jump, its table and figure; refusals.

The physics of the jump (its altitude against the closed form (19)) is in
``tests/reference/test_resonance_in_motion.py``; here one descent at 0.4 °/s checks what the kind
writes: the jump lies between the end of the run and the altitude where the roll rate meets (19),
which is the closed form's own 266.9 km (the critical_rates kind's crossing).
"""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from study_issues import study_issues

import aerostab
from aerostab.results import read_table

REPO = Path(__file__).resolve().parents[2]
STUDY = yaml.safe_load((REPO / "studies" / "fig4_resonance.yaml").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def descent(tmp_path_factory):
    study = copy.deepcopy(STUDY)
    study["cases"] = study["cases"][:1]  # 0.4 °/s
    return aerostab.run_study(study, out=tmp_path_factory.mktemp("resonance") / "out")


def test_one_jump_below_the_critical_altitude_of_19(descent):
    (case,) = descent.summary["cases"]
    (jump,) = case["jumps"]
    (critical,) = case["critical_altitudes_km"]["3omega=4lambda"]
    assert critical == pytest.approx(266.9, abs=0.1)  # as results/fig5-critical-rates finds for 0.4 °/s
    assert case["final_altitude_km"] < jump["altitude_km"] < critical < 270.0
    assert jump["envelope_after_deg"] - jump["envelope_before_deg"] > 20.0


def test_the_periods_table_holds_the_measured_frequencies(descent):
    table = read_table(descent.out_dir / "resonance_periods.csv")
    (case,) = descent.summary["cases"]
    assert len(table["t_s"]) == case["periods"] > 500
    assert np.all(np.diff(table["t_s"]) > 0) and np.all(np.diff(table["altitude_km"]) < 0)
    omega, lam = np.deg2rad(table["omega_deg_s"]), np.deg2rad(table["lambda_deg_s"])
    assert np.allclose(np.deg2rad(table["detuning_3omega=4lambda_deg_s"]), 3 * omega - 4 * lam, equal_nan=True)
    assert (descent.out_dir / "resonance.png").is_file()


def test_random_tip_off_is_refused_naming_the_key():
    study = copy.deepcopy(STUDY)
    study["initial"]["rates"] = {"law": "normal"}
    del study["cases"]
    issues = study_issues(study)
    assert any(issue.startswith("initial.rates.law: the resonance kind follows one motion") for issue in issues)


def test_the_jump_is_attributed_to_3omega_4lambda(descent):
    """The motion dwells at 3ω = 4λ before the jump (the detuning of (19) is near zero there)."""
    (jump,) = descent.summary["cases"][0]["jumps"]
    assert jump["relation"] == "3omega=4lambda"
    assert 0.0 <= jump["relative_detuning"] < 0.05


def test_segments_restart_the_integration_without_changing_the_motion():
    """Three segments against one: the same α(t) to the integrator's truncation error (before any jump)."""
    from aerostab.study.kinds.trajectory import run_trajectory_case, segmented_motion
    from aerostab.study.loader import load_study

    study = copy.deepcopy(STUDY)
    del study["cases"]
    # the horizon and output step of tests/study/test_kind_resonance_map.py's trajectories: one compiled program
    study["simulation"].update(horizon_s=6000.0, output_step_s=10.0)
    resolved = load_study(study).cases[0].study
    whole = run_trajectory_case(resolved)["columns"]
    pieces = segmented_motion(resolved, max_segment_s=2000.0)
    assert pieces["segments"] == 3
    np.testing.assert_array_equal(pieces["columns"]["t_s"], whole["t_s"])
    np.testing.assert_allclose(pieces["columns"]["alpha_deg"], whole["alpha_deg"], atol=1e-6)
    np.testing.assert_allclose(pieces["columns"]["altitude_km"], whole["altitude_km"], atol=1e-9)


def test_the_curves_table_holds_19_through_the_descent(descent):
    """resonance_curves.csv: ω_xkr of (19) passes 0.4 °/s where the summary says the roll rate meets it."""
    from aerostab.study.kinds.critical_rates import crossing_altitudes

    curves = read_table(descent.out_dir / "resonance_curves.csv")
    rows = curves["relation"] == "3omega=4lambda"
    (case,) = descent.summary["cases"]
    assert crossing_altitudes(curves["altitude_km"][rows], curves["omega_xkr_deg_s"][rows], 0.4) == pytest.approx(
        case["critical_altitudes_km"]["3omega=4lambda"]
    )
    assert np.min(curves["altitude_km"]) <= case["final_altitude_km"] and np.max(curves["altitude_km"]) >= 270.0
    assert (descent.out_dir / "resonance_fig5.png").is_file()
