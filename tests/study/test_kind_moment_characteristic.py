"""Kind ``moment_characteristic`` end to end: curves and fitted coefficients against numpy from
docs/models.md#torques."""

import json
import math

import numpy as np
import pytest
from study_issues import study_issues as _issues

import aerostab
from aerostab.results import read_table

STUDY = {
    "name": "test-moment",
    "kind": "moment_characteristic",
    "moment": {"k_s": [1, 2.5], "alpha_points": 37},
}


def _spatial(alpha, phi, k_s):  # paper eq. (1) divided by |m0| (m0 < 0)
    return -(np.abs(np.cos(alpha)) + k_s * np.sin(alpha) * (np.abs(np.sin(phi)) + np.abs(np.cos(phi)))) * np.sin(alpha)


def _least_squares_sin(shape):
    """Coefficient of sin α fitted to shape(α) on [0, π] by numpy least squares on a dense grid."""
    alpha = np.linspace(0.0, np.pi, 200_001)
    coefficient, *_ = np.linalg.lstsq(np.sin(alpha)[:, None], shape(alpha), rcond=None)
    return float(coefficient[0])


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("moment") / "out")


def test_files_and_summary_keys(run):
    assert sorted(p.name for p in run.out_dir.iterdir()) == [
        "moment_characteristic.csv",
        "moment_characteristic.png",
        "moment_coefficients.csv",
        "provenance.json",
        "study.yaml",
        "summary.json",
    ]
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert summary["kind"] == "moment_characteristic" and summary["name"] == "test-moment"
    assert set(summary["a_nk"]) == set(summary["m_nk"]) == {"1", "2.5"}
    assert all(isinstance(value, float) for value in [*summary["a_nk"].values(), *summary["m_nk"].values()])
    assert isinstance(summary["approx_max_error"], float)
    assert (run.out_dir / "moment_characteristic.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("k_s", [1.0, 2.5])
def test_fitted_coefficients_match_least_squares(run, k_s):
    averaged = lambda a: (np.abs(np.cos(a)) + k_s * 4 / np.pi * np.sin(a)) * np.sin(a)  # noqa: E731 - (2)/m0
    resonant = lambda a: (np.abs(np.cos(a)) + k_s * np.sin(a)) * np.sin(a)  # noqa: E731 - (5)/m0
    key = f"{k_s:g}"
    assert run.summary["a_nk"][key] == pytest.approx(_least_squares_sin(averaged), rel=1e-6)
    assert run.summary["m_nk"][key] == pytest.approx(_least_squares_sin(resonant), rel=1e-6)
    # closed forms from ∫|cos α| sin²α = 2/3, ∫ sin³α = 4/3 on [0, π]
    assert run.summary["a_nk"][key] == pytest.approx(4 / (3 * np.pi) + 32 * k_s / (3 * np.pi**2), rel=1e-12)
    assert run.summary["m_nk"][key] == pytest.approx(4 / (3 * np.pi) + 8 * k_s / (3 * np.pi), rel=1e-12)


def test_curves_match_the_spec_formulas(run):
    table = read_table(run.out_dir / "moment_characteristic.csv")
    assert list(table) == [
        "k_s",
        "alpha_deg",
        "moment_eq1_phi0",
        "moment_eq1_phi45",
        "moment_eq2",
        "moment_eq3",
        "moment_eq5",
        "moment_eq7",
    ]
    for k_s in (1.0, 2.5):
        rows = table["k_s"] == k_s
        alpha = np.deg2rad(table["alpha_deg"][rows])
        np.testing.assert_allclose(table["alpha_deg"][rows], np.linspace(0, 180, 37), atol=1e-9)
        a_nk, m_nk = run.summary["a_nk"][f"{k_s:g}"], run.summary["m_nk"][f"{k_s:g}"]
        expected = {
            "moment_eq1_phi0": _spatial(alpha, 0.0, k_s),
            "moment_eq1_phi45": _spatial(alpha, np.pi / 4, k_s),
            "moment_eq2": -(np.abs(np.cos(alpha)) + k_s * 4 / np.pi * np.sin(alpha)) * np.sin(alpha),
            "moment_eq3": -a_nk * np.sin(alpha),
            "moment_eq5": -(np.abs(np.cos(alpha)) + k_s * np.sin(alpha)) * np.sin(alpha),
            "moment_eq7": -m_nk * np.sin(alpha),
        }
        for column, values in expected.items():
            np.testing.assert_allclose(table[column][rows], values, rtol=1e-10, atol=1e-11, err_msg=column)
        # the averaged curve lies between the extremes in φ
        assert np.all(table["moment_eq1_phi45"][rows] <= table["moment_eq2"][rows] + 1e-12)
        assert np.all(table["moment_eq2"][rows] <= table["moment_eq1_phi0"][rows] + 1e-12)


def test_approximation_error_matches_a_dense_grid(run):
    phi = np.linspace(0.0, np.pi / 2, 2_000_001)
    error = np.abs(np.abs(np.sin(phi)) + np.abs(np.cos(phi)) - (1 + np.abs(np.sin(2 * phi)) / (1 + math.sqrt(2))))
    assert run.summary["approx_max_error"] == pytest.approx(error.max(), rel=1e-9)
    assert run.summary["approx_max_error_phi_deg"] == pytest.approx(np.degrees(phi[np.argmax(error)]), abs=1e-3)


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"moment": {"k_s": [0, 3]}}, "moment.k_s[0]: must be greater than 0 and at most 100, got 0"),
        ({"moment": {"k_s": [3, 3.0]}}, "moment.k_s[1]: repeats an earlier k_s, got 3"),
        ({"moment": {"k_s": []}}, "moment.k_s: must list at least one k_s, got []"),
        ({"moment": {"k_s": ["3"]}}, "moment.k_s[0]: must be a number, got '3'"),
        ({"moment": {"alpha_points": 2}}, "moment.alpha_points: must be between 3 and 100001, got 2"),
        ({"moment": {"ks": [1]}}, "moment.ks: unknown key (did you mean 'k_s'?); allowed keys: k_s, alpha_points"),
    ],
)
def test_bad_moment_section(change, expected):
    assert _issues({**STUDY, **change}) == [expected]


def test_sections_the_kind_does_not_take_and_several_cases():
    (issue,) = _issues({**STUDY, "orbit": {"altitude_km": 300}})
    assert issue.startswith("orbit: the moment_characteristic kind does not take this section")
    assert "allowed keys: name, kind, description, confirm_large_run, moment, cases, sweep" in issue
    assert _issues({**STUDY, "sweep": {"moment.alpha_points": [19, 37]}}) == [
        "cases: the moment_characteristic kind runs one case (list the k_s values in moment.k_s instead), got 2 cases"
    ]
