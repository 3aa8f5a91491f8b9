"""Spacecraft geometry, presets and validation (docs/models.md#spacecraft-and-frames)."""

import numpy as np
import pytest

from aerostab import PRESETS, Spacecraft, SpacecraftError, spacecraft_from_preset, validate_spacecraft

GOOD = dict(size_m=(0.3, 0.1, 0.1), mass_kg=2.0, inertia_kg_m2=(0.0033, 0.012, 0.012), cp_offset_m=0.055)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_build_and_derived_quantities(name):
    sc = spacecraft_from_preset(name)
    assert float(sc.reference_area_m2) == pytest.approx(0.01)  # S = b²
    assert float(sc.side_ratio) == pytest.approx(3.0)  # k_s = l/b for a 3U
    np.testing.assert_allclose(sc.face_areas_m2, [0.01, 0.03, 0.03])
    Jx, Jn = {"samsat-qb50": (0.0033, 0.012), "samsat-218d": (0.005, 0.025)}[name]
    dx = {"samsat-qb50": 0.055, "samsat-218d": 0.05}[name]
    np.testing.assert_allclose(sc.inertia_kg_m2, np.diag([Jx, Jn, Jn]))
    assert float(sc.transverse_inertia_kg_m2) == pytest.approx(Jn)
    assert float(sc.cp_offset_m) == pytest.approx(dx)
    assert float(sc.relative_margin) == pytest.approx(dx / 0.3)
    assert float(sc.design_parameter_m_per_kg) == pytest.approx(dx * 0.3 * 0.1 / Jn)  # d = Δx l b / J_n
    assert float(sc.drag_coefficient) == pytest.approx(2.2)


def test_preset_override_and_unknown_preset():
    sc = spacecraft_from_preset("samsat-qb50", cp_offset_m=0.02, mass_kg=None)
    assert float(sc.cp_offset_m) == 0.02 and float(sc.mass_kg) == 2.0
    with pytest.raises(SpacecraftError) as info:
        spacecraft_from_preset("samsat-1u")
    assert info.value.field == "preset"
    with pytest.raises(SpacecraftError) as info:  # an override is validated too
        spacecraft_from_preset("samsat-qb50", cp_offset_m=0.2)
    assert info.value.field == "cp_offset_m"


def test_full_tensor_accepted():
    inertia = np.array([[0.0033, 1e-4, 0.0], [1e-4, 0.012, 2e-4], [0.0, 2e-4, 0.012]])
    sc = validate_spacecraft(Spacecraft(**{**GOOD, "inertia_kg_m2": inertia}))
    np.testing.assert_allclose(sc.inertia_kg_m2, inertia)
    # the triangle inequality J1 + J2 = J3 (a thin plate) is the physical limit, still accepted
    validate_spacecraft(Spacecraft(**{**GOOD, "inertia_kg_m2": (0.01, 0.02, 0.03)}))


@pytest.mark.parametrize(
    "change, field, words",
    [
        ({"inertia_kg_m2": (-0.0033, 0.012, 0.012)}, "inertia_kg_m2", "positive"),
        ({"inertia_kg_m2": (0.0, 0.012, 0.012)}, "inertia_kg_m2", "positive"),
        ({"inertia_kg_m2": (0.001, 0.002, 0.01)}, "inertia_kg_m2", "triangle"),
        ({"inertia_kg_m2": [[0.0033, 1e-3, 0], [0, 0.012, 0], [0, 0, 0.012]]}, "inertia_kg_m2", "symmetric"),
        ({"inertia_kg_m2": (np.nan, 0.012, 0.012)}, "inertia_kg_m2", "finite"),
        ({"cp_offset_m": 0.16}, "cp_offset_m", "inside the box"),
        ({"cp_offset_m": -0.2}, "cp_offset_m", "inside the box"),
        ({"mass_kg": -2.0}, "mass_kg", "positive"),
        ({"size_m": (0.3, 0.0, 0.1)}, "size_m", "positive"),
        ({"drag_coefficient": 0.0}, "drag_coefficient", "positive"),
    ],
)
def test_validation_names_the_field(change, field, words):
    with pytest.raises(SpacecraftError) as info:
        validate_spacecraft(Spacecraft(**{**GOOD, **change}))
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}:")
    assert words in str(info.value)


def test_with_values_keeps_other_fields():
    sc = spacecraft_from_preset("samsat-qb50")
    changed = sc.with_values(cp_offset_m=0.03)
    assert float(changed.cp_offset_m) == 0.03
    np.testing.assert_array_equal(changed.inertia_kg_m2, sc.inertia_kg_m2)
    assert float(sc.cp_offset_m) == 0.055  # the original is untouched
