"""The gallery's differences from the paper: listed in summary.json beside this run's own value."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import aerostab
from aerostab.study.paper import DIFFERENCES, differences

REPO = Path(__file__).resolve().parents[2]


def test_every_listed_study_exists_in_the_gallery():
    names = {yaml.safe_load(path.read_text(encoding="utf-8"))["name"] for path in (REPO / "studies").glob("*.yaml")}
    assert set(DIFFERENCES) <= names


def test_the_phi_approximation_difference_is_the_relative_error():
    """The reason given for 0.0178 against the paper's 0.015, recomputed on a fine grid."""
    phi = np.linspace(0.0, math.pi / 2, 200_001)
    exact = np.abs(np.sin(phi)) + np.abs(np.cos(phi))
    error = 1.0 + np.abs(np.sin(2 * phi)) / (1 + math.sqrt(2)) - exact
    assert np.max(np.abs(error)) == pytest.approx(0.0178, abs=5e-5)
    assert np.max(np.abs(error / exact)) == pytest.approx(0.0148, abs=5e-5)
    assert round(float(np.max(np.abs(error / exact))), 3) == 0.015


def test_a_gallery_study_as_written_lists_them_and_an_override_does_not(tmp_path):
    study = REPO / "studies" / "moment_characteristic.yaml"
    run = aerostab.run_study(study, out=tmp_path / "as-written")
    (entry,) = run.summary["differences_from_paper"]
    assert entry["paper"] == 0.015
    assert entry["ours"] == run.summary["approx_max_error"]
    assert "relative" in entry["reason"]
    other = aerostab.run_study(study, out=tmp_path / "overridden", overrides=["moment.k_s=[1, 2]"])
    assert "differences_from_paper" not in other.summary


def test_a_value_the_summary_lacks_is_null_not_a_crash():
    (entry,) = differences("moment-characteristic", {})
    assert entry["ours"] is None and entry["paper"] == 0.015


def test_the_paper_s_0_13_m_per_kg_is_bound_22_with_c0_2():
    """The reason given for (22)'s 0.114 against the paper's 0.13: with c0 = 2 the bound rounds to 0.13."""
    from aerostab.analytic.design import required_design_parameter_rayleigh
    from aerostab.study.build import circular_flow

    q = float(circular_flow("gost4401-81", [380.0])["dynamic_pressure_Pa"][0])
    args = (math.radians(0.05), 0.95, math.radians(20.0), 0.0)
    ours = float(required_design_parameter_rayleigh(*args, 2.2, q))
    assert ours == pytest.approx(0.114, abs=5e-4)
    assert round(float(required_design_parameter_rayleigh(*args, 2.0, q)), 2) == 0.13
