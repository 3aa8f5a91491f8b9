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
