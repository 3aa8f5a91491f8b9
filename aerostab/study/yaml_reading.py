"""Reading a study file: YAML 1.2 with PyYAML's safe loader, checked before anything else.

The file must be a regular file (not a FIFO, a device or a directory) of at most
:data:`MAX_FILE_BYTES`, in UTF-8. It is read as YAML 1.2 with PyYAML's safe loader: integers
are decimal (``010`` is 10, ``0x12C``, ``3_30`` and ``1:30`` are strings), booleans are
``true``/``false`` only (``yes``, ``on``, ``y`` are strings), ``1e-11`` is a number; dates
(``2026-01-01``), ``null``/``~``, ``.inf`` and ``.nan`` are read as before. Anchors, aliases and
merge keys (``<<: *base``) work; a key written twice in one mapping is an error. Whatever the
content, a document is refused, by dotted key, when it nests deeper than :data:`MAX_DEPTH`,
holds more than :data:`MAX_VALUES` values (aliases expanded), or has keys that are not strings
(:func:`structure_issues`); (:mod:`aerostab.study.cases` refuses a study of too many cases before any is formed).
"""

import math
import os
import re
import stat
from collections.abc import Hashable, Mapping
from pathlib import Path

import yaml

from aerostab.study.errors import (
    StudyError,
    format_value,
    join_issue,
)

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
