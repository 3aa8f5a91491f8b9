"""--set parsing, dotted keys, merging, YAML reading."""

import pytest

from aerostab.study import StudyError, load_study
from aerostab.study.loader import apply_overrides, deep_merge, diff, expand_dotted, parse_override, parse_yaml


def test_parse_override_values_are_yaml():
    assert parse_override("orbit.altitude_km=380") == ("orbit.altitude_km", 380)
    assert parse_override("orbit.decay=true") == ("orbit.decay", True)
    assert parse_override("environment.torques=[aerodynamic]") == ("environment.torques", ["aerodynamic"])
    assert parse_override("initial.rates.deg_s={x: 1, y: 2}") == ("initial.rates.deg_s", {"x": 1, "y": 2})
    assert parse_override("environment.atmosphere.rho0_kg_m3=1e-11")[1] == pytest.approx(1e-11)
    assert parse_override("description=a=b") == ("description", "a=b")


@pytest.mark.parametrize("text", ["orbit.altitude_km", "=3", "orbit..x=1", "orbit.altitude_km=[1,"])
def test_parse_override_rejects_malformed(text):
    with pytest.raises(StudyError) as error:
        parse_override(text)
    assert error.value.issues[0].startswith(f"--set {text}")


def test_yaml_scientific_notation_is_a_number():
    assert parse_yaml("rho: 1e-11\nx: 2.5E3\ny: -1e+2\n") == {"rho": 1e-11, "x": 2500.0, "y": -100.0}


def test_yaml_duplicate_key_is_an_error():
    with pytest.raises(StudyError, match="duplicate key 'a'"):
        parse_yaml("a: 1\nb: 2\na: 3\n", "f.yaml")


def test_yaml_syntax_error_names_line():
    with pytest.raises(StudyError, match=r"f.yaml: not valid YAML: .*\(line 3, column 1\)"):
        parse_yaml("a: 1\nb: [1, 2\n", "f.yaml")


def test_expand_dotted_and_deep_merge():
    overrides = expand_dotted({"orbit.altitude_km": 380, "initial": {"alpha0_deg": 5}, "initial.rates.deg_s.x": 1})
    assert overrides == {"orbit": {"altitude_km": 380}, "initial": {"alpha0_deg": 5, "rates": {"deg_s": {"x": 1}}}}
    base = {"orbit": {"altitude_km": 330, "decay": True}, "initial": {"rates": {"law": "fixed", "deg_s": {"y": 2}}}}
    merged = deep_merge(base, overrides)
    assert merged["orbit"] == {"altitude_km": 380, "decay": True}
    assert merged["initial"]["rates"] == {"law": "fixed", "deg_s": {"y": 2, "x": 1}}
    assert base["orbit"]["altitude_km"] == 330  # not mutated


def test_merge_replaces_mapping_when_law_changes():
    base = {"rates": {"law": "normal", "three_sigma_deg_s": {"x": 1}, "frame": "inertial"}}
    merged = deep_merge(base, {"rates": {"law": "fixed", "deg_s": {"x": 2}}})
    assert merged == {"rates": {"law": "fixed", "deg_s": {"x": 2}}}
    # and diff() is its inverse, also across such a switch
    assert deep_merge(base, diff(base, merged)) == merged
    other = {"rates": {"law": "normal", "three_sigma_deg_s": {"x": 3}, "frame": "inertial"}}
    assert diff(base, other) == {"rates": {"three_sigma_deg_s": {"x": 3}}}


def test_apply_overrides_creates_keys_and_sweeps():
    raw = {"name": "a", "orbit": {"altitude_km": 330}, "sweep": {"initial": {"alpha0_deg": [1, 2]}}}
    raw = apply_overrides(raw, ["orbit.altitude_km=380", "simulation.horizon_s=60", "sweep.orbit.decay=[true, false]"])
    assert raw["orbit"] == {"altitude_km": 380}
    assert raw["simulation"] == {"horizon_s": 60}
    assert raw["sweep"] == {"initial.alpha0_deg": [1, 2], "orbit.decay": [True, False]}


def test_set_overrides_the_file(base_study):
    study = load_study(base_study, ["orbit.altitude_km=380", "initial.rates.deg_s.x=0"])
    assert study.first.orbit.altitude_km == 380.0
    assert study.first.initial.rates.deg_s.x == 0.0
    assert study.overrides == ("orbit.altitude_km=380", "initial.rates.deg_s.x=0")


def test_set_with_typo_is_an_unknown_key(base_study):
    with pytest.raises(StudyError) as error:
        load_study(base_study, ["orbit.altitude=380"])
    assert error.value.issues[0].startswith("orbit.altitude: unknown key")
    assert "did you mean 'altitude_km'" in error.value.issues[0]


def test_set_value_of_wrong_type(base_study):
    with pytest.raises(StudyError) as error:
        load_study(base_study, ["simulation.horizon_s=long"])
    assert error.value.issues == [
        "simulation.horizon_s: must be a number (greater than 0 and at most 31557600), got 'long'"
    ]


def test_set_switches_rate_law(base_study):
    with pytest.raises(StudyError) as error:  # the mapping is replaced, so only the kind's check remains
        load_study(base_study, ["initial.rates.law=normal"])
    assert len(error.value.issues) == 1 and error.value.issues[0].startswith("initial.rates.law: the trajectory kind")
