"""The cases of a study: ``cases:`` (labelled partial overrides) × ``sweep:`` (cartesian product of dotted keys)."""

import dataclasses
import itertools
import math
from collections.abc import Mapping

from aerostab.study.errors import (
    format_value,
    join_issue,
)
from aerostab.study.merging import deep_merge, expand_dotted, flatten_sweep, nest
from aerostab.study.schema import unit_of_key

#: Top-level keys that a case or a sweep may not change.
FIXED_KEYS = ("name", "kind", "description", "cases", "sweep")

#: Most cases a study may have, counting every combination of ``cases`` × ``sweep``: each is
#: validated on its own, so a sweep of 6 keys × 10 values (10⁶ cases) would take hours before
#: anything ran; it is refused, with its count, before the combinations are formed.
MAX_CASES = 10_000

#: ``cases`` or ``sweep`` not given (``null`` is given, and wrong).
_ABSENT = object()


@dataclasses.dataclass
class CaseSpec:
    """One case before validation: its label, where it comes from, and its overrides."""

    label: str
    origin: str
    overrides: dict


def format_label_value(value) -> str:
    text = format_value(value, limit=60)
    return text[1:-1] if isinstance(value, str) else text


#: Names of the commonly swept keys in a sweep's automatic case labels (the paper's symbols where
#: it has one); the unit comes from the key's suffix (:func:`aerostab.study.schema.unit_of_key`).
#: A key not listed is named by itself.
SWEEP_NAMES = {
    "orbit.altitude_km": "H",
    "orbit.inclination_deg": "i",
    "orbit.raan_deg": "Ω",
    "spacecraft.cp_offset_m": "Δx",
    "spacecraft.mass_kg": "m",
    "spacecraft.drag_coefficient": "c0",
    "environment.atmosphere": "atmosphere",
    "environment.magnetic_field": "field model",
    "initial.alpha0_deg": "α0",
    "initial.rates.three_sigma_deg_s.x": "3σ_ωx",
    "initial.rates.three_sigma_deg_s.y": "3σ_ωy",
    "initial.rates.three_sigma_deg_s.z": "3σ_ωz",
    "initial.rates.sigma_deg_s": "σ",
    "initial.rates.max_deg_s": "α̇0max",
    "initial.rates.roll_deg_s": "ω_x",
    "initial.rates.deg_s.x": "ω_x0",
    "initial.rates.deg_s.y": "ω_y0",
    "initial.rates.deg_s.z": "ω_z0",
    "initial.rates.magnitude_deg_s": "ω0",
    "simulation.horizon_s": "horizon",
    "simulation.step_s": "step",
    "montecarlo.realisations": "n",
    "montecarlo.seed": "seed",
    "analytic.alpha_star_deg": "α*",
    "analytic.tumbling_threshold_deg": "tumbling threshold",
    "design.alpha_star_deg": "α*",
    "design.p_star": "p*",
    "design.alpha0_deg": "α0",
    "design.requirement.alpha_star_deg": "α*",
    "design.requirement.p_star": "p*",
    "design.requirement.horizon_s": "horizon",
    "control.bdot.dt_measure_s": "Δm",
    "control.bdot.dt_control_s": "Δctr",
    "control.bdot.dt_compute_s": "Δcomp",
    "control.bdot.dt_delay_s": "Δdelay",
    "control.bdot.gain": "B-dot gain",
    "control.bdot.max_current_A": "I_max",
    "detumbling.rate_threshold_deg_s": "rate threshold",
    "critical.reference_roll_rate_deg_s": "ω_x",
    "decay.duration_days": "duration",
    "decay.altitude0_km": "H0",
}


def sweep_label_part(key: str, value) -> str:
    """One key's part of a sweep's automatic case label: ``3σ_ωx = 0.5 °/s``, ``α* = 20°``, ``H = 380 km``.

    The name from :data:`SWEEP_NAMES` (the key itself where it has none), the value as in
    :func:`format_label_value`, and for a number the unit of the key's suffix (``°`` written close).
    """
    text = f"{SWEEP_NAMES.get(key, key)} = {format_label_value(value)}"
    unit = unit_of_key(key)
    if unit and isinstance(value, int | float) and not isinstance(value, bool):
        text += unit if unit == "°" else f" {unit}"
    return text


def _raw_label(keys, combination) -> str:
    return ", ".join(f"{key}={format_label_value(value)}" for key, value in zip(keys, combination, strict=True))


def _too_many_cases(where: str, how: str, count: int) -> str:
    return join_issue(
        where, f"{how} {count} cases, more than the {MAX_CASES} a study may have (each is validated and run on its own)"
    )


def expand_cases(cases=_ABSENT, sweep=_ABSENT) -> tuple[list[CaseSpec], list[str]]:
    """Cases × sweep combinations; ``[]`` when the study has neither. Also returns issues.

    ``cases`` or ``sweep`` left out: the study has none; given, they must be a non-empty list
    and a non-empty mapping (``null`` included is an issue). More than :data:`MAX_CASES` cases
    in all are refused before they are formed.
    """
    issues: list[str] = []
    case_specs: list[CaseSpec] = []
    n_cases = 1
    if cases is not _ABSENT:
        if not isinstance(cases, list) or not cases:
            issues.append(
                join_issue("cases", f"must be a non-empty list of cases (label + overrides), got {format_value(cases)}")
            )
        elif len(cases) > MAX_CASES:
            issues.append(_too_many_cases("cases", "has", len(cases)))
        else:
            n_cases = len(cases)
            labels: dict[str, int] = {}
            for index, item in enumerate(cases):
                where = f"cases[{index}]"
                if not isinstance(item, Mapping):
                    issues.append(
                        join_issue(where, f"must be a mapping with a label and overrides, got {format_value(item)}")
                    )
                    continue
                label = item.get("label")
                if label is None:
                    issues.append(join_issue(f"{where}.label", "required key is missing"))
                    continue
                if not isinstance(label, str) or not label.strip():
                    issues.append(
                        join_issue(f"{where}.label", f"must be a non-empty string, got {format_value(label)}")
                    )
                    continue
                if label in labels:
                    issues.append(
                        join_issue(f"{where}.label", f"repeats the label of cases[{labels[label]}], got {label!r}")
                    )
                    continue
                labels[label] = index
                overrides = {key: value for key, value in item.items() if key != "label"}
                bad = [key for key in overrides if str(key).split(".")[0] in FIXED_KEYS]
                for key in bad:
                    issues.append(f"{where} ({label}): {join_issue(key, 'cannot be set by a case')}")
                case_specs.append(CaseSpec(label, f"cases[{index}] ({label})", expand_dotted(overrides)))
    sweep_specs: list[CaseSpec] = []
    if sweep is not _ABSENT:
        if not isinstance(sweep, Mapping) or not sweep:
            issues.append(
                join_issue("sweep", f"must be a mapping of dotted keys to lists of values, got {format_value(sweep)}")
            )
        else:
            flat = flatten_sweep(sweep)
            good = True
            for key, values in flat.items():
                if key.split(".")[0] in FIXED_KEYS:
                    issues.append(join_issue(f"sweep.{key}", "cannot be swept"))
                    good = False
                elif not isinstance(values, list) or not values:
                    issues.append(
                        join_issue(f"sweep.{key}", f"must be a non-empty list of values, got {format_value(values)}")
                    )
                    good = False
            keys = list(flat)
            count = math.prod(len(flat[key]) for key in keys) if good else 0
            if count > MAX_CASES:
                sizes = " × ".join(str(len(flat[key])) for key in keys)
                issues.append(_too_many_cases("sweep", f"its {sizes} values make", count))
                good = False
            elif count * n_cases > MAX_CASES:
                how = f"its {count} combinations times the {n_cases} cases make"
                issues.append(_too_many_cases("sweep", how, count * n_cases))
                good = False
            if good:
                combinations = list(itertools.product(*(flat[key] for key in keys)))
                # the parts come in the keys' order, so the labels differ wherever the values' texts do
                labels = [
                    ", ".join(sweep_label_part(key, value) for key, value in zip(keys, combination, strict=True))
                    for combination in combinations
                ]
                raw = [_raw_label(keys, combination) for combination in combinations]
                for combination, label, where in zip(combinations, labels, raw, strict=True):
                    overrides: dict = {}
                    for key, value in zip(keys, combination, strict=True):
                        overrides = deep_merge(overrides, nest(key, value))
                    # messages name the keys as written (``sweep (orbit.altitude_km=1300)``): what to fix
                    sweep_specs.append(CaseSpec(label, f"sweep ({where})", overrides))
    if not case_specs:
        return sweep_specs, issues
    if not sweep_specs:
        return case_specs, issues
    combined = []
    for case in case_specs:
        for swept in sweep_specs:
            label = f"{case.label}, {swept.label}"
            where = f"{case.label}, {swept.origin.removeprefix('sweep (').removesuffix(')')}"
            combined.append(
                CaseSpec(label, f"{case.origin.split(' ')[0]} ({where})", deep_merge(case.overrides, swept.overrides))
            )
    return combined, issues
