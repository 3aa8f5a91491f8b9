"""Every class of bad input gives `dotted.key: what is wrong, got VALUE` with the allowed range."""

import pytest

from aerostab.study import KINDS, StudyError, load_study


def issues_of(study, overrides=()):
    with pytest.raises(StudyError) as error:
        load_study(study, overrides)
    for issue in error.value.issues:  # our words, never pydantic's
        assert "Input should" not in issue and "validation error" not in issue and "pydantic" not in issue
    return error.value.issues


def test_altitude_out_of_range(base_study):
    base_study["orbit"]["altitude_km"] = -5
    assert issues_of(base_study) == ["orbit.altitude_km: must be between 100 and 1200, got -5"]


def test_altitude_outside_the_atmosphere_table(base_study):
    base_study["environment"] = {"atmosphere": "us1976"}
    base_study["orbit"]["altitude_km"] = 1100
    (issue,) = issues_of(base_study)
    assert issue.startswith("orbit.altitude_km: must be between 100 and 1000 for atmosphere 'us1976'")
    assert issue.endswith("got 1100")


def test_altitude_inside_us1976_is_fine(base_study):
    base_study["environment"] = {"atmosphere": "us1976"}
    base_study["orbit"]["altitude_km"] = 990
    assert load_study(base_study).first.orbit.altitude_km == 990.0


def test_unknown_key_lists_allowed_keys(base_study):
    base_study["orbit"]["altitud_km"] = 330
    (issue,) = issues_of(base_study)
    assert issue.startswith("orbit.altitud_km: unknown key (did you mean 'altitude_km'?)")
    assert "allowed keys: altitude_km, inclination_deg, raan_deg, decay, mu_m3_s2, earth_radius_km" in issue


def test_unknown_top_level_key_and_section(base_study):
    base_study["sweeps"] = {}
    base_study["orbit"]["nested"] = {"a": 1}
    top, nested = sorted(issues_of(base_study), key=lambda issue: not issue.startswith("sweeps"))
    assert top.startswith("sweeps: unknown key (did you mean 'sweep'?); allowed keys: name, kind,")
    assert top.endswith("cases, sweep")
    assert nested.startswith("orbit.nested: unknown key; allowed keys: altitude_km")


def test_unknown_key_in_a_rate_law(base_study):
    base_study["initial"]["rates"]["three_sigma_deg_s"] = {"x": 1}
    (issue,) = issues_of(base_study)
    assert issue == "initial.rates.three_sigma_deg_s: unknown key; allowed keys: law, frame, deg_s"


def test_negative_inertia(base_study):
    base_study["spacecraft"]["inertia_kg_m2"] = [-0.001, 0.012, 0.012]
    (issue,) = issues_of(base_study)
    assert issue.startswith("spacecraft.inertia_kg_m2: principal moments must be positive")
    assert "-0.001" in issue


def test_inertia_violating_triangle_inequality(base_study):
    base_study["spacecraft"]["inertia_kg_m2"] = [0.001, 0.002, 0.012]
    (issue,) = issues_of(base_study)
    assert issue.startswith("spacecraft.inertia_kg_m2: violates the triangle inequality J1 + J2 >= J3")


def test_inertia_of_wrong_shape(base_study):
    base_study["spacecraft"]["inertia_kg_m2"] = [0.001, 0.002]
    (issue,) = issues_of(base_study)
    assert (
        issue
        == "spacecraft.inertia_kg_m2: must be [Jx, Jy, Jz] or a 3x3 matrix of numbers in kg·m², got [0.001, 0.002]"
    )


def test_cp_offset_outside_the_box(base_study):
    base_study["spacecraft"]["cp_offset_m"] = 0.2
    (issue,) = issues_of(base_study)
    assert issue.startswith("spacecraft.cp_offset_m: must be between -0.15 and 0.15 m")


def test_missing_values_without_preset(base_study):
    base_study["spacecraft"] = {"mass_kg": 2.0}
    issues = issues_of(base_study)
    assert [issue.split(":")[0] for issue in issues] == [
        "spacecraft.size_m",
        "spacecraft.inertia_kg_m2",
        "spacecraft.cp_offset_m",
    ]
    assert "required when no preset is given" in issues[0]


@pytest.mark.parametrize(
    ("section", "key", "value", "expected"),
    [
        ("orbit", "altitude_km", "330", "orbit.altitude_km: must be a number (between 100 and 1200), got '330'"),
        ("orbit", "decay", 1, "orbit.decay: must be true or false, got 1"),
        ("orbit", "inclination_deg", [51.6], "orbit.inclination_deg: must be a number (between 0 and 180), got [51.6]"),
        ("simulation", "horizon_s", 0, "simulation.horizon_s: must be greater than 0 and at most 31557600, got 0"),
        (
            "simulation",
            "step_s",
            float("nan"),
            "simulation.step_s: must be a finite number (between 0.0001 and 600), got nan",
        ),
        (
            "montecarlo",
            "realisations",
            1.5,
            "montecarlo.realisations: must be an integer (between 1 and 1000000000), got 1.5",
        ),
        ("montecarlo", "seed", -1, "montecarlo.seed: must be between 0 and 9223372036854775807, got -1"),
        (
            "environment",
            "torques",
            ["aero"],
            "environment.torques[0]: must be one of 'aerodynamic', 'gravity_gradient', 'aerodynamic_averaged', "
            "'hysteresis_rods', 'residual_dipole', got 'aero'",
        ),
        ("environment", "torques", "aerodynamic", "environment.torques: must be a list, got 'aerodynamic'"),
        (
            "environment",
            "atmosphere",
            "msis",
            "environment.atmosphere: must be one of 'gost4401-81', 'us1976', got 'msis'",
        ),
        ("spacecraft", "preset", "qb50", "spacecraft.preset: must be one of 'samsat-qb50', 'samsat-218d', got 'qb50'"),
        (
            "spacecraft",
            "size_m",
            [0.3, -0.1, 0.1],
            "spacecraft.size_m: must be a list of three lengths [l, b, b] between 0.01 and 100 m, got [0.3, -0.1, 0.1]",
        ),
        ("initial", "rates", 5, "initial.rates: must be a mapping, got 5"),
    ],
)
def test_wrong_types_and_ranges(base_study, section, key, value, expected):
    base_study.setdefault(section, {})[key] = value
    assert issues_of(base_study) == [expected]


def test_section_of_wrong_type(base_study):
    base_study["orbit"] = 330
    assert issues_of(base_study) == ["orbit: must be a mapping, got 330"]


def test_bad_rate_law(base_study):
    base_study["initial"]["rates"]["law"] = "gauss"
    assert issues_of(base_study) == [
        "initial.rates.law: must be one of 'normal', 'rayleigh', 'uniform', 'fixed', 'tumbling', got 'gauss'"
    ]


def test_missing_rate_law(base_study):
    del base_study["initial"]["rates"]["law"]
    assert issues_of(base_study) == ["initial.rates.law: required key is missing"]


def test_random_law_is_not_for_trajectory(base_study):
    base_study["initial"]["rates"] = {"law": "normal", "three_sigma_deg_s": {"x": 0.5, "y": 2.5, "z": 2.5}}
    assert issues_of(base_study) == [
        "initial.rates.law: the trajectory kind needs 'fixed' (random tip-offs are for alpha_max_cdf), got 'normal'"
    ]


def test_exponential_atmosphere_errors(base_study):
    base_study["environment"] = {"atmosphere": {"model": "exponential", "rho0_kg_m3": -1e-11, "h0_km": 330}}
    assert issues_of(base_study) == [
        "environment.atmosphere.rho0_kg_m3: must be greater than 0 and at most 1.3, got -1e-11",
        "environment.atmosphere.scale_height_km: required key is missing",
    ]


def test_atmosphere_of_wrong_type(base_study):
    base_study["environment"] = {"atmosphere": 5}
    (issue,) = issues_of(base_study)
    assert issue.startswith("environment.atmosphere: must be a table name ('gost4401-81', 'us1976') or a mapping")


def test_repeated_torque(base_study):
    base_study["environment"] = {"torques": ["aerodynamic", "aerodynamic"]}
    (issue,) = issues_of(base_study)
    assert issue.startswith("environment.torques: must not name a torque twice")


def test_unknown_kind_lists_kinds(base_study):
    base_study["kind"] = "alpha_max_cfd"
    base_study["orbit"]["altitude_km"] = -5  # the common sections are still checked
    issues = issues_of(base_study)
    assert issues[0] == f"kind: unknown study kind; allowed: {', '.join(KINDS)}, got 'alpha_max_cfd'"
    assert "orbit.altitude_km: must be between 100 and 1200, got -5" in issues


def test_missing_required_keys():
    issues = issues_of({"kind": "trajectory"})
    assert "name: required key is missing" in issues
    assert "spacecraft: required key is missing" in issues
    assert "orbit: required key is missing" in issues


def test_bad_name(base_study):
    base_study["name"] = "../escape"
    (issue,) = issues_of(base_study)
    assert issue.startswith("name: must be usable as a folder name") and issue.endswith("got '../escape'")


def test_step_longer_than_horizon(base_study):
    base_study["simulation"] = {"horizon_s": 10, "step_s": 20, "output_step_s": 1}
    assert issues_of(base_study) == ["simulation.step_s: must be at most horizon_s = 10, got 20"]


def test_all_errors_collected_at_once(base_study):
    base_study["orbit"]["altitude_km"] = -5
    base_study["orbit"]["typo"] = 1
    base_study["initial"]["alpha0_deg"] = 200
    base_study["spacecraft"]["inertia_kg_m2"] = [0.001, 0.002, 0.012]
    base_study["simulation"]["step_s"] = "fast"
    issues = issues_of(base_study)
    assert [issue.split(":")[0] for issue in issues] == [
        "orbit.altitude_km",
        "orbit.typo",
        "initial.alpha0_deg",
        "simulation.step_s",
        "spacecraft.inertia_kg_m2",
    ]


def test_study_must_be_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    assert issues_of(path) == [f"{path}: must be a mapping of sections (name, kind, ...), got [1, 2]"]


def test_missing_file(tmp_path):
    with pytest.raises(StudyError, match="no such study file"):
        load_study(tmp_path / "nothing.yaml")
