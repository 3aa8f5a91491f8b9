"""The automatic case labels of a sweep: names and units, not dotted keys; messages keep the keys."""

import pytest

from aerostab.study import StudyError, load_study
from aerostab.study.cases import expand_cases, sweep_label_part


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("initial.rates.three_sigma_deg_s.x", 0.5, "3σ_ωx = 0.5 °/s"),
        ("design.requirement.alpha_star_deg", 20, "α* = 20°"),
        ("orbit.altitude_km", 380, "H = 380 km"),
        ("simulation.horizon_s", 5400, "horizon = 5400 s"),
        ("control.bdot.dt_measure_s", 0.5, "Δm = 0.5 s"),
        ("initial.rates.magnitude_deg_s", 40, "ω0 = 40 °/s"),
        ("moment.alpha_points", 19, "moment.alpha_points = 19"),  # no name: the key, no unit
        ("magnetometer.bias_nT.x", 5, "magnetometer.bias_nT.x = 5 nT"),  # no name: the key, its unit
        ("environment.atmosphere", "us1976", "atmosphere = us1976"),  # a string: no unit
        ("orbit.decay", True, "orbit.decay = true"),
    ],
)
def test_sweep_label_part(key, value, expected):
    assert sweep_label_part(key, value) == expected


def test_labels_of_a_sweep():
    specs, issues = expand_cases(sweep={"initial.rates.deg_s.x": [0.5], "initial.rates.roll_deg_s": [1.0, 2.0]})
    assert not issues
    assert [spec.label for spec in specs] == ["ω_x0 = 0.5 °/s, ω_x = 1 °/s", "ω_x0 = 0.5 °/s, ω_x = 2 °/s"]
    assert [spec.origin for spec in specs] == [
        "sweep (initial.rates.deg_s.x=0.5, initial.rates.roll_deg_s=1)",
        "sweep (initial.rates.deg_s.x=0.5, initial.rates.roll_deg_s=2)",
    ]


def test_messages_name_the_keys(base_study):
    base_study["cases"] = [{"label": "low"}]
    base_study["sweep"] = {"initial.alpha0_deg": [10, 190]}
    with pytest.raises(StudyError) as error:
        load_study(base_study)
    assert error.value.issues == [
        "cases[0] (low, initial.alpha0_deg=190): initial.alpha0_deg: must be between 0 and 180, got 190"
    ]
    base_study["sweep"] = {"initial.alpha0_deg": [10, 20]}
    assert [case.label for case in load_study(base_study).cases] == ["low, α0 = 10°", "low, α0 = 20°"]
