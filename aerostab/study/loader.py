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

The file is read by :mod:`aerostab.study.yaml_reading`, overrides and merging are
:mod:`aerostab.study.merging`, cases and sweeps :mod:`aerostab.study.cases`.
"""

import dataclasses
import os
from collections.abc import Iterable, Mapping

from pydantic import BaseModel, ValidationError

from aerostab.study.cases import (  # noqa: F401 - re-exported: the loader's public names
    _ABSENT,
    FIXED_KEYS,
    MAX_CASES,
    CaseSpec,
    expand_cases,
    format_label_value,
)
from aerostab.study.cross_checks import resolve_spacecraft, semantic_issues
from aerostab.study.errors import (
    StudyError,
    format_value,
    issues_from_validation_error,
    join_issue,
    unwrap_annotation,
)
from aerostab.study.kinds import KINDS, StudyKind
from aerostab.study.limits import CONFIRM_KEY, size_issues
from aerostab.study.merging import (  # noqa: F401
    DISCRIMINATOR_KEYS,
    apply_overrides,
    deep_merge,
    diff,
    expand_dotted,
    flatten_sweep,
    nest,
    parse_override,
    plain,
)
from aerostab.study.schema import (
    CASE_KEYS,
    COMMON_SECTIONS,
    StudyBase,
    StudyHeader,
)
from aerostab.study.yaml_reading import (  # noqa: F401
    MAX_DEPTH,
    MAX_FILE_BYTES,
    MAX_VALUES,
    _one_line,
    parse_yaml,
    read_study_file,
    structure_issues,
)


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
    if sections.get("spacecraft") is not None:  # preset + overrides → values, checked: the one time
        resolved, problems = resolve_spacecraft(sections["spacecraft"])
        issues += problems
        if resolved is not None:
            sections["spacecraft"] = resolved
    issues += semantic_issues(sections, taken=set(_section_models(model)))
    if kind is not None:
        issues += kind.check(sections)
    if issues:
        return None, issues
    if getattr(study, "spacecraft", None) is None:
        return study, []
    return study.model_copy(update={"spacecraft": sections["spacecraft"]}), []


def _given(mapping: Mapping, path: str) -> bool:
    """Whether the dotted ``path`` (list indices dropped) names a key written in ``mapping``."""
    node = mapping
    for part in path.split("."):
        part = part.split("[")[0]
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


def base_value_issues(base: Mapping, kind: StudyKind | None) -> list[tuple[str, str]]:
    """Wrong values written in the base of a study with cases or a sweep, even where every case overrides them.

    Only the values' own types and ranges: a key the base leaves out (each case gives it) or a
    check across keys (the cases change them) is not a problem of the base.
    """
    model = kind.study_model if kind is not None else StudyBase
    try:
        model.model_validate(dict(base))
        return []
    except ValidationError as error:
        pairs = issues_from_validation_error(error, model, top_level_extra=CASE_KEYS)
    return [(path, message) for path, message in pairs if message != "required key is missing" and _given(base, path)]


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
    if has_cases and not issues:  # a wrong value that every case happens to override is still wrong
        issues += [
            f"{join_issue(path, message)} (in the study's base; the cases override it)"
            for path, message in base_value_issues(base, kind)
        ]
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
