"""cases: and sweep: expansion, labels, the resolved study written back."""

import pytest

from aerostab.study import StudyError, load_study


def test_cases_nested_and_dotted(base_study):
    base_study["cases"] = [
        {"label": "low", "orbit.altitude_km": 300},
        {"label": "tilted", "orbit": {"altitude_km": 400}, "initial": {"alpha0_deg": 30}},
    ]
    study = load_study(base_study)
    assert [case.label for case in study.cases] == ["low", "tilted"]
    assert [case.study.orbit.altitude_km for case in study.cases] == [300.0, 400.0]
    assert [case.study.initial.alpha0_deg for case in study.cases] == [15.0, 30.0]
    assert study.cases[1].study.initial.rates.deg_s.y == 0.8  # deep merge keeps the rest


def test_sweep_is_a_cartesian_product(base_study):
    base_study["sweep"] = {"initial.rates.deg_s.x": [0.5, 1.5], "orbit": {"altitude_km": [300, 350, 400]}}
    study = load_study(base_study)
    assert len(study.cases) == 6
    assert study.cases[0].label == "ω_x0 = 0.5 °/s, H = 300 km"
    assert study.cases[-1].label == "ω_x0 = 1.5 °/s, H = 400 km"
    pairs = {(c.study.initial.rates.deg_s.x, c.study.orbit.altitude_km) for c in study.cases}
    assert pairs == {(x, h) for x in (0.5, 1.5) for h in (300.0, 350.0, 400.0)}


def test_single_key_sweep_label(base_study):
    base_study["sweep"] = {"initial.rates.deg_s.x": [0.5]}
    assert load_study(base_study).cases[0].label == "ω_x0 = 0.5 °/s"


def test_cases_times_sweep(base_study):
    base_study["cases"] = [{"label": "qb50"}, {"label": "218d", "spacecraft": {"preset": "samsat-218d"}}]
    base_study["sweep"] = {"initial.alpha0_deg": [5, 10]}
    study = load_study(base_study)
    assert [c.label for c in study.cases] == [
        "qb50, α0 = 5°",
        "qb50, α0 = 10°",
        "218d, α0 = 5°",
        "218d, α0 = 10°",
    ]
    assert study.cases[3].study.spacecraft.inertia_kg_m2 == [0.005, 0.025, 0.025]
    assert study.cases[3].study.initial.alpha0_deg == 10.0


def test_resolved_mapping_reloads_to_the_same_cases(base_study):
    base_study["cases"] = [
        {"label": "a"},
        {"label": "b", "spacecraft": {"preset": "samsat-218d"}, "initial.rates": {"law": "fixed", "frame": "inertial"}},
    ]
    base_study["sweep"] = {"orbit.altitude_km": [300, 400]}
    study = load_study(base_study)
    again = load_study(study.resolved_mapping())
    assert [c.label for c in again.cases] == [c.label for c in study.cases]
    for first, second in zip(study.cases, again.cases, strict=True):
        assert first.study == second.study
    assert study.resolved_mapping()["cases"][0] == {"label": "a, H = 300 km"}


def test_case_error_is_prefixed_and_shared_errors_reported_once(base_study):
    base_study["orbit"]["inclination_deg"] = 200  # wrong in every case
    base_study["cases"] = [
        {"label": "ok"},
        {"label": "ok2"},
        {"label": "too-high", "orbit.altitude_km": 1300},
    ]
    with pytest.raises(StudyError) as error:
        load_study(base_study)
    assert error.value.issues == [
        "orbit.inclination_deg: must be between 0 and 180, got 200",
        "cases[2] (too-high): orbit.altitude_km: must be between 100 and 1200, got 1300",
    ]


def test_sweep_error_is_prefixed(base_study):
    base_study["sweep"] = {"initial.alpha0_deg": [10, 190]}
    with pytest.raises(StudyError) as error:
        load_study(base_study)
    assert error.value.issues == [
        "sweep (initial.alpha0_deg=190): initial.alpha0_deg: must be between 0 and 180, got 190"
    ]


def test_base_may_be_incomplete_when_every_case_completes_it(base_study):
    del base_study["orbit"]
    base_study["sweep"] = {"orbit.altitude_km": [300, 400]}
    assert len(load_study(base_study).cases) == 2


@pytest.mark.parametrize(
    ("cases", "sweep", "expected"),
    [
        ([], None, "cases: must be a non-empty list"),
        ({"label": "a"}, None, "cases: must be a non-empty list"),
        ([{"orbit.altitude_km": 300}], None, "cases[0].label: required key is missing"),
        ([{"label": "a"}, {"label": "a"}], None, "cases[1].label: repeats the label of cases[0], got 'a'"),
        ([{"label": 3}], None, "cases[0].label: must be a non-empty string, got 3"),
        ([{"label": "a", "kind": "x"}], None, "cases[0] (a): kind: cannot be set by a case"),
        (None, {"orbit.altitude_km": 300}, "sweep.orbit.altitude_km: must be a non-empty list of values, got 300"),
        (None, {"orbit.altitude_km": []}, "sweep.orbit.altitude_km: must be a non-empty list of values, got []"),
        (None, [1, 2], "sweep: must be a mapping of dotted keys to lists of values"),
        (None, {"name": ["a", "b"]}, "sweep.name: cannot be swept"),
    ],
)
def test_malformed_cases_and_sweep(base_study, cases, sweep, expected):
    if cases is not None:
        base_study["cases"] = cases
    if sweep is not None:
        base_study["sweep"] = sweep
    with pytest.raises(StudyError) as error:
        load_study(base_study)
    assert any(issue.startswith(expected) for issue in error.value.issues), error.value.issues
