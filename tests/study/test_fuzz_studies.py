"""Property-based fuzz of the study files (issue 12).

The studies under ``studies/`` are mutated — wrong types, unknown keys at every level, missing and
``null`` sections, NaN/inf, huge and tiny numbers, strings for numbers, every other registered
``kind``, YAML aliases, merge keys, tags and duplicate keys, keys that are lists or mappings, deep
nesting, non-mapping documents, ``--set`` overrides with odd values — and validated, either as a
mapping (``load_study``) or as a YAML file (``aerostab validate FILE --set ...``, in process).

The property: validation either accepts the study, or reports it as wrong — ``StudyError`` / exit
status 2 — with every problem on one line that starts with a dotted key or a location (the file's
path, ``--set ...``, ``cases[i] (label):``, ``sweep (label):``); never exit status 1, "internal
error", a traceback or any other exception; and within :data:`TIME_BUDGET_S` (``SIGALRM``).

Reproducible: ``derandomize=True`` and no example database. The fast tests keep CI cost small; the
``slow`` variants (``pytest -m slow tests/study/test_fuzz_studies.py``) run many more examples.
Each example ``note``s the study and its mutations, so that a failure prints its reproducer.
"""

import contextlib
import copy
import datetime
import io
import math
import re
import resource
import signal
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from aerostab.cli import main
from aerostab.study import KINDS, StudyError, load_study

STUDIES_DIR = Path(__file__).resolve().parents[2] / "studies"
STUDY_FILES = sorted(STUDIES_DIR.glob("*.yaml"))
STUDY_NAMES = [path.name for path in STUDY_FILES]

#: Seconds one validation may take (generous: a valid study validates in about 10 ms).
TIME_BUDGET_S = 10.0
#: Bytes of address space one validation may add (a valid study needs a few MB).
MEMORY_BUDGET = 2 * 1024**3

FAST = settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    database=None,
    print_blob=False,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.large_base_example,
    ],
)
SLOW = settings(FAST, max_examples=2000)


# --------------------------------------------------------------------------------------------
# The study files as mappings (YAML 1.2 floats, as the study loader reads them: 1e-11 is a number)


class _Yaml12Loader(yaml.SafeLoader):
    pass


_Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)

BASES = {path.name: yaml.load(path.read_text(encoding="utf-8"), Loader=_Yaml12Loader) for path in STUDY_FILES}  # noqa: S506
TEXTS = {path.name: path.read_text(encoding="utf-8") for path in STUDY_FILES}


def dump(document) -> str:
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=False, allow_unicode=True, width=1000)


def paths(node, prefix=()):
    """Every (path, value) of a document, the root first; a path is a tuple of keys and list indices."""
    yield prefix, node
    if isinstance(node, dict):
        for key, value in node.items():
            yield from paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from paths(value, (*prefix, index))


def dotted(path) -> str:
    return ".".join(f"[{p}]" if isinstance(p, int) and not isinstance(p, bool) else str(p) for p in path) or "(root)"


def get(document, path):
    for part in path:
        document = document[part]
    return document


def replace(document, path, value):
    """The document with the node at ``path`` replaced (the root too)."""
    if not path:
        return value
    get(document, path[:-1])[path[-1]] = value
    return document


def delete(document, path):
    if not path:
        return None
    del get(document, path[:-1])[path[-1]]
    return document


# --------------------------------------------------------------------------------------------
# Values and keys


EXTREME_NUMBERS = [
    0,
    -1,
    -0.0,
    0.0,
    1e308,
    -1e308,
    1.7976931348623157e308,
    5e-324,
    -5e-324,
    1e300,
    1e-300,
    10**400,
    -(10**400),
    2**63,
    2**64,
    -(2**63) - 1,
    2**53 + 1,
    math.inf,
    -math.inf,
    math.nan,
]
ODD_SCALARS = [
    None,
    True,
    False,
    "",
    " ",
    "330",
    "1e5",
    "-1",
    "nan",
    "inf",
    ".inf",
    "abc",
    "yes",
    "0x12C",
    "3_30",
    "1:30",
    "[1, 2]",
    "x" * 10_000,
    "line\nbreak",
    "é",
    datetime.date(2026, 1, 1),
    datetime.datetime(2026, 3, 20, 12, 0, 0),
    b"\x00binary",
]
scalars = st.one_of(
    st.sampled_from(EXTREME_NUMBERS),
    st.sampled_from(ODD_SCALARS),
    st.integers(),
    st.floats(),
    st.booleans(),
    st.text(max_size=12),
)
#: Keys as a user might mistype or invent them (no ':', no newline: the problem lines stay parseable).
ODD_KEYS = ["x", "foo_bar", "a.b", "label", "law", "model", "kind", "name", "cases", "sweep", "<<", "Orbit", "é"]
keys = st.one_of(
    st.sampled_from(ODD_KEYS),
    st.text(alphabet="abcdefghijklmnopqrstuvwxyz_ABCXYZ0123456789-éü", min_size=1, max_size=12),
    st.integers(),
    st.booleans(),
    st.none(),
    st.floats(allow_nan=False),
)
values = st.recursive(
    scalars,
    lambda children: st.lists(children, max_size=4) | st.dictionaries(keys, children, max_size=4),
    max_leaves=8,
)


def nested(depth: int, leaf=1, mapping: bool = True):
    value = leaf
    for _ in range(depth):
        value = {"a": value} if mapping else [value]
    return value


# --------------------------------------------------------------------------------------------
# Mutations of a study mapping


def _numbers(document):
    return [p for p, v in paths(document) if p and isinstance(v, int | float) and not isinstance(v, bool)]


@st.composite
def mutation(draw, document):
    """One mutation of ``document``: (the mutated document, a line saying what was done)."""
    every = [p for p, _ in paths(document)]
    inner = every[1:] or [()]
    mappings = [p for p, v in paths(document) if isinstance(v, dict)]
    numbers = _numbers(document)
    operations = ["replace", "numeric" if numbers else "replace", "delete", "wrap", "deep", "kind", "sweep"]
    if mappings:
        operations += ["add_key", "add_key", "null_section", "wrong_section"]
    operation = draw(st.sampled_from(operations))
    if operation == "replace":
        path, value = draw(st.sampled_from(inner)), draw(values)
        if not path and isinstance(document, dict):  # a mapping stays one (see mutated_studies)
            return document, "(root kept)"
        return replace(document, path, value), f"{dotted(path)} = {value!r:.200}"
    if operation == "numeric":
        path = draw(st.sampled_from(numbers))
        old = get(document, path)
        derived = [str(old), -old, f"{old} m", [old], {"value": old}]
        with contextlib.suppress(OverflowError):  # an integer of 400 digits has no float
            derived += [old * 1e300, old * 1e-300]
        value = draw(st.sampled_from(EXTREME_NUMBERS) | st.sampled_from(derived))
        return replace(document, path, value), f"{dotted(path)} = {value!r:.200}"
    if operation == "delete":
        path = draw(st.sampled_from(inner))
        if not path:
            return document, "(nothing to delete)"
        return delete(document, path), f"del {dotted(path)}"
    if operation == "wrap":
        path = draw(st.sampled_from(inner))
        old = get(document, path) if path else document
        value = draw(st.sampled_from([[old], {"value": old}, [old, old], {None: old}]))
        return replace(document, path, value), f"{dotted(path)} wrapped: {value!r:.200}"
    if operation == "deep":
        path = draw(st.sampled_from(inner))
        depth = draw(st.integers(1, 60))
        value = nested(depth, draw(scalars), draw(st.booleans()))
        return replace(document, path, value), f"{dotted(path)} = nested {depth} deep"
    if operation == "kind":
        if not isinstance(document, dict):
            return document, "(no kind to switch)"
        kind = draw(st.sampled_from([*KINDS, "Trajectory", "", "unknown", 1]))
        document["kind"] = kind
        return document, f"kind = {kind!r}"
    if operation == "sweep":
        if not isinstance(document, dict):
            return document, "(no sweep)"
        sweepable = [p for p in numbers if all(isinstance(k, str) for k in p) and p[0] not in ("sweep", "cases")]
        if not sweepable:
            return document, "(nothing to sweep)"
        chosen = draw(st.lists(st.sampled_from(sweepable), min_size=1, max_size=3, unique=True))
        sweep = {".".join(p): draw(st.lists(values, min_size=0, max_size=4)) for p in chosen}
        document["sweep"] = sweep
        return document, f"sweep = {sweep!r:.300}"
    path = draw(st.sampled_from(mappings))
    mapping = get(document, path) if path else document
    if operation == "add_key":
        key, value = draw(keys), draw(values)
        mapping[key] = value
        return document, f"{dotted((*path, key))} = {value!r:.200} (added)"
    if not mapping:
        return document, "(empty mapping)"
    key = draw(st.sampled_from(list(mapping)))
    if operation == "null_section":
        mapping[key] = None
        return document, f"{dotted((*path, key))} = None"
    value = draw(st.sampled_from([[], "", 0, "orbit", [mapping[key]], True]))
    mapping[key] = value
    return document, f"{dotted((*path, key))} = {value!r:.200}"


@st.composite
def mutated_studies(draw, max_mutations: int = 4, documents: bool = True):
    """(study file name, mutated mapping, the mutations as text).

    ``documents``: the document itself may become a list, a scalar or null (for YAML files; ``load_study``
    takes a path or a mapping).
    """
    name = draw(st.sampled_from(STUDY_NAMES))
    document = copy.deepcopy(BASES[name])
    done = []
    for _ in range(draw(st.integers(1, max_mutations))):
        if documents and draw(st.integers(0, 30)) == 0:
            document = draw(st.sampled_from([[], [document], None, 42, "study", math.nan]))
            done.append(f"(document) = {document!r:.200}")
            continue
        document, what = draw(mutation(document))
        done.append(what)
    return name, document, done


# --------------------------------------------------------------------------------------------
# YAML node-level mutations: aliases and anchors, merge keys, tags, duplicate and complex keys

STR, INT, FLOAT, NULL, BOOL = (f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "null", "bool"))
SCALAR_TAGS = [
    ("tag:yaml.org,2002:python/object:os.system", "ls"),
    ("tag:yaml.org,2002:python/name:os.system", ""),
    ("tag:yaml.org,2002:python/object/apply:os.system", "ls"),
    ("tag:yaml.org,2002:binary", "aGVsbG8="),
    ("tag:yaml.org,2002:binary", "not base64!"),
    ("tag:yaml.org,2002:timestamp", "2026-01-01"),
    ("tag:yaml.org,2002:timestamp", "2026-02-30"),
    ("tag:yaml.org,2002:timestamp", "soon"),
    (INT, "330"),
    (INT, "0x12C"),
    (INT, "3_30"),
    (INT, "1:30"),
    (INT, "abc"),
    (INT, ""),
    (FLOAT, "1e400"),
    (FLOAT, "abc"),
    (FLOAT, ".nan"),
    (BOOL, "yes"),
    (BOOL, "maybe"),
    (NULL, "anything"),
    (STR, "330"),
    ("tag:yaml.org,2002:set", "x"),
    ("tag:yaml.org,2002:merge", "<<"),
    ("tag:yaml.org,2002:value", "="),
    ("!fuzz", "x"),
    ("tag:example.com,2000:fuzz", "x"),
]
COLLECTION_TAGS = [
    "tag:yaml.org,2002:set",
    "tag:yaml.org,2002:omap",
    "tag:yaml.org,2002:pairs",
    "tag:yaml.org,2002:seq",
    "tag:yaml.org,2002:map",
    "tag:yaml.org,2002:python/object/new:os.system",
    "tag:yaml.org,2002:python/tuple",
    "!fuzz",
]


def represent(document) -> yaml.Node:
    return yaml.SafeDumper(io.StringIO()).represent_data(document)


def serialize(node: yaml.Node) -> str:
    return yaml.serialize(node, Dumper=yaml.SafeDumper, allow_unicode=True, width=1000)


def node_paths(node, prefix=(), above=()):
    """(path, node, parent, index in parent.value, role 'key'/'value'/'item') of every node, the root first.

    A node that contains itself (an alias of an enclosing node) is listed, not entered again.
    """
    yield prefix, node, None, None, None
    if id(node) in above:
        return
    above = (*above, id(node))
    if isinstance(node, yaml.MappingNode):
        for index, (key, value) in enumerate(node.value):
            name = key.value if isinstance(key, yaml.ScalarNode) else "?"
            yield from _child(node_paths(key, (*prefix, f"<key {name}>"), above), node, index, "key")
            yield from _child(node_paths(value, (*prefix, name), above), node, index, "value")
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            yield from _child(node_paths(item, (*prefix, index), above), node, index, "item")


def _child(items, parent, index, role):
    first = True
    for item in items:
        if first:
            yield item[0], item[1], parent, index, role
            first = False
        else:
            yield item


def put(parent, index, role, new):
    if role == "item":
        parent.value[index] = new
    else:
        key, value = parent.value[index]
        parent.value[index] = (new, value) if role == "key" else (key, new)


def scalar(value: str, tag: str = STR) -> yaml.ScalarNode:
    return yaml.ScalarNode(tag, value)


KEY_NODES = [
    lambda: yaml.SequenceNode("tag:yaml.org,2002:seq", [scalar("1", INT), scalar("2", INT)], flow_style=True),
    lambda: yaml.MappingNode("tag:yaml.org,2002:map", [(scalar("a"), scalar("1", INT))], flow_style=True),
    lambda: yaml.MappingNode("tag:yaml.org,2002:set", [(scalar("a"), scalar("", NULL))]),
    lambda: scalar("aGk=", "tag:yaml.org,2002:binary"),
    lambda: scalar("2026-01-01", "tag:yaml.org,2002:timestamp"),
    lambda: scalar("~", NULL),
    lambda: scalar(".nan", FLOAT),
    lambda: scalar("1", INT),
    lambda: scalar("true", BOOL),
]


@st.composite
def yaml_mutation(draw, root):
    """Mutate the node graph ``root`` in place; a line saying what was done."""
    entries = list(node_paths(root))
    inner = [e for e in entries if e[2] is not None]
    mappings = [e for e in entries if isinstance(e[1], yaml.MappingNode)]
    scalars_ = [e for e in inner if isinstance(e[1], yaml.ScalarNode)]
    collections = [e for e in inner if isinstance(e[1], yaml.MappingNode | yaml.SequenceNode)]
    operation = draw(st.sampled_from(["alias", "merge", "tag", "collection_tag", "duplicate", "key"]))
    if operation == "alias" and len(inner) >= 2:
        source = draw(st.sampled_from(entries))
        target = draw(st.sampled_from(inner))
        put(target[2], target[3], target[4], source[1])
        return f"{dotted(target[0])} = alias of {dotted(source[0])}"
    if operation == "merge" and mappings:
        into = draw(st.sampled_from(mappings))
        source = draw(st.sampled_from(entries))
        merged = source[1]
        if draw(st.booleans()):
            merged = yaml.SequenceNode("tag:yaml.org,2002:seq", [merged, draw(st.sampled_from(entries))[1]])
        position = draw(st.integers(0, len(into[1].value)))
        into[1].value.insert(position, (scalar("<<", "tag:yaml.org,2002:merge"), merged))
        return f"{dotted(into[0])}: <<: *{dotted(source[0])}"
    if operation == "tag" and scalars_:
        target = draw(st.sampled_from(scalars_))
        tag, value = draw(st.sampled_from(SCALAR_TAGS))
        put(target[2], target[3], target[4], scalar(value, tag))
        return f"{dotted(target[0])} = {tag} {value!r}"
    if operation == "collection_tag" and collections:
        target = draw(st.sampled_from(collections))
        target[1].tag = draw(st.sampled_from(COLLECTION_TAGS))
        return f"{dotted(target[0])} tagged {target[1].tag}"
    if operation == "duplicate" and any(e[1].value for e in mappings):
        into = draw(st.sampled_from([e for e in mappings if e[1].value]))
        key, _ = draw(st.sampled_from(into[1].value))
        value = represent(draw(values))
        into[1].value.insert(draw(st.integers(0, len(into[1].value))), (key, value))
        return f"{dotted(into[0])}: duplicate key {getattr(key, 'value', key)!r}"
    if mappings:
        into = draw(st.sampled_from(mappings))
        key = draw(st.sampled_from(KEY_NODES))()
        into[1].value.append((key, represent(draw(values))))
        return f"{dotted(into[0])}: key {type(key).__name__} {key.tag} {getattr(key, 'value', '')!r:.60}"
    return "(nothing mutated)"


@st.composite
def yaml_texts(draw):
    """(study file name, YAML text with YAML-specific mutations, the mutations as text)."""
    name, document, done = (
        draw(mutated_studies(max_mutations=1))
        if draw(st.booleans())
        else (
            draw(st.sampled_from(STUDY_NAMES)),
            None,
            [],
        )
    )
    document = copy.deepcopy(BASES[name]) if document is None else document
    root = represent(document)
    for _ in range(draw(st.integers(1, 3))):
        done.append(draw(yaml_mutation(root)))
    return name, serialize(root), done


@st.composite
def damaged_texts(draw):
    """(study file name, its text cut, with characters inserted or lines swapped, what was done)."""
    name = draw(st.sampled_from(STUDY_NAMES))
    text = TEXTS[name]
    operation = draw(st.sampled_from(["cut", "insert", "swap", "indent"]))
    if operation == "cut":
        at = draw(st.integers(0, len(text)))
        return name, text[:at], [f"cut at {at}"]
    if operation == "insert":
        at = draw(st.integers(0, len(text)))
        chunk = draw(
            st.sampled_from(
                ["\t", ":", "- ", "{", "[", "&a ", "*a", "!!", "? ", "|", "'", '"', "\n  x", "\x00", "\ufeff", "%"]
            )
            | st.text(max_size=4)
        )
        return name, text[:at] + chunk + text[at:], [f"insert {chunk!r} at {at}"]
    lines = text.splitlines(keepends=True)
    i = draw(st.integers(0, len(lines) - 1))
    if operation == "swap":
        j = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
        return name, "".join(lines), [f"swap lines {i + 1} and {j + 1}"]
    lines[i] = draw(st.sampled_from(["", " ", "  ", "\t"])) + lines[i]
    return name, "".join(lines), [f"indent line {i + 1}"]


# --------------------------------------------------------------------------------------------
# --set overrides

ODD_RAW_VALUES = [
    "0x12C",
    "3_30",
    "yes",
    "no",
    "on",
    "off",
    "1:30",
    "[1, 2]",
    "{a: 1}",
    "{}",
    "[]",
    "~",
    "null",
    "",
    " ",
    ".inf",
    "-.inf",
    ".nan",
    "1e400",
    "1e-400",
    "1e308",
    "5e-324",
    "-1",
    "0",
    "-0",
    "1" * 400,
    "9223372036854775808",
    "0o17",
    "0b101",
    "+1",
    "- 1",
    "2026-02-30",
    "2026-01-01",
    "2026-01-01T06:00:00",
    "12:30:00",
    "!!binary aGVsbG8=",
    "!!python/object:os.system ls",
    "!!python/name:os.system",
    "!!bool maybe",
    "!!timestamp soon",
    "!!set {a, b}",
    "? [1, 2]\n: 3",
    "[1, 2]: 3",
    "&a 1",
    "*a",
    "&a [*a]",
    '"unterminated',
    "{",
    "key: value",
    "a=b",
    "---",
    "a\nb",
    "'line\n\n  break'",
    "!!binary |\n  aGVsbG8=",
    "x" * 100_000,
    "é",
]


def _override_keys(name):
    document = BASES[name]
    return [
        ".".join(p)
        for p, _ in paths(document)
        if p and all(isinstance(k, str) and re.fullmatch(r"[A-Za-z0-9_-]+", k) for k in p)
    ]


ODD_OVERRIDE_KEYS = [
    "sweep.orbit.altitude_km",
    "sweep.simulation.horizon_s",
    "sweep",
    "cases",
    "cases.label",
    "name",
    "kind",
    "description",
    "orbit",
    "orbit.altitude_km.deep",
    "orbit.altitude_km.x.y",
    "kind.x",
    "a..b",
    ".a",
    "a.",
    "",
    " orbit.altitude_km ",
    "x" * 1000,
    "é",
    "orbit altitude",
]


@st.composite
def overrides(draw, name):
    """A list of ``--set`` texts for study ``name``."""
    result = []
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(_override_keys(name)) | st.sampled_from(ODD_OVERRIDE_KEYS))
        value = draw(
            st.sampled_from(ODD_RAW_VALUES)
            | scalars.map(
                lambda v: yaml.safe_dump(v, default_flow_style=True, width=10**6).removesuffix("\n...\n").strip()
            )
            | st.text(max_size=20)
        )
        text = draw(st.sampled_from([f"{key}={value}", f"{key}={value}", f"{key}", f"{key}=={value}"]))
        result.append(text)
    return result


# --------------------------------------------------------------------------------------------
# The property

#: One part of a dotted key as the user wrote it (``altitude_km``, ``rates[0]``, ``1``, ``é``, ``my key``): words
#: without '.' or ': ', spaces between them; or, for a key that holds a dot, ': ', a line break or surrounding
#: blanks, the key quoted as Python's repr (:func:`aerostab.study.errors.shown_key`).
_WORDS = r"(?:[^\s:.]|:(?! ))+(?: +(?:[^\s:.]|:(?! ))+)*"
_QUOTED = r"'(?:[^'\\]|\\.)*'" + "|" + r'"(?:[^"\\]|\\.)*"'
_SEGMENT = rf"(?:{_WORDS}|{_QUOTED})"
_KEY = rf"{_SEGMENT}(?:\.{_SEGMENT})*"
_CASE = r"(?:(?:cases\[\d+\]|sweep) \(.*\): )?"
_WHERE = rf"{_CASE}(?:{_KEY}|\(top level\)|--set .*?)"


def problem_line_pattern(source: str | None) -> re.Pattern:
    where = _WHERE if source is None else rf"(?:{re.escape(source)}|{_WHERE})"
    return re.compile(rf"^{where}: \S")


class ValidationTimeout(BaseException):
    """Raised by SIGALRM when one validation runs past its budget (not an Exception: the CLI cannot swallow it)."""


def _address_space() -> int:
    """This process's virtual memory size [bytes] (0 where /proc is not there)."""
    try:
        status = Path("/proc/self/status").read_text()
    except OSError:
        return 0
    match = re.search(r"^VmSize:\s+(\d+) kB", status, re.M)
    return int(match[1]) * 1024 if match else 0


@contextlib.contextmanager
def time_budget(what: str, seconds: float = TIME_BUDGET_S, memory: int = MEMORY_BUDGET):
    """At most ``seconds`` (SIGALRM) and ``memory`` more bytes of address space (RLIMIT_AS) for one validation.

    A study that makes the validation allocate without bound (aliases expanded, huge sweeps) then fails
    as a MemoryError — the CLI's "internal error" — instead of taking the machine's memory.
    """

    def _expired(signum, frame):
        raise ValidationTimeout(f"validation took more than {seconds} s: {what}")

    limits = resource.getrlimit(resource.RLIMIT_AS)
    used = _address_space()
    if used and memory:
        cap = used + memory
        if limits[1] != resource.RLIM_INFINITY:
            cap = min(cap, limits[1])
        resource.setrlimit(resource.RLIMIT_AS, (cap, limits[1]))
    previous = signal.signal(signal.SIGALRM, _expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    start = time.perf_counter()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        resource.setrlimit(resource.RLIMIT_AS, limits)
    elapsed = time.perf_counter() - start
    assert elapsed < seconds, f"validation took {elapsed:.1f} s: {what}"


def _note(text: str) -> None:
    """``hypothesis.note`` inside a @given test; nothing in a plain test (its messages say it)."""
    with contextlib.suppress(InvalidArgument):
        note(text)


def check_issues(issues, source=None):
    """Every issue is one line starting with a dotted key or a location."""
    assert issues, "StudyError without issues"
    pattern = problem_line_pattern(source)
    for issue in issues:
        assert isinstance(issue, str), f"issue is not a string: {issue!r}"
        assert "\n" not in issue, f"problem spans several lines: {issue!r:.500}"
        assert pattern.match(issue), f"problem line does not start with a dotted key or a location: {issue!r:.500}"


def check_mapping(document, what: str, overrides_=()):
    """load_study on a mapping: a valid study, or StudyError with well-formed issues; nothing else."""
    _note(what)
    try:
        with time_budget(what):
            load_study(document, overrides_)
    except StudyError as error:
        check_issues(error.issues)


def check_cli(capsys, path: Path, overrides_=(), what: str = ""):
    """``aerostab validate PATH --set ...``: exit 0, or 2 with well-formed problem lines; never 1."""
    argv = ["validate", str(path), *(f"--set={text}" for text in overrides_)]
    _note(f"{what}\nargv = {argv!r:.2000}")
    capsys.readouterr()
    with time_budget(what):
        status = main(argv)
    out, err = capsys.readouterr()
    shown = f"status {status}\nstdout: {out[:2000]}\nstderr: {err[:4000]}"
    assert "internal error" not in out + err, shown
    assert "Traceback" not in out + err, shown
    assert status in (0, 2), shown
    if status == 0:
        assert "valid" in out, shown
        return
    lines = err.rstrip("\n").split("\n")
    header = re.fullmatch(
        r"aerostab: (?:(?P<source>.*): )?(?P<count>\d+) problems? (?:in|with) [^;]*; nothing was run:", lines[0]
    )
    assert header, f"no problem header on stderr\n{shown}"
    problems = lines[1:]
    assert len(problems) == int(header["count"]), f"one line per problem expected\n{shown}"
    pattern = problem_line_pattern(str(path))
    for line in problems:
        assert pattern.match(line), (
            f"problem line does not start with a dotted key or a location: {line!r:.500}\n{shown}"
        )


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def write(folder: Path, name: str, text: str | bytes) -> Path:
    path = folder / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def describe(name, done) -> str:
    return f"study {name}: " + "; ".join(done)


# --------------------------------------------------------------------------------------------
# Sanity: the starting points are valid, also after a YAML round trip of the mapping


@pytest.mark.parametrize("name", STUDY_NAMES)
def test_studies_and_their_round_trips_are_valid(name, capsys, fuzz_dir):
    load_study(STUDIES_DIR / name)
    load_study(copy.deepcopy(BASES[name]))
    path = write(fuzz_dir, "round_trip.yaml", dump(BASES[name]))
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err
    assert main(["validate", str(write(fuzz_dir, "nodes.yaml", serialize(represent(BASES[name]))))]) == 0


# --------------------------------------------------------------------------------------------
# Deterministic sweeps: every other kind, null / missing / wrong sections


@pytest.mark.parametrize("name", STUDY_NAMES)
def test_every_kind(name):
    for kind in KINDS:
        document = copy.deepcopy(BASES[name])
        document["kind"] = kind
        check_mapping(document, f"study {name}: kind = {kind!r}")


@pytest.mark.parametrize("name", STUDY_NAMES)
def test_null_missing_and_mistyped_sections(name):
    for key in BASES[name]:
        for value in (None, "<missing>", [], "", 0, [BASES[name][key]]):
            document = copy.deepcopy(BASES[name])
            if value == "<missing>":
                del document[key]
            else:
                document[key] = value
            check_mapping(document, f"study {name}: {key} = {value!r:.100}")


# --------------------------------------------------------------------------------------------
# Whole files: non-mapping documents, YAML oddities, unreadable files

WHOLE_TEXTS = {
    "empty": "",
    "newline": "\n",
    "comment only": "# nothing here\n",
    "document start": "---\n",
    "document end": "...\n",
    "null": "~\n",
    "integer": "42\n",
    "huge integer": "1" * 400 + "\n",
    "float": "1e400\n",
    "string": "'study'\n",
    "list": "[1, 2]\n",
    "block list": "- name: x\n- kind: trajectory\n",
    "binary": "!!binary aGVsbG8=\n",
    "python object": "!!python/object:os.system ls\n",
    "python apply": "!!python/object/apply:os.system [ls]\n",
    "set": "!!set {name, kind}\n",
    "omap": "!!omap [name: x, kind: trajectory]\n",
    "two documents": "name: a\nkind: trajectory\n---\nname: b\n",
    "BOM": "\ufeffname: x\nkind: trajectory\n",
    "tab indentation": "name: x\norbit:\n\taltitude_km: 330\n",
    "unclosed flow": "name: [x\n",
    "NUL": "name: x\x00\n",
    "NEL": "name: x\x85kind: y\n",
    "YAML directive": "%YAML 1.1\n---\nname: x\n",
    "unknown directive version": "%YAML 2.0\n---\nname: x\n",
    "TAG directive": "%TAG !e! tag:example.com,2000:\n---\nname: !e!x y\n",
    "undefined alias": "name: *nope\n",
    "recursive list": "name: &a [*a]\n",
    "recursive mapping": "orbit: &a {altitude_km: 330, self: *a}\n",
    "list key": "? [1, 2]\n: 3\n",
    "flow list key": "[1, 2]: 3\n",
    "mapping key": "{a: 1}: 3\n",
    "set key": "? !!set {a}\n: 3\n",
    "binary key": "!!binary aGk=: 3\n",
    "null key": "~: 3\n",
    "date key": "2026-01-01: 3\n",
    "alias key": "a: &k [1]\n*k : 2\n",
    "merge of a scalar": "a: &s 1\nb:\n  <<: *s\n",
    "merge at top": "base: &b {name: x, kind: trajectory}\n<<: *b\n",
    "duplicate top key": "name: a\nname: b\n",
    "bad bool tag": "name: !!bool maybe\n",
    "bad timestamp tag": "name: !!timestamp soon\n",
    "bad int tag": "name: !!int abc\n",
    "impossible date": "orbit: {epoch: 2026-02-30}\n",
    "deep list": "name: " + "[" * 5000 + "]" * 5000 + "\n",
    "deep mapping": "name: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n",
    "deep block": "".join("  " * i + f"k{i}:\n" for i in range(1500)) + "  " * 1500 + "v\n",
    "billion laughs": "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 10)}]\n" for i in range(8)),
    "long line": "name: " + "x" * 200_000 + "\n",
    "many keys": "".join(f"k{i}: {i}\n" for i in range(5000)),
    "empty key": "name: x\n'': 1\n",
    "key over two lines": "name: x\n? 'two\n\n  lines'\n: 1\n",
    "string over two lines in a list": "name: ['line\n\n  break']\n",
    "binary in a list": "name: [!!binary aGVsbG8=]\n",
}


@pytest.mark.parametrize("label", list(WHOLE_TEXTS))
def test_whole_files(label, capsys, fuzz_dir):
    check_cli(capsys, write(fuzz_dir, "whole.yaml", WHOLE_TEXTS[label]), what=label)


@pytest.mark.parametrize(
    "label, content",
    [
        ("invalid UTF-8", b"name: \xff\xfe\n"),
        ("UTF-16", "name: x\nkind: trajectory\n".encode("utf-16")),
        ("latin-1", "name: caf\xe9\n".encode("latin-1")),
    ],
)
def test_undecodable_files(label, content, capsys, fuzz_dir):
    check_cli(capsys, write(fuzz_dir, "bytes.yaml", content), what=label)


def test_missing_file_and_directory(capsys, fuzz_dir):
    check_cli(capsys, fuzz_dir / "does-not-exist.yaml", what="missing file")
    check_cli(capsys, fuzz_dir, what="a directory")


@pytest.mark.parametrize("value", ODD_RAW_VALUES, ids=lambda value: repr(value)[:24])
@pytest.mark.parametrize("key", ["orbit.altitude_km", "orbit.altitude_km.deep", "sweep.orbit.altitude_km", "a..b"])
def test_odd_override_values(key, value, capsys):
    """Every odd ``--set`` VALUE (``0x12C``, ``3_30``, ``yes``, ``1:30``, ``[1, 2]``, tags, a long string, ...)."""
    check_cli(capsys, STUDIES_DIR / "quickstart.yaml", [f"{key}={value}"], what=f"--set {key}={value!r:.100}")


def test_deep_mappings():
    for depth in (100, 1000, 5000):
        document = copy.deepcopy(BASES["quickstart.yaml"])
        document["orbit"]["altitude_km"] = nested(depth)
        check_mapping(document, f"orbit.altitude_km nested {depth} deep (mappings)")
        document["orbit"]["altitude_km"] = nested(depth, mapping=False)
        check_mapping(document, f"orbit.altitude_km nested {depth} deep (lists)")


def test_large_sweeps_and_cases():
    """Many cases must be refused (or validated) within the budget, not hang."""
    document = copy.deepcopy(BASES["quickstart.yaml"])
    document["sweep"] = {
        "orbit.altitude_km": list(range(200, 400)),
        "initial.alpha0_deg": list(range(0, 100)),
        "simulation.horizon_s": list(range(100, 200)),
    }
    check_mapping(document, "sweep of 200 x 100 x 100 values")
    document = copy.deepcopy(BASES["quickstart.yaml"])
    document["cases"] = [{"label": f"c{i}"} for i in range(100_000)]
    check_mapping(document, "100000 cases")


# --------------------------------------------------------------------------------------------
# The fuzz: mappings, YAML files, YAML-specific text, damaged text, --set overrides


def _fuzz_mapping(case):
    name, document, done = case
    if not isinstance(document, dict):  # load_study takes a path or a mapping; other documents: the file tests
        return
    check_mapping(document, describe(name, done))


def _fuzz_file(capsys, fuzz_dir, case):
    name, document, done = case
    try:
        text = dump(document)
    except (yaml.YAMLError, RecursionError):  # e.g. a mixed-type key order the dumper cannot write
        return
    check_cli(capsys, write(fuzz_dir, "mutated.yaml", text), what=describe(name, done))


def _fuzz_yaml(capsys, fuzz_dir, case):
    name, text, done = case
    _note(f"YAML text:\n{text[:5000]}")
    check_cli(capsys, write(fuzz_dir, "yaml.yaml", text), what=describe(name, done))


def _fuzz_overrides(capsys, data):
    name = data.draw(st.sampled_from(STUDY_NAMES), label="study")
    texts = data.draw(overrides(name), label="--set")
    check_cli(capsys, STUDIES_DIR / name, texts, what=f"study {name}: --set {texts!r:.2000}")
    check_mapping(copy.deepcopy(BASES[name]), f"study {name} (mapping): --set {texts!r:.2000}", texts)


@FAST
@given(case=mutated_studies(documents=False))
def test_fuzz_mappings(case):
    _fuzz_mapping(case)


@FAST
@given(case=mutated_studies())
def test_fuzz_yaml_files(capsys, fuzz_dir, case):
    _fuzz_file(capsys, fuzz_dir, case)


@FAST
@given(case=yaml_texts())
def test_fuzz_yaml_features(capsys, fuzz_dir, case):
    _fuzz_yaml(capsys, fuzz_dir, case)


@FAST
@given(case=damaged_texts())
def test_fuzz_damaged_texts(capsys, fuzz_dir, case):
    _fuzz_yaml(capsys, fuzz_dir, case)


@FAST
@given(data=st.data())
def test_fuzz_overrides(capsys, data):
    _fuzz_overrides(capsys, data)


@pytest.mark.slow
@SLOW
@given(case=mutated_studies(max_mutations=8, documents=False))
def test_fuzz_mappings_slow(case):
    _fuzz_mapping(case)


@pytest.mark.slow
@SLOW
@given(case=mutated_studies(max_mutations=8))
def test_fuzz_yaml_files_slow(capsys, fuzz_dir, case):
    _fuzz_file(capsys, fuzz_dir, case)


@pytest.mark.slow
@SLOW
@given(case=yaml_texts())
def test_fuzz_yaml_features_slow(capsys, fuzz_dir, case):
    _fuzz_yaml(capsys, fuzz_dir, case)


@pytest.mark.slow
@SLOW
@given(case=damaged_texts())
def test_fuzz_damaged_texts_slow(capsys, fuzz_dir, case):
    _fuzz_yaml(capsys, fuzz_dir, case)


@pytest.mark.slow
@SLOW
@given(data=st.data())
def test_fuzz_overrides_slow(capsys, data):
    _fuzz_overrides(capsys, data)
