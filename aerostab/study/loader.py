"""Reading a study: YAML → ``--set`` overrides → cases × sweep → validated, resolved cases.

Order of application (later wins):

1. the file (or the mapping given to :func:`load_study`);
2. ``--set dotted.key=VALUE`` overrides (VALUE parsed as YAML), applied to the file's keys
   before anything is validated — they may create keys, so a mistyped key is reported as
   unknown;
3. each case of ``cases:`` (a ``label`` and nested sections or dotted keys), deep-merged
   into the base;
4. each combination of ``sweep:`` (dotted key → list of values; cartesian product), applied
   on top of each case.

Merging replaces a mapping instead of merging into it when the override switches its
``law`` or ``model`` (so a case may turn ``initial.rates`` from ``normal`` into ``fixed``).

Every case is validated as a whole study; problems shared by all cases are reported once,
the others prefixed with ``cases[i] (label):`` (or ``sweep (label):``). All problems are
collected before a :class:`~aerostab.study.errors.StudyError` is raised.

Reading. The file must be a regular file (not a FIFO, a device or a directory) of at most
:data:`MAX_FILE_BYTES`, in UTF-8. It is read as YAML 1.2 with PyYAML's safe loader: integers
are decimal (``010`` is 10, ``0x12C``, ``3_30`` and ``1:30`` are strings), booleans are
``true``/``false`` only (``yes``, ``on``, ``y`` are strings), ``1e-11`` is a number; dates
(``2026-01-01``), ``null``/``~``, ``.inf`` and ``.nan`` are read as before. Anchors, aliases and
merge keys (``<<: *base``) work; a key written twice in one mapping is an error. Whatever the
content, a document is refused, by dotted key, when it nests deeper than :data:`MAX_DEPTH`,
holds more than :data:`MAX_VALUES` values (aliases expanded), or has keys that are not strings
(:func:`structure_issues`); and a study of more than :data:`MAX_CASES` cases before any is formed.
"""

import copy
import dataclasses
import itertools
import math
import os
import re
import stat
from collections.abc import Hashable, Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from aerostab.study.errors import (
    StudyError,
    format_value,
    issues_from_validation_error,
    join_issue,
    unwrap_annotation,
)
from aerostab.study.kinds import KINDS, StudyKind
from aerostab.study.limits import CONFIRM_KEY, size_issues
from aerostab.study.schema import (
    CASE_KEYS,
    COMMON_SECTIONS,
    StudyBase,
    StudyHeader,
    resolve_spacecraft_values,
    semantic_issues,
)

#: Keys of a mapping whose change means "a different model": the mapping is replaced, not merged.
DISCRIMINATOR_KEYS = ("law", "model")

#: Top-level keys that a case or a sweep may not change.
FIXED_KEYS = ("name", "kind", "description", "cases", "sweep")

#: Most cases a study may have, counting every combination of ``cases`` × ``sweep``: each is
#: validated on its own, so a sweep of 6 keys × 10 values (10⁶ cases) would take hours before
#: anything ran; it is refused, with its count, before the combinations are formed.
MAX_CASES = 10_000

#: ``cases`` or ``sweep`` not given (``null`` is given, and wrong).
_ABSENT = object()


# --------------------------------------------------------------------------------------------
# YAML

#: Largest study file read [bytes] (a study is a few kB; anything larger is a mistake).
MAX_FILE_BYTES = 10 * 2**20

#: Deepest nesting of mappings and lists in a study, each part of a dotted key counting as a level
#: (a study needs about 6; deeper structures would exhaust Python's recursion further on).
MAX_DEPTH = 64

#: Most values (mappings, lists and scalars) in a study, an alias counted at each place it is used:
#: a "billion laughs" document, whose few lines of aliases expand to an astronomically large
#: structure, is refused after this many (in well under a second) instead of exhausting the
#: memory. A real study has a few hundred; 10 000 cases (MAX_CASES) of a few keys each, 10⁵.
MAX_VALUES = 1_000_000

#: Longest integer read [digits] (Python refuses to print longer ones; no study value comes close).
MAX_INT_DIGITS = 4000

_TAG = "tag:yaml.org,2002:"

#: YAML 1.2 core schema scalars (PyYAML implements YAML 1.1, where ``010`` is octal 8, ``0x12C``
#: hexadecimal, ``1:30`` sexagesimal 90, ``3_30`` 330, ``yes``/``no``/``on``/``off`` booleans and
#: ``1e-11`` a string). Plain integers are decimal, leading zeros and all.
_INT = re.compile(r"[-+]?[0-9]+\Z")
_FLOAT = re.compile(
    r"""(?:[-+]?[0-9]+\.[0-9]*(?:[eE][-+]?[0-9]+)?
    |[-+]?\.[0-9]+(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9]+[eE][-+]?[0-9]+
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))\Z""",
    re.X,
)
_BOOL = {"true": True, "True": True, "TRUE": True, "false": False, "False": False, "FALSE": False}


class _StudyLoader(yaml.SafeLoader):
    """Safe YAML read as YAML 1.2 (integers, floats, booleans), duplicate keys rejected, nesting capped.

    Merge keys (``<<: *base``) work; a key that a merge brings in may be overridden by the mapping
    itself, but a key written twice in one mapping is an error. Only the safe tags construct
    (``!!python/object`` and the like are refused). Dates and times (``2026-01-01``) stay dates.
    """

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._checked_mappings: set[int] = set()

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(None, None, f"nested too deeply (more than {MAX_DEPTH} levels)", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def flatten_mapping(self, node):
        # the keys the mapping itself writes must be unique; checked once, before merges add theirs
        if id(node) not in self._checked_mappings:
            self._checked_mappings.add(id(node))
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == f"{_TAG}merge":
                    continue
                key = self.construct_object(key_node)
                if not isinstance(key, Hashable):
                    raise yaml.constructor.ConstructorError(
                        None, None, "found a list or mapping used as a key (keys must be strings)", key_node.start_mark
                    )
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first at line {seen[key] + 1})", key_node.start_mark
                    )
                seen[key] = key_node.start_mark.line
        super().flatten_mapping(node)

    def construct_yaml_int(self, node):
        value = self.construct_scalar(node)
        if not _INT.match(value):
            raise yaml.constructor.ConstructorError(None, None, f"{value!r} is not a decimal integer", node.start_mark)
        if len(value.lstrip("+-")) > MAX_INT_DIGITS:
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of more than {MAX_INT_DIGITS} digits", node.start_mark
            )
        return int(value)

    def construct_yaml_float(self, node):
        value = self.construct_scalar(node)
        if not (_FLOAT.match(value) or _INT.match(value)):
            raise yaml.constructor.ConstructorError(None, None, f"{value!r} is not a number", node.start_mark)
        lowered = value.lower()
        if lowered.endswith(".inf"):
            return -math.inf if value.startswith("-") else math.inf
        return math.nan if lowered == ".nan" else float(value)

    def construct_yaml_bool(self, node):
        value = self.construct_scalar(node)
        if value not in _BOOL:
            raise yaml.constructor.ConstructorError(None, None, f"{value!r} is not true or false", node.start_mark)
        return _BOOL[value]

    def construct_yaml_timestamp(self, node):
        value = self.construct_scalar(node)
        if not isinstance(value, str) or not self.timestamp_regexp.match(value):
            raise yaml.constructor.ConstructorError(None, None, f"{value!r} is not a date", node.start_mark)
        try:
            return super().construct_yaml_timestamp(node)
        except ValueError as error:  # a date that does not exist (2026-02-30)
            raise yaml.constructor.ConstructorError(
                None, None, f"{value!r} is not a date ({error})", node.start_mark
            ) from None


# The resolvers are class-level dicts, shared with SafeLoader until a subclass has its own: a
# filtered copy, without YAML 1.1's integers, floats, booleans and ``=`` (so ``=`` is a string).
_YAML11_TAGS = {f"{_TAG}{name}" for name in ("bool", "int", "float", "value")}
_StudyLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag not in _YAML11_TAGS]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_StudyLoader.add_implicit_resolver(f"{_TAG}bool", re.compile(r"(?:true|True|TRUE|false|False|FALSE)\Z"), list("tTfF"))
_StudyLoader.add_implicit_resolver(f"{_TAG}int", _INT, list("-+0123456789"))
_StudyLoader.add_implicit_resolver(f"{_TAG}float", _FLOAT, list("-+0123456789."))
for _name in ("int", "float", "bool", "timestamp"):
    _StudyLoader.add_constructor(f"{_TAG}{_name}", getattr(_StudyLoader, f"construct_yaml_{_name}"))


class _YamlProblem(Exception):
    """What is wrong with a YAML text, with its line and column where known."""


def _load_yaml(text: str):
    try:
        return yaml.load(text, Loader=_StudyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.reader.ReaderError as error:  # a character YAML does not allow (NUL, most control characters)
        line = text.count("\n", 0, error.position) + 1
        column = error.position - text.rfind("\n", 0, error.position)
        raise _YamlProblem(f"{str(error).splitlines()[0]} (line {line}, column {column})") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(error, "problem", None) or str(error)
        context = getattr(error, "context", None)  # "expected a single document", not "while scanning ..."
        if context and not context.startswith("while "):
            problem = f"{context}, {problem}"
        problem = " ".join(problem.split())
        raise _YamlProblem(f"{problem}{where}") from None
    except RecursionError:  # the depth cap keeps the composer well inside the limit: a safety net
        raise _YamlProblem(f"nested too deeply (more than {MAX_DEPTH} levels)") from None
    except ValueError as error:
        raise _YamlProblem(" ".join(str(error).split())) from None


def _shortened(text: str, limit: int = 80) -> str:
    """``text`` as shown in a message: at most ``limit`` characters (a key path or a ``--set`` may be huge)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _dotted_path(place, most: int | None = None) -> str:
    """A path kept as nested ``(parent, part)`` pairs → ``orbit.altitude_km``, ``cases[0].label``
    (only its first ``most`` keys and indices, if given)."""
    parts = []
    while place is not None:
        place, part = place
        parts.append(f"[{part}]" if isinstance(part, int) else part)
    text = ""
    for part in parts[::-1]:
        text += part if part.startswith("[") or not text else f".{part}"
    if most is not None:
        tokens = re.findall(r"\[\d+\]|[^.\[]+", text)[:most]
        text = "".join(
            token if token.startswith("[") or index == 0 else f".{token}" for index, token in enumerate(tokens)
        )
    return text


def _one_line(value) -> str:
    """:func:`format_value` on one line (binary data, for one, prints on several)."""
    text = format_value(value)
    return " ".join(text.split()) if "\n" in text else text


#: Scalars that structure_issues() counts without looking into them (an int only for its size).
_SCALARS = frozenset({str, float, int, bool, type(None)})

#: Bits of an integer of :data:`MAX_INT_DIGITS` digits.
_MAX_INT_BITS = int(MAX_INT_DIGITS * math.log2(10))


def structure_issues(value, path: str = "", depth: int = 1) -> list[str]:
    """What makes a document unfit to be a study whatever its content, by dotted key.

    Nesting deeper than :data:`MAX_DEPTH` (each part of a dotted key counts; a structure that
    contains itself, which YAML aliases can make, nests without end), more than
    :data:`MAX_VALUES` values (aliases counted at each use), keys that are not strings,
    integers of more than :data:`MAX_INT_DIGITS` digits (Python would refuse to print them) and
    binary data (``!!binary``: it prints on several lines). Iterative (no recursion to exhaust),
    and it stops after :data:`MAX_VALUES` values.
    """
    issues: list[tuple[str, str]] = []
    too_long = f"is an integer of more than {MAX_INT_DIGITS} digits"
    too_deep = (
        f"nested too deeply: more than {MAX_DEPTH} levels below the top (mappings, lists and each part "
        "of a dotted key count; an alias used inside its own anchor nests without end)"
    )
    if depth > MAX_DEPTH:
        return [join_issue(".".join(path.split(".")[:4]), too_deep)]
    count = 0
    stack = [(value, None if not path else (None, path), depth)]
    while stack and len(issues) < 20:
        item, place, level = stack.pop()
        count += 1
        if count > MAX_VALUES:
            message = f"has more than {MAX_VALUES} values (aliases counted at each use); a study has a few hundred"
            issues.append((path or "(top level)", message))
            break
        if isinstance(item, dict | Mapping):
            children, mapping = item.items(), True
        elif isinstance(item, list | tuple | set | frozenset):
            children, mapping = enumerate(item), False
        else:
            if type(item) is int and item.bit_length() > _MAX_INT_BITS:
                issues.append((_dotted_path(place) or "(top level)", too_long))
            elif isinstance(item, bytes | bytearray):  # YAML's !!binary
                issues.append(
                    (_dotted_path(place) or "(top level)", "is binary data (!!binary), which no study key takes")
                )
            continue
        pending, too_deep_here = [], False
        for key, child in children:
            kind = type(child)
            if not mapping:  # key: the index in the list
                child_level = level + 1
            elif isinstance(key, str):
                child_level = level + 1 + key.count(".")
            else:
                issues.append((_dotted_path(place) or "(top level)", f"keys must be strings, got {_one_line(key)}"))
                continue
            if child_level > MAX_DEPTH:
                if not too_deep_here:  # once per mapping or list
                    issues.append((_dotted_path((place, key), most=4), too_deep))
                    too_deep_here = True
                continue
            if kind in _SCALARS:
                count += 1
                if kind is int and child.bit_length() > _MAX_INT_BITS:
                    issues.append((_dotted_path((place, key)), too_long))
            else:
                pending.append((child, (place, key), child_level))
        if count > MAX_VALUES:
            stack = [(None, None, 0)]  # reported on the next turn
            continue
        stack.extend(reversed(pending))
    return [join_issue(where, message) for where, message in issues]


def parse_yaml(text: str, source: str = "<string>"):
    """Parse YAML text as a study file does (raises StudyError with line and column)."""
    try:
        data = _load_yaml(text)
    except _YamlProblem as problem:
        raise StudyError([f"{source}: not valid YAML: {problem}"], source) from None
    issues = structure_issues(data)
    if issues:
        raise StudyError(issues, source)
    return data


def _file_kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def read_study_file(path) -> dict:
    """The parsed YAML of a study file; refused unless it is a regular file of at most :data:`MAX_FILE_BYTES`.

    A FIFO, a device (``/dev/zero``), a directory or a socket is refused before it is opened (a
    FIFO's read would wait for a writer, a device's never end).
    """
    path = Path(path)
    shown = str(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise StudyError([f"{shown}: no such study file"], shown) from None
    except (OSError, ValueError) as error:
        raise StudyError([f"{shown}: cannot be read ({error})"], shown) from None
    if not stat.S_ISREG(info.st_mode):
        raise StudyError([f"{shown}: is {_file_kind(info.st_mode)}, not a study file (a YAML file)"], shown)
    too_large = f"{shown}: is larger than {MAX_FILE_BYTES // 2**20} MB; a study file is a few kB"
    if info.st_size > MAX_FILE_BYTES:
        raise StudyError([too_large], shown)
    try:
        # non-blocking: should the path have become a FIFO since, opening it does not wait
        descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(descriptor, "rb") as handle:
            mode = os.fstat(handle.fileno()).st_mode
            if not stat.S_ISREG(mode):
                raise StudyError([f"{shown}: is {_file_kind(mode)}, not a study file (a YAML file)"], shown)
            data = handle.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise StudyError([f"{shown}: no such study file"], shown) from None
    except OSError as error:
        raise StudyError([f"{shown}: cannot be read ({error})"], shown) from None
    if len(data) > MAX_FILE_BYTES:
        raise StudyError([too_large], shown)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise StudyError([f"{shown}: cannot be read (not UTF-8 text: {error})"], shown) from None
    return parse_yaml(text, shown)


# --------------------------------------------------------------------------------------------
# Dotted keys, merging, overrides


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


# --------------------------------------------------------------------------------------------
# Cases and sweep


@dataclasses.dataclass
class CaseSpec:
    """One case before validation: its label, where it comes from, and its overrides."""

    label: str
    origin: str
    overrides: dict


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


# --------------------------------------------------------------------------------------------
# Validation


@dataclasses.dataclass
class ResolvedCase:
    """One case, validated, with every default filled in (spacecraft values from its preset)."""

    label: str
    study: StudyHeader  # a StudyBase, or for kinds that take fewer sections a model with those


@dataclasses.dataclass
class ResolvedStudy:
    """A validated study: its kind, its cases, and where it came from."""

    kind: StudyKind
    cases: list[ResolvedCase]
    has_cases: bool
    source: str | None = None
    overrides: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.cases[0].study.name

    @property
    def first(self) -> StudyBase:
        return self.cases[0].study

    def resolved_mapping(self) -> dict:
        """The study as resolved (written to study.yaml; loading it gives the same cases).

        The sections are those of the first case; with several cases, ``cases:`` lists each
        label with what differs from the first.
        """
        reference = self.first.model_dump(mode="json")
        result = dict(reference)
        if self.has_cases:
            result["cases"] = [
                {"label": case.label, **diff(reference, case.study.model_dump(mode="json"))} for case in self.cases
            ]
        return result


def _section_models(model: type[BaseModel]) -> dict[str, type[BaseModel]]:
    """Section name → model, for the fields of a study model that are sections (optional ones too)."""
    sections = {}
    for name, field in model.model_fields.items():
        annotation, _ = unwrap_annotation(field.annotation)
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            sections[name] = annotation
    return sections


def _not_taken(issues, model, kind) -> list[tuple[str, str]]:
    """Say so when a common section is given to a kind that does not take it."""
    result = []
    for path, message in issues:
        if kind is not None and path in COMMON_SECTIONS and path not in model.model_fields:
            if message.startswith("unknown key"):
                taken = ", ".join(kind.taken_common_sections) or "none"
                message = (
                    f"the {kind.name} kind does not take this section (it takes the common sections: {taken}); "
                    f"allowed keys: {', '.join([*model.model_fields, *CASE_KEYS])}"
                )
        result.append((path, message))
    return result


def validate_case(raw: Mapping, kind: StudyKind | None) -> tuple[StudyBase | None, list[tuple[str, str]]]:
    """Validate one whole study mapping; return the resolved model (or None) and all issues."""
    model = kind.study_model if kind is not None else StudyBase
    issues: list[tuple[str, str]] = []
    sections: dict[str, BaseModel] = {}
    study = None
    try:
        study = model.model_validate(dict(raw))
        sections = {name: getattr(study, name) for name in _section_models(model)}
    except ValidationError as error:
        issues += _not_taken(issues_from_validation_error(error, model, top_level_extra=CASE_KEYS), model, kind)
        for name, section_model in _section_models(model).items():
            field = model.model_fields[name]
            try:
                if name in raw:
                    sections[name] = section_model.model_validate(raw[name])
                elif not field.is_required():
                    sections[name] = field.get_default(call_default_factory=True)
            except ValidationError:
                pass
    issues += semantic_issues(sections, taken=set(_section_models(model)))
    if kind is not None:
        issues += kind.check(sections)
    if issues:
        return None, issues
    if getattr(study, "spacecraft", None) is None:
        return study, []
    values, _ = resolve_spacecraft_values(study.spacecraft)
    return study.model_copy(update={"spacecraft": study.spacecraft.model_copy(update=values)}), []


def load_study(source, overrides: Iterable[str] = ()) -> ResolvedStudy:
    """Read, override, expand and validate a study (a path or a mapping); raise StudyError.

    ``overrides`` are ``--set`` strings ``dotted.key=VALUE``.
    """
    overrides = tuple(overrides)
    if isinstance(source, Mapping):
        problems = structure_issues(source)  # a file's are checked as it is read; plain() recurses
        if problems:
            raise StudyError(problems)
        raw, where = plain(source), None
    elif isinstance(source, str | os.PathLike):
        raw, where = read_study_file(source), str(source)
    else:
        message = f"must be a mapping of sections (name, kind, ...) or a study file's path, got {_one_line(source)}"
        raise StudyError([join_issue("study", message)])
    if not isinstance(raw, Mapping):
        raise StudyError(
            [f"{where or 'study'}: must be a mapping of sections (name, kind, ...), got {_one_line(raw)}"], where
        )
    try:
        raw = apply_overrides(dict(raw), overrides)
    except StudyError as error:
        raise StudyError(error.issues, where) from None
    problems = structure_issues(raw)  # again: what plain() made of a mapping, and what --set put in
    if problems:
        raise StudyError(problems, where)

    issues: list[str] = []
    kind_name = raw.get("kind")
    kind = None
    if isinstance(kind_name, str) and kind_name in KINDS:
        kind = KINDS[kind_name]
    elif kind_name is not None:
        issues.append(
            join_issue("kind", f"unknown study kind; allowed: {', '.join(KINDS)}, got {format_value(kind_name)}")
        )

    base = {key: value for key, value in raw.items() if key not in CASE_KEYS}
    specs, case_issues = expand_cases(raw.get("cases", _ABSENT), raw.get("sweep", _ABSENT))
    issues += case_issues
    has_cases = bool(specs) or "cases" in raw or "sweep" in raw
    if not specs:
        specs = [CaseSpec(str(base.get("name", "study")), "", {})]

    per_case = []
    for spec in specs:
        study, case_issues = validate_case(deep_merge(base, spec.overrides), kind)
        per_case.append((spec, study, case_issues))
    common = set(per_case[0][2])
    for _, _, case_issues in per_case[1:]:
        common &= set(case_issues)
    reported = set(issues)
    for path, message in per_case[0][2]:
        if (path, message) in common and join_issue(path, message) not in reported:
            issues.append(join_issue(path, message))
            reported.add(issues[-1])
    for spec, _, case_issues in per_case:
        for path, message in case_issues:
            if (path, message) not in common:
                issues.append(f"{spec.origin}: {join_issue(path, message)}")
    if issues:
        raise StudyError(issues, where)
    cases = [ResolvedCase(spec.label, study) for spec, study, _ in per_case]
    checked = kind.check_study(cases)
    if not checked:  # only a study that holds together can be sized
        confirmed = bool(getattr(cases[0].study, CONFIRM_KEY, False))
        checked = size_issues(kind.size_estimate(cases), confirmed)
    issues = [join_issue(path, message) for path, message in checked]
    if issues:
        raise StudyError(issues, where)
    return ResolvedStudy(kind, cases, has_cases, where, overrides)
