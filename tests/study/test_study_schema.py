"""Schema defaults, resolution of presets, strict types, units in key names."""

import numpy as np
import pytest

from aerostab.spacecraft import PRESETS
from aerostab.study import load_study
from aerostab.study.schema import (
    COMMON_SECTIONS,
    EnvironmentSection,
    InitialSection,
    MonteCarloSection,
    OrbitSection,
    SimulationSection,
    unit_of_key,
)


def test_section_defaults():
    orbit = OrbitSection(altitude_km=330)
    assert (orbit.inclination_deg, orbit.raan_deg, orbit.decay) == (51.6, 0.0, False)
    assert orbit.mu_m3_s2 == 3.986004418e14 and orbit.earth_radius_km == 6371.0
    environment = EnvironmentSection()
    assert environment.atmosphere == "gost4401-81"
    assert environment.corotation is True  # docs/models.md#orbit-and-atmosphere: co-rotating atmosphere by default
    assert environment.torques == ["aerodynamic", "gravity_gradient"]
    initial = InitialSection()
    assert initial.alpha0_deg == 0.0 and initial.plane_angle_deg == 0.0
    assert initial.rates.law == "fixed" and initial.rates.frame == "orbital"
    assert (initial.rates.deg_s.x, initial.rates.deg_s.y, initial.rates.deg_s.z) == (0.0, 0.0, 0.0)
    simulation = SimulationSection()
    assert (simulation.horizon_s, simulation.step_s, simulation.output_step_s) == (5400.0, 0.5, 1.0)
    assert simulation.locate_face_crossings is True
    montecarlo = MonteCarloSection()
    assert (montecarlo.realisations, montecarlo.seed) == (1000, 1)


def test_rate_law_defaults():
    normal = InitialSection.model_validate({"rates": {"law": "normal"}}).rates
    assert (normal.three_sigma_deg_s.x, normal.three_sigma_deg_s.y, normal.three_sigma_deg_s.z) == (0.5, 2.5, 2.5)
    rayleigh = InitialSection.model_validate({"rates": {"law": "rayleigh", "sigma_deg_s": 0.1}}).rates
    assert rayleigh.roll_deg_s == 0.0 and rayleigh.frame == "orbital"
    uniform = InitialSection.model_validate({"rates": {"law": "uniform", "max_deg_s": 1, "frame": "inertial"}}).rates
    assert uniform.max_deg_s == 1.0 and uniform.frame == "inertial"


def test_resolved_study_fills_defaults_and_preset(base_study):
    study = load_study(base_study)
    assert len(study.cases) == 1 and not study.has_cases
    case = study.first
    assert case.spacecraft.preset == "samsat-qb50"
    assert case.spacecraft.inertia_kg_m2 == list(PRESETS["samsat-qb50"]["inertia_kg_m2"])
    assert case.spacecraft.cp_offset_m == PRESETS["samsat-qb50"]["cp_offset_m"]
    resolved = study.resolved_mapping()
    assert list(resolved)[:2] == ["name", "kind"]
    assert set(COMMON_SECTIONS) <= set(resolved)
    assert resolved["spacecraft"]["mass_kg"] == 2.0
    assert resolved["simulation"]["step_s"] == 0.5
    assert "cases" not in resolved


def test_key_overrides_preset(base_study):
    base_study["spacecraft"].update(cp_offset_m=0.03, inertia_kg_m2=[[0.004, 0, 0], [0, 0.01, 0], [0, 0, 0.011]])
    spacecraft = load_study(base_study).first.spacecraft
    assert spacecraft.cp_offset_m == 0.03
    assert spacecraft.inertia_kg_m2[2][2] == 0.011
    assert spacecraft.size_m == [0.3, 0.1, 0.1]  # from the preset


def test_spacecraft_without_preset(base_study):
    base_study["spacecraft"] = {
        "size_m": [0.2, 0.1, 0.1],
        "mass_kg": 1.5,
        "inertia_kg_m2": [0.002, 0.006, 0.006],
        "cp_offset_m": 0.02,
    }
    spacecraft = load_study(base_study).first.spacecraft
    assert spacecraft.preset is None and spacecraft.drag_coefficient == 2.2


def test_exponential_atmosphere_and_empty_torques(base_study):
    base_study["environment"] = {
        "atmosphere": {"model": "exponential", "rho0_kg_m3": 1.0e-11, "h0_km": 330, "scale_height_km": 50},
        "torques": [],
    }
    environment = load_study(base_study).first.environment
    assert environment.atmosphere.rho0_kg_m3 == 1e-11
    assert environment.torques == []


def test_python_containers_accepted(base_study):
    import numpy as np

    base_study["spacecraft"]["size_m"] = (0.3, 0.1, 0.1)
    base_study["orbit"]["altitude_km"] = np.float64(340.0)
    case = load_study(base_study).first
    assert case.spacecraft.size_m == [0.3, 0.1, 0.1] and case.orbit.altitude_km == 340.0


@pytest.mark.parametrize(
    ("key", "unit"),
    [
        ("orbit.altitude_km", "km"),
        ("initial.alpha0_deg", "°"),
        ("initial.rates.three_sigma_deg_s.x", "°/s"),
        ("initial.rates.deg_s.y", "°/s"),
        ("simulation.horizon_s", "s"),
        ("spacecraft.inertia_kg_m2", "kg·m²"),
        ("environment.atmosphere.rho0_kg_m3", "kg/m³"),
        ("orbit.mu_m3_s2", "m³/s²"),
        ("spacecraft.cp_offset_m", "m"),
        ("montecarlo.seed", ""),
        ("moment.k_s", ""),
        ("decay.duration_days", "days"),
        ("decay.satellites[].area_m2", "m²"),
    ],
)
def test_unit_of_key(key, unit):
    assert unit_of_key(key) == unit


def test_a_kind_can_register_its_own_section(base_study, monkeypatch):
    from aerostab.study import KINDS, StudyError, StudyKind
    from aerostab.study.schema import Section, option

    class AnalyticSection(Section):
        """Analytic law to compare with."""

        law: str = option("rayleigh", description="Law.")
        alpha_star_deg: float = option(30.0, gt=0, le=180, description="Threshold.")

    class DummyKind(StudyKind):
        name = "dummy"
        description = "a test kind"
        sections = {"analytic": AnalyticSection}

    monkeypatch.setitem(KINDS, "dummy", DummyKind())
    base_study["kind"] = "dummy"
    assert load_study(base_study).first.analytic.alpha_star_deg == 30.0
    base_study["analytic"] = {"alpha_star_deg": 200, "extra": 1}
    with pytest.raises(StudyError) as error:
        load_study(base_study)
    assert error.value.issues == [
        "analytic.alpha_star_deg: must be greater than 0 and at most 180, got 200",
        "analytic.extra: unknown key; allowed keys: law, alpha_star_deg",
    ]
    base_study["kind"] = "trajectory"  # another kind does not know the section
    with pytest.raises(StudyError, match="analytic: unknown key"):
        load_study(base_study)


def test_a_range_holds_the_decimal_values_it_names():
    """min + k·step in float64 leaves 1-ulp artefacts (3 · 0.075 = 0.22499999999999998); the grid's values are
    the doubles nearest the decimals, each within rounding of min + k·step."""
    from fractions import Fraction

    from aerostab.study.schema import GridRange, grid_values

    values = grid_values(GridRange(min=0.0, max=0.3, step=0.075))
    assert values.tolist() == [0.0, 0.075, 0.15, 0.225, 0.3]
    assert 0.0 + 0.075 * 3 != 0.225  # the artefact the rounding removes
    triple = grid_values([0.1, 1.0, 0.1], triple=True)
    assert triple.tolist() == [float(Fraction(k, 10)) for k in range(1, 11)]
    wide = grid_values(GridRange(min=150.0, max=450.0, step=0.25))
    np.testing.assert_allclose(wide, 150.0 + 0.25 * np.arange(wide.size), rtol=1e-15, atol=0)
    assert np.all(np.diff(wide) > 0)
