"""A settings dataclass filled from the section of the same field names (aerostab.study.kinds.values)."""

import dataclasses

import pytest

from aerostab.design.bounded import MinimiserSettings
from aerostab.design.optimiser import OptimiserSettings
from aerostab.study.kinds.bdot_synthesis import SynthesisOptimiserSection
from aerostab.study.kinds.design_sections import OptimiserSection
from aerostab.study.kinds.values import settings_from_section


@dataclasses.dataclass(frozen=True)
class _Settings:
    a: int = 1
    b: float = 2.0
    c: str = "default"


class _Section:  # what a pydantic section offers: attributes, some not settings
    a = 10
    b = 20.0
    unrelated = "ignored"


def test_fields_from_the_section_the_rest_from_the_arguments_or_the_defaults():
    assert settings_from_section(_Settings, _Section()) == _Settings(a=10, b=20.0, c="default")
    assert settings_from_section(_Settings, _Section(), b=3.5, c="given") == _Settings(a=10, b=3.5, c="given")


@pytest.mark.parametrize(
    ("settings_class", "section_class"),
    [(OptimiserSettings, OptimiserSection), (MinimiserSettings, SynthesisOptimiserSection)],
)
def test_every_optimiser_setting_is_an_option_of_its_section(settings_class, section_class):
    """A field the section lacks would silently keep its default: the sections must name them all."""
    section = section_class()
    names = [field.name for field in dataclasses.fields(settings_class)]
    assert all(hasattr(section, name) for name in names), [n for n in names if not hasattr(section, n)]
    settings = settings_from_section(settings_class, section)
    assert all(getattr(settings, name) == getattr(section, name) for name in names)
