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
                for combination in itertools.product(*(flat[key] for key in keys)):
                    label = ", ".join(
                        f"{key}={format_label_value(value)}" for key, value in zip(keys, combination, strict=True)
                    )
                    overrides: dict = {}
                    for key, value in zip(keys, combination, strict=True):
                        overrides = deep_merge(overrides, nest(key, value))
                    sweep_specs.append(CaseSpec(label, f"sweep ({label})", overrides))
    if not case_specs:
        return sweep_specs, issues
    if not sweep_specs:
        return case_specs, issues
    combined = []
    for case in case_specs:
        for swept in sweep_specs:
            label = f"{case.label}, {swept.label}"
            combined.append(
                CaseSpec(label, f"{case.origin.split(' ')[0]} ({label})", deep_merge(case.overrides, swept.overrides))
            )
    return combined, issues
