"""The loader never crashes: every malformed study file or ``--set`` is a StudyError naming the key.

YAML is read as YAML 1.2 (integers, floats, booleans); merge keys work; aliases cannot blow the
document up; structures that are not a study (keys that are lists or not strings, deep nesting)
are named; the study path must be a regular file of sane size; cases and sweep are checked
before they are expanded. Each test states the exact key and message start, and lets any
exception other than StudyError fail it.
"""

import contextlib
import datetime
import math
import os
import signal
import time
import types

import pytest
import yaml

from aerostab import cli
from aerostab.study import StudyError, cases, load_study, loader, yaml_reading
from aerostab.study.errors import format_value
from aerostab.study.loader import MAX_CASES, MAX_DEPTH, MAX_VALUES, parse_override, parse_yaml

#: A valid trajectory study (as tests/study/conftest.py's) with placeholders for the keys under test.
STUDY_YAML = """\
name: test-yaml
kind: trajectory
spacecraft: {{preset: samsat-qb50}}
orbit: {{altitude_km: {altitude_km}, decay: {decay}, epoch: {epoch}}}
environment: {{corotation: false}}
initial: {{alpha0_deg: 15, rates: {{law: fixed, deg_s: {{x: 0.5, y: 0.8, z: 0.8}}}}}}
simulation: {{horizon_s: {horizon_s}}}
"""

VALID = dict(altitude_km="330", decay="false", epoch="2026-01-01", horizon_s="300")


def study_text(**changes) -> str:
    return STUDY_YAML.format(**{**VALID, **changes})


def issues_of(source, overrides=()) -> list[str]:
    """The issues of the StudyError that loading raises (any other exception fails the test)."""
    with pytest.raises(StudyError) as error:
        load_study(source, overrides)
    assert error.value.issues, "a StudyError without issues"
    for line in error.value.issues:
        assert "\n" not in line and len(line) < 400, f"one short line per issue, got {line!r:.500}"
    return error.value.issues


def yaml_issues(text: str) -> list[str]:
    with pytest.raises(StudyError) as error:
        parse_yaml(text, "f.yaml")
    return error.value.issues


@pytest.fixture
def write(tmp_path):
    def _write(text: str, name: str = "study.yaml"):
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return _write


@contextlib.contextmanager
def time_limit(seconds: int):
    """Fail instead of hanging (a FIFO's read, an expansion that never ends)."""

    def _alarm(signum, frame):
        raise TimeoutError(f"took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# --------------------------------------------------------------------------------------------
# 1. YAML 1.2 scalars


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("010", 10),  # YAML 1.1: octal 8
        ("0500", 500),  # YAML 1.1: 320
        ("+12", 12),
        ("-0", 0),
        ("00", 0),
        ("1:30", "1:30"),  # YAML 1.1: sexagesimal 90
        ("1:30.5", "1:30.5"),
        ("0x12C", "0x12C"),  # YAML 1.1: 300
        ("0o17", "0o17"),
        ("0b101", "0b101"),
        ("3_30", "3_30"),  # YAML 1.1: 330
        ("1_000.5", "1_000.5"),  # YAML 1.1: 1000.5
        ("yes", "yes"),  # YAML 1.1: true
        ("no", "no"),
        ("on", "on"),
        ("off", "off"),
        ("y", "y"),
        ("n", "n"),
        ("Yes", "Yes"),
        ("true", True),
        ("True", True),
        ("TRUE", True),
        ("false", False),
        ("False", False),
        ("FALSE", False),
        ("tRUE", "tRUE"),
        ("1e-11", 1e-11),
        ("2.5E3", 2500.0),
        ("-1e+2", -100.0),
        (".5", 0.5),
        ("-.5", -0.5),
        ("1.", 1.0),
        ("1e400", math.inf),
        (".inf", math.inf),
        ("-.Inf", -math.inf),
        ("+.INF", math.inf),
        ("null", None),
        ("~", None),
        ("", None),
        ("2026-01-01", datetime.date(2026, 1, 1)),
        ("=", "="),  # YAML 1.1's value key: a plain string
        ("'010'", "010"),
        ('"yes"', "yes"),
    ],
)
def test_scalars_are_read_as_yaml_1_2(text, expected):
    value = parse_yaml(f"a: {text}\n")["a"]
    assert value == expected and type(value) is type(expected)


def test_nan_is_still_a_float():
    assert all(math.isnan(v) for v in parse_yaml("a: [.nan, .NaN, .NAN]")["a"])


def test_safe_loader_itself_is_left_alone():
    """The resolvers are copied and filtered, not removed from SafeLoader's shared dicts."""
    assert yaml.safe_load("a: 010\nb: yes\nc: 0x12C\n") == {"a": 8, "b": True, "c": 300}
    for first, resolvers in yaml_reading._StudyLoader.yaml_implicit_resolvers.items():
        assert resolvers is not yaml.SafeLoader.yaml_implicit_resolvers.get(first)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("a: !!int 0x1\n", "'0x1' is not a decimal integer (line 1, column 4)"),
        ("a: !!float 1_0\n", "'1_0' is not a number (line 1, column 4)"),
        ("a: !!bool yes\n", "'yes' is not true or false (line 1, column 4)"),
        ("a: !!timestamp soon\n", "'soon' is not a date (line 1, column 4)"),
        ("a: 2026-02-30\n", "'2026-02-30' is not a date (day is out of range for month) (line 1, column 4)"),
        ("a: " + "1" * 5000 + "\n", "an integer of more than 4000 digits (line 1, column 4)"),
    ],
)
def test_explicit_tags_follow_the_same_rules(text, problem):
    assert yaml_issues(text) == [f"f.yaml: not valid YAML: {problem}"]
    assert parse_yaml("a: !!float 3\n") == {"a": 3.0}


def test_yaml_1_1_values_in_a_study_are_strings_and_refused(write):
    assert load_study(write(study_text(altitude_km="0500"))).first.orbit.altitude_km == 500.0
    issues = issues_of(write(study_text(decay="yes", horizon_s="1:30")))
    assert len(issues) == 2
    assert issues[0] == "orbit.decay: must be true or false, got 'yes'"
    assert issues[1].startswith("simulation.horizon_s: must be a number") and issues[1].endswith("got '1:30'")
    for text in ("0x12C", "3_30", "0o17"):
        [issue] = issues_of(write(study_text(altitude_km=text)))
        assert issue.startswith("orbit.altitude_km: must be a number") and issue.endswith(f"got '{text}'")


def test_dates_infinities_and_nulls_in_a_study(write):
    study = load_study(write(study_text(epoch="2026-03-20T12:00:00")))
    assert study.first.orbit.epoch == "2026-03-20T12:00:00"
    assert load_study(write(study_text(epoch="2026.5"))).first.orbit.epoch == 2026.5
    [issue] = issues_of(write(study_text(altitude_km=".inf")))
    assert issue.startswith("orbit.altitude_km: must be a finite number") and issue.endswith("got inf")
    [issue] = issues_of(write(study_text(decay="~")))
    assert issue == "orbit.decay: must be true or false, got null"


# --------------------------------------------------------------------------------------------
# 2. Merge keys, anchors, aliases


def test_merge_keys_merge_and_the_mapping_overrides():
    text = "base: &base {x: 1, y: 2}\na:\n  <<: *base\n  y: 3\n  z: 4\n"
    assert parse_yaml(text) == {"base": {"x": 1, "y": 2}, "a": {"x": 1, "y": 3, "z": 4}}
    # of a list of mappings the first wins; the mapping's own keys win over all
    assert parse_yaml("a: {<<: [{x: 1}, {x: 2, y: 3}], y: 4}\n") == {"a": {"x": 1, "y": 4}}
    # a merged mapping that itself merges, used twice
    text = "b: &b {x: 1}\nc: &c {<<: *b, x: 2, y: 2}\nd: {<<: *c, z: 3}\ne: {<<: *c}\n"
    assert parse_yaml(text)["d"] == {"x": 2, "y": 2, "z": 3} and parse_yaml(text)["e"] == {"x": 2, "y": 2}


def test_merge_keys_keep_duplicates_an_error():
    [issue] = yaml_issues("base: &base {x: 1}\na:\n  <<: *base\n  y: 1\n  y: 2\n")
    assert issue == "f.yaml: not valid YAML: duplicate key 'y' (first at line 4) (line 5, column 3)"
    [issue] = yaml_issues("a: {<<: &m {x: 1, x: 2}}\n")  # inside a mapping that is only merged
    assert issue.startswith("f.yaml: not valid YAML: duplicate key 'x'")
    [issue] = yaml_issues("a: &s 1\nb:\n  <<: *s\n")
    assert issue.startswith(
        "f.yaml: not valid YAML: expected a mapping or list of mappings for merging, but found scalar"
    )


def test_a_study_with_anchors_and_merge_keys(write):
    text = study_text() + (
        "cases:\n"
        "  - label: slow\n"
        "    initial: {alpha0_deg: 15, rates: &rates {law: fixed, frame: inertial, deg_s: {x: 0.5, y: 0.8, z: 0.8}}}\n"
        "  - label: fast\n"
        "    initial:\n"
        "      alpha0_deg: &alpha0 20\n"
        "      rates: {<<: *rates, deg_s: {x: 2.0, y: 0.8, z: 0.8}}\n"
        "  - label: same\n"
        "    initial: {alpha0_deg: *alpha0, rates: *rates}\n"
    )
    study = load_study(write(text))
    assert [case.study.initial.rates.deg_s.x for case in study.cases] == [0.5, 2.0, 0.5]
    assert [case.study.initial.rates.frame for case in study.cases] == ["inertial"] * 3
    assert [case.study.initial.alpha0_deg for case in study.cases] == [15.0, 20.0, 20.0]


def test_billion_laughs_is_refused_quickly(write):
    text = 'a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n'
    for level in range(1, 10):  # 9**10 values once expanded
        previous, name = chr(ord("a") + level - 1), chr(ord("a") + level)
        text += f"{name}: &{name} [{', '.join(['*' + previous] * 9)}]\n"
    started = time.perf_counter()
    with time_limit(30):
        assert yaml_issues(text) == [
            f"(top level): has more than {MAX_VALUES} values (aliases counted at each use); a study has a few hundred"
        ]
        assert issues_of(write(text))[0].startswith("(top level): has more than")
    assert time.perf_counter() - started < 10


@pytest.mark.parametrize(
    ("text", "key"),
    [("name: &a [*a]\n", "name[0][0][0]"), ("orbit: &a {altitude_km: 330, self: *a}\n", "orbit.self.self.self")],
)
def test_an_alias_inside_its_own_anchor_is_refused(text, key):
    [issue] = yaml_issues(text)
    assert issue.startswith(f"{key}: nested too deeply: more than {MAX_DEPTH} levels below the top")


# --------------------------------------------------------------------------------------------
# 3. Structures that are not a study


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("? [1, 2]\n: 3\n", "line 1, column 3"),
        ("[1, 2]: 3\n", "line 1, column 1"),
        ("orbit:\n  {a: 1}: 3\n", "line 2, column 3"),
        ("? !!set {a}\n: 3\n", "line 1, column 3"),
    ],
)
def test_unhashable_keys_are_named_with_their_place(text, where):
    assert yaml_issues(text) == [
        f"f.yaml: not valid YAML: found a list or mapping used as a key (keys must be strings) ({where})"
    ]


@pytest.mark.parametrize("opening", ["[", "{a: "])
def test_deep_nesting_is_refused_before_recursion(opening):
    closing = "]" if opening == "[" else "}"
    for depth in (MAX_DEPTH + 1, 5000):
        [issue] = yaml_issues("a: " + opening * depth + closing * depth + "\n")
        assert issue.startswith(f"f.yaml: not valid YAML: nested too deeply (more than {MAX_DEPTH} levels) (line 1")
    assert parse_yaml("a: " + "[" * (MAX_DEPTH - 2) + "]" * (MAX_DEPTH - 2))  # within the cap


def test_deep_mappings_from_python_are_refused(base_study):
    deep = value = {}
    for _ in range(5000):
        value["a"] = {}
        value = value["a"]
    base_study["orbit"] = {"altitude_km": deep}
    [issue] = issues_of(base_study)
    assert issue.startswith("orbit.altitude_km.a.a: nested too deeply")
    loop: list = []
    loop.append(loop)
    base_study["orbit"] = {"altitude_km": loop}
    assert issues_of(base_study)[0].startswith("orbit.altitude_km[0][0]: nested too deeply")
    # dotted keys count as levels too
    base_study["orbit"] = {".".join(["a"] * MAX_DEPTH): 1}
    assert issues_of(base_study)[0].startswith("orbit.a.a.a: nested too deeply")


@pytest.mark.parametrize(
    ("text", "issue"),
    [
        ("1: 2\n", "(top level): keys must be strings, got 1"),
        ("orbit: {1: 2}\n", "orbit: keys must be strings, got 1"),
        ("orbit: {altitude_km: 330, ~: 2}\n", "orbit: keys must be strings, got null"),
        ("initial: {rates: {true: 1}}\n", "initial.rates: keys must be strings, got true"),
        ("orbit: {2026-01-01: 1}\n", "orbit: keys must be strings, got 2026-01-01"),
        ("!!binary aGk=: 3\n", "(top level): keys must be strings, got !!binary | aGk="),
        ("cases: [{label: a, 1: 2}]\n", "cases[0]: keys must be strings, got 1"),
        ("sweep: {orbit: {1: [2]}}\n", "sweep.orbit: keys must be strings, got 1"),
        ("sweep: {orbit.altitude_km: [{1: 2}]}\n", "sweep.orbit.altitude_km[0]: keys must be strings, got 1"),
    ],
)
def test_keys_that_are_not_strings_are_named_at_any_depth(write, text, issue):
    assert issues_of(write(text)) == [issue]


def test_non_string_keys_of_a_python_mapping(base_study):
    base_study["orbit"] = {"altitude_km": 330, 7: 1}
    assert issues_of(base_study) == ["orbit: keys must be strings, got 7"]
    assert issues_of({1: "x"}) == ["(top level): keys must be strings, got 1"]
    assert issues_of([]) == ["study: must be a mapping of sections (name, kind, ...) or a study file's path, got []"]


@pytest.mark.parametrize(
    ("text", "issue"),
    [
        ("orbit: !!python/object:os.system x\n", "could not determine a constructor for the tag"),
        ("orbit: !!python/name:os.system\n", "could not determine a constructor for the tag"),
        ("orbit: !custom x\n", "could not determine a constructor for the tag '!custom'"),
        ("a: b\n---\nc: d\n", "expected a single document in the stream"),
        ("name: x\x00\n", "unacceptable character #x0000: special characters are not allowed (line 1, column 8)"),
    ],
)
def test_unsafe_tags_and_bad_streams_are_refused(write, text, issue):
    path = write(text)
    [line] = issues_of(path)
    assert line.startswith(f"{path}: not valid YAML: ") and issue in line


@pytest.mark.parametrize(
    ("text", "issue"),
    [
        ("name: !!binary aGk=\n", "name: is binary data (!!binary), which no study key takes"),
        (
            "orbit: {altitude_km: !!binary aGk=}\n",
            "orbit.altitude_km: is binary data (!!binary), which no study key takes",
        ),
    ],
)
def test_binary_data_is_named(write, text, issue):
    assert issues_of(write(text)) == [issue]


@pytest.mark.parametrize(
    ("changes", "key", "got"),
    [
        (dict(altitude_km="!!set {330}"), "orbit.altitude_km: must be a number", "got !!set {330: null}"),
        (dict(altitude_km="!!timestamp 2026-01-01"), "orbit.altitude_km: must be a number", "got 2026-01-01"),
        (dict(altitude_km="!!omap [a: 1]"), "orbit.altitude_km: must be a number", "got [[a, 1]]"),
        (dict(decay="!!set {true}"), "orbit.decay: must be true or false", "got !!set {true: null}"),
        (dict(epoch="!!set {a}"), "orbit.epoch: must be a date", "got !!set {a: null}"),
        (dict(horizon_s="!!binary aGk="), "simulation.horizon_s: is binary data", "which no study key takes"),
    ],
)
def test_odd_tags_in_odd_places_are_validation_errors(write, changes, key, got):
    [issue] = issues_of(write(study_text(**changes)))
    assert issue.startswith(key) and issue.endswith(got)


def test_a_timestamp_epoch_with_a_time_zone_validates(write):
    study = load_study(write(study_text(epoch="!!timestamp 2026-01-01T06:00:00+05:00")))
    assert study.first.orbit.epoch == "2026-01-01T06:00:00+05:00"


# --------------------------------------------------------------------------------------------
# 4. --set


@pytest.mark.parametrize("text", ["0x12C", "3_30", "1:30", "0o17"])
def test_set_numbers_are_yaml_1_2(base_study, text):
    assert parse_override(f"orbit.altitude_km={text}") == ("orbit.altitude_km", text)
    [issue] = issues_of(base_study, [f"orbit.altitude_km={text}"])
    assert issue.startswith("orbit.altitude_km: must be a number") and issue.endswith(f"got '{text}'")
    assert load_study(base_study, ["orbit.altitude_km=0400"]).first.orbit.altitude_km == 400.0


@pytest.mark.parametrize(
    ("override", "issue"),
    [
        (
            "orbit.altitude_km.x=1",
            "--set orbit.altitude_km.x=1: orbit.altitude_km is not a mapping, so it has no key 'x', got 330",
        ),
        ("name.x=1", "--set name.x=1: name is not a mapping, so it has no key 'x', got 'test-trajectory'"),
        (
            "initial.rates.law.a.b=1",
            "--set initial.rates.law.a.b=1: initial.rates.law is not a mapping, so it has no key 'a', got 'fixed'",
        ),
        (
            "environment.corotation.x=1",
            "--set environment.corotation.x=1: environment.corotation is not a mapping, so it has no key 'x', "
            "got false",
        ),
    ],
)
def test_set_under_a_value_that_is_not_a_mapping(base_study, override, issue):
    assert issues_of(base_study, [override]) == [issue]


def test_set_under_a_sweep_that_is_not_a_mapping(base_study):
    base_study["sweep"] = [1]
    assert issues_of(base_study, ["sweep.orbit.altitude_km=[300]"]) == [
        "--set sweep.orbit.altitude_km=[300]: sweep is not a mapping, got [1]"
    ]


def test_set_huge_and_deep_values(base_study):
    long_text = "a" * 10**6
    with time_limit(60):
        study = load_study(base_study, [f"description={long_text}"])
        assert study.first.description == long_text
        [issue] = issues_of(base_study, [f"orbit.altitude_km={long_text}"])
        assert issue.startswith("orbit.altitude_km: must be a number") and issue.endswith("...")
        [issue] = issues_of(base_study, [f"{long_text}=1"])
        assert issue == f"--set {'a' * 77}...: the key has more than {MAX_DEPTH} parts or 1000 characters"
        [issue] = issues_of(base_study, [".".join(["orbit"] * 5000) + "=1"])
        assert issue.endswith(f": the key has more than {MAX_DEPTH} parts or 1000 characters")
        [issue] = issues_of(base_study, ["orbit.altitude_km=" + "[" * 5000 + "]" * 5000])
        assert (
            issue.startswith("--set orbit.altitude_km=[[[[") and "VALUE is not valid YAML (nested too deeply" in issue
        )
        # within the YAML cap, but too deep under its key
        [issue] = issues_of(base_study, ["orbit.altitude_km=" + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1)])
        assert (
            issue.startswith("--set orbit.altitude_km=[[[[") and ": orbit.altitude_km[0][0]: nested too deeply" in issue
        )
        [issue] = issues_of(base_study, ["orbit={1: 2}"])
        assert issue == "--set orbit={1: 2}: orbit: keys must be strings, got 1"


# --------------------------------------------------------------------------------------------
# 5. The study path


def test_a_fifo_is_refused_without_waiting(tmp_path, capsys):
    fifo = tmp_path / "study.yaml"
    os.mkfifo(fifo)
    with time_limit(20):
        assert issues_of(fifo) == [f"{fifo}: is a FIFO, not a study file (a YAML file)"]
        assert cli.main(["validate", str(fifo)]) == 2
    assert f"{fifo}: is a FIFO, not a study file (a YAML file)" in capsys.readouterr().err


def test_directories_devices_and_huge_files_are_refused(tmp_path, write):
    assert issues_of(tmp_path) == [f"{tmp_path}: is a directory, not a study file (a YAML file)"]
    if os.path.exists("/dev/zero"):
        with time_limit(20):
            assert issues_of("/dev/zero") == ["/dev/zero: is a character device, not a study file (a YAML file)"]
    big = tmp_path / "big.yaml"
    with open(big, "wb") as handle:  # sparse: no 10 MB written
        handle.truncate(yaml_reading.MAX_FILE_BYTES + 1)
    assert issues_of(big) == [f"{big}: is larger than 10 MB; a study file is a few kB"]
    assert issues_of(tmp_path / "none.yaml") == [f"{tmp_path / 'none.yaml'}: no such study file"]
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("name: caf\xe9\n".encode("latin-1"))
    [issue] = issues_of(bad)
    assert issue.startswith(f"{bad}: cannot be read (not UTF-8 text:")
    link = tmp_path / "link.yaml"
    link.symlink_to(write(study_text()))
    assert load_study(link).name == "test-yaml"


# --------------------------------------------------------------------------------------------
# 6. Cases and sweep


@pytest.mark.parametrize(
    ("extra", "issue"),
    [
        ({"sweep": None}, "sweep: must be a mapping of dotted keys to lists of values, got null"),
        ({"cases": None}, "cases: must be a non-empty list of cases (label + overrides), got null"),
        ({"sweep": {"orbit": {}}}, "sweep.orbit: must be a non-empty list of values, got {}"),
        (
            {"sweep": {"orbit": {"altitude_km": [300], "x": {}}}},
            "sweep.orbit.x: must be a non-empty list of values, got {}",
        ),
        ({"sweep": {}}, "sweep: must be a mapping of dotted keys to lists of values, got {}"),
    ],
)
def test_null_and_empty_cases_and_sweep_are_refused(base_study, extra, issue):
    assert issues_of({**base_study, **extra}) == [issue]


def test_astronomical_sweeps_are_refused_before_expansion(base_study, monkeypatch):
    def product(*args):
        raise AssertionError("the combinations were formed")

    monkeypatch.setattr(cases, "itertools", types.SimpleNamespace(product=product, islice=cases.itertools.islice))
    base_study["sweep"] = {f"initial.rates.deg_s.{axis}": list(range(10)) for axis in "xyz"}
    base_study["sweep"].update({f"orbit.k{i}": list(range(10)) for i in range(3)})
    with time_limit(20):
        assert issues_of(base_study) == [
            "sweep: its 10 × 10 × 10 × 10 × 10 × 10 values make 1000000 cases, more than the 10000 a study may have "
            "(each is validated and run on its own)"
        ]
    base_study["sweep"] = {"orbit.altitude_km": list(range(300, 800))}
    base_study["cases"] = [{"label": f"c{i}"} for i in range(30)]
    assert issues_of(base_study) == [
        "sweep: its 500 combinations times the 30 cases make 15000 cases, more than the 10000 a study may have "
        "(each is validated and run on its own)"
    ]
    base_study.pop("sweep")
    base_study["cases"] = [{"label": f"c{i}"} for i in range(100_000)]
    with time_limit(30):
        assert issues_of(base_study) == [
            "cases: has 100000 cases, more than the 10000 a study may have (each is validated and run on its own)"
        ]


def test_the_case_cap_counts_cases_times_sweep(base_study, monkeypatch):
    monkeypatch.setattr(cases, "MAX_CASES", 4)
    base_study["cases"] = [{"label": "a"}, {"label": "b"}]
    base_study["sweep"] = {"orbit.altitude_km": [300, 400]}
    assert len(load_study(base_study).cases) == 4
    base_study["sweep"] = {"orbit.altitude_km": [300, 350, 400]}
    assert issues_of(base_study)[0].startswith("sweep: its 3 combinations times the 2 cases make 6 cases")
    assert MAX_CASES == 10_000


def test_numbers_beyond_float_and_c_long_in_a_sweep(write):
    values = "[1e400, -1e400, 100000000000000000000000000000000000000000, 18446744073709551616, -9223372036854775809]"
    issues = issues_of(write(study_text() + f"sweep: {{orbit.altitude_km: {values}}}\n"))
    assert len(issues) == 5
    assert issues[0] == (
        "sweep (orbit.altitude_km=inf): orbit.altitude_km: must be a finite number (between 100 and 1200), got inf"
    )
    assert issues[3].startswith("sweep (orbit.altitude_km=18446744073709551616): orbit.altitude_km: must be between")
    assert issues[4].startswith("sweep (orbit.altitude_km=-9223372036854775809): orbit.altitude_km: must be between")


def test_labels_of_huge_values_are_cut_before_they_are_formatted():
    small = [1.5, "a", {"b": [1, 2]}]
    assert loader.format_label_value(small) == format_value(small, limit=60)
    huge = [list(range(1000)) for _ in range(1000)]
    started = time.perf_counter()
    assert loader.format_label_value(huge) == format_value([list(range(100))], limit=60)
    assert loader.format_label_value(list(range(10**6))) == format_value(list(range(40)), limit=60)
    assert time.perf_counter() - started < 5
