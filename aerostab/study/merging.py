"""Dotted keys, deep merges and ``--set`` overrides of study mappings (before validation).

Merging replaces a mapping instead of merging into it when the override switches its ``law``
or ``model`` (so a case may turn ``initial.rates`` from ``normal`` into ``fixed``).
"""

import copy
import re
from collections.abc import Iterable, Mapping
from typing import Any

from pydantic import BaseModel

from aerostab.study.errors import (
    StudyError,
    format_value,
)
from aerostab.study.yaml_reading import MAX_DEPTH, _load_yaml, _shortened, _YamlProblem, structure_issues

#: Keys of a mapping whose change means "a different model": the mapping is replaced, not merged.
DISCRIMINATOR_KEYS = ("law", "model")


def plain(value):
    """Python/numpy containers and scalars → plain dict/list/float/int/str/bool (as YAML gives)."""
    if isinstance(value, BaseModel):
        return value.model_dump()
    if isinstance(value, Mapping):
        return {key: plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [plain(item) for item in value]
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # numpy array or scalar
        return plain(value.tolist())
    return value


def nest(dotted_key: str, value) -> dict:
    """``"orbit.altitude_km", 380`` → ``{"orbit": {"altitude_km": 380}}``."""
    result = value
    for part in reversed(dotted_key.split(".")):
        result = {part: result}
    return result


def expand_dotted(mapping: Mapping) -> dict:
    """A mapping whose keys may be dotted → a nested mapping (later keys win)."""
    result: dict = {}
    for key, value in mapping.items():
        override = nest(key, value) if isinstance(key, str) and "." in key else {key: value}
        result = deep_merge(result, override)
    return result


def _switches_model(base: Mapping, override: Mapping) -> bool:
    return any(key in override and key in base and override[key] != base[key] for key in DISCRIMINATOR_KEYS)


def deep_merge(base, override):
    """``override`` merged into a copy of ``base`` (mappings recursively; anything else replaced)."""
    if not isinstance(base, Mapping) or not isinstance(override, Mapping) or _switches_model(base, override):
        return copy.deepcopy(override)
    result = copy.deepcopy(dict(base))
    for key, value in override.items():
        result[key] = deep_merge(result[key], value) if key in result else copy.deepcopy(value)
    return result


def diff(reference: Mapping, value: Mapping) -> dict:
    """The smallest override that :func:`deep_merge` turns ``reference`` into ``value`` with."""
    result = {}
    for key, item in value.items():
        if key not in reference:
            result[key] = copy.deepcopy(item)
        elif isinstance(item, Mapping) and isinstance(reference[key], Mapping):
            if _switches_model(reference[key], item):
                result[key] = copy.deepcopy(item)
            else:
                sub = diff(reference[key], item)
                if sub:
                    result[key] = sub
        elif item != reference[key]:
            result[key] = copy.deepcopy(item)
    return result


#: Longest ``--set`` key (the longest key of the schema, dotted, has about 50 characters).
MAX_KEY_CHARS = 1000

_KEY_PATTERN = re.compile(r"^[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)*$")


def parse_override(text: str) -> tuple[str, Any]:
    """``"orbit.altitude_km=380"`` → ``("orbit.altitude_km", 380)`` (value parsed as YAML)."""
    shown = _shortened(text)
    if "=" not in text:
        raise StudyError([f"--set {shown}: expected dotted.key=VALUE"])
    key, raw_value = text.split("=", 1)
    key = key.strip()
    if not _KEY_PATTERN.match(key):
        raise StudyError([f"--set {shown}: {_shortened(repr(key))} is not a dotted key like orbit.altitude_km"])
    if key.count(".") >= MAX_DEPTH or len(key) > MAX_KEY_CHARS:
        raise StudyError([f"--set {shown}: the key has more than {MAX_DEPTH} parts or {MAX_KEY_CHARS} characters"])
    try:
        value = _load_yaml(raw_value)
    except _YamlProblem as problem:
        raise StudyError([f"--set {shown}: VALUE is not valid YAML ({problem})"]) from None
    issues = structure_issues(value, key, key.count(".") + 2)  # the top level is level 1
    if issues:
        raise StudyError([f"--set {shown}: {issue}" for issue in issues])
    return key, value


def _not_a_mapping(raw: Mapping, key: str) -> str | None:
    """The dotted prefix of ``key`` whose value in ``raw`` is there but not a mapping, with that value."""
    node = raw
    parts = key.split(".")
    for index, part in enumerate(parts[:-1]):
        if part not in node:
            return None
        node = node[part]
        if not isinstance(node, Mapping):
            prefix = ".".join(parts[: index + 1])
            return f"{prefix} is not a mapping, so it has no key {parts[index + 1]!r}, got {format_value(node)}"
    return None


def apply_overrides(raw: dict, overrides: Iterable[str]) -> dict:
    """Apply ``--set`` overrides (strings ``key=VALUE``) to a raw study mapping."""
    issues = []
    for text in overrides:
        try:
            key, value = parse_override(text)
        except StudyError as error:
            issues += error.issues
            continue
        head, _, rest = key.partition(".")
        shown = _shortened(text)
        if head == "sweep" and rest:
            sweep = raw.get("sweep", {})
            if not isinstance(sweep, Mapping):
                issues.append(f"--set {shown}: sweep is not a mapping, got {format_value(sweep)}")
                continue
            sweep = flatten_sweep(sweep)
            sweep[rest] = value
            raw = {**raw, "sweep": sweep}
        else:
            problem = _not_a_mapping(raw, key)
            if problem is not None:
                issues.append(f"--set {shown}: {problem}")
                continue
            raw = deep_merge(raw, nest(key, value))
    if issues:
        raise StudyError(issues)
    return raw


def flatten_sweep(sweep: Mapping, prefix: str = "") -> dict:
    """Sweep keys as dotted paths: ``{orbit: {altitude_km: [..]}}`` → ``{"orbit.altitude_km": [..]}``."""
    result = {}
    for key, value in sweep.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            result.update(flatten_sweep(value, dotted + "."))
        else:  # an empty mapping too: it is then reported as not a list of values
            result[dotted] = value
    return result
