"""Study errors in our words: ``dotted.key.path: what is wrong, got VALUE``.

Every problem of a file (and of each of its cases) is collected into one
:class:`StudyError` before anything runs. Pydantic's ``ValidationError`` is translated here
— its locations into dotted key paths (discriminator tags dropped), its error types into
sentences that state the expected type or the allowed range read from the schema.
"""

import difflib
import itertools
import types
import typing
from typing import Annotated, Literal, Union

import yaml
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo


def one_line(text: str) -> str:
    """``text`` on one line: line breaks, tabs and other unprintable characters written as escapes (``\\n``)."""
    if text.isprintable():
        return text
    return "".join(char if char.isprintable() else repr(char)[1:-1] for char in text)


def shown_key(key) -> str:
    """A key as a part of a dotted path: as written, or quoted when it is empty, holds a dot or cannot be printed."""
    text = str(key)
    if not text or "." in text or ": " in text or not text.isprintable() or text != text.strip():
        return repr(text)
    return text


class StudyError(ValueError):
    """A study file or an option is wrong. ``issues``: one line per problem (made one line if it was not)."""

    def __init__(self, issues, source: str | None = None):
        self.issues = [one_line(str(issue)) for issue in issues]
        self.source = source
        super().__init__("\n".join(self.issues))


def abbreviated(value, items: int = 30):
    """``value`` with every list and mapping cut to its first ``items`` entries (and strings to ``4 · items``
    characters): it prints the same first ``2 · items`` characters as ``value`` (each entry takes at least
    2), without formatting a huge value whole."""
    if isinstance(value, dict):
        return {key: abbreviated(item, items) for key, item in itertools.islice(value.items(), items)}
    if isinstance(value, list | tuple):
        return [abbreviated(item, items) for item in value[:items]]
    if isinstance(value, str) and len(value) > 4 * items:
        return value[: 4 * items]
    return value


def format_value(value, limit: int = 80) -> str:
    """A value as the user wrote it (YAML-like): ``-5``, ``'abc'``, ``[1, 2]``, ``true`` (at most ``limit``
    characters; a huge value is cut before it is formatted)."""
    if isinstance(value, BaseModel):
        value = value.model_dump()
    value = abbreviated(value, items=limit // 2 + 1)
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif value is None:
        text = "null"
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, float):
        text = repr(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)
    elif isinstance(value, int):
        text = repr(value)
    else:
        try:
            text = yaml.safe_dump(value, default_flow_style=True, width=10_000, sort_keys=False).strip()
            if text.endswith("..."):
                text = text[:-3].strip()
        except yaml.YAMLError:
            text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_number(value) -> str:
    """A bound as a reader wants it: ``100``, ``0.0001``, ``3.94e+14``, ``9223372036854775807``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if isinstance(value, int):
        return str(value)
    return format_value(value) if abs(value) < 1e6 else f"{value:.10g}"


def range_text(field: FieldInfo | None) -> str | None:
    """``between 100 and 1200``, ``greater than 0``, … from a field's constraints (None if none)."""
    if field is None:
        return None
    bounds = {}
    for item in field.metadata:
        for name in ("ge", "gt", "le", "lt"):
            bound = getattr(item, name, None)
            if bound is not None:
                bounds[name] = bound
    low = ("ge", bounds["ge"]) if "ge" in bounds else ("gt", bounds["gt"]) if "gt" in bounds else None
    high = ("le", bounds["le"]) if "le" in bounds else ("lt", bounds["lt"]) if "lt" in bounds else None
    if low and high and low[0] == "ge" and high[0] == "le":
        return f"between {format_number(low[1])} and {format_number(high[1])}"
    words = {"ge": "at least", "gt": "greater than", "le": "at most", "lt": "less than"}
    parts = [f"{words[item[0]]} {format_number(item[1])}" for item in (low, high) if item is not None]
    return " and ".join(parts) or None


# --------------------------------------------------------------------------------------------
# Walking the schema along a pydantic location


def unwrap_annotation(annotation):
    """Strip ``Annotated`` and ``X | None``; return (annotation, metadata list)."""
    metadata = []
    while True:
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            args = typing.get_args(annotation)
            metadata.extend(args[1:])
            annotation = args[0]
            continue
        if origin in (Union, types.UnionType):
            members = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(members) == 1:
                annotation = members[0]
                continue
        return annotation, metadata


def _is_model(annotation) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _union_member(annotation, tag):
    """The member of a (discriminated) union selected by ``tag``, or None."""
    for member in typing.get_args(annotation):
        inner, metadata = unwrap_annotation(member)
        if any(getattr(m, "tag", None) == tag for m in metadata):
            return inner
        if _is_model(inner):
            for field in inner.model_fields.values():
                literal, _ = unwrap_annotation(field.annotation)
                if typing.get_origin(literal) is Literal and tag in typing.get_args(literal):
                    return inner
    return None


class _Place:
    """Where a location points in the schema: its dotted path, field and current type."""

    def __init__(self, model: type[BaseModel]):
        self.parts: list[str] = []
        self.field: FieldInfo | None = None
        self.annotation = model
        self.container: type[BaseModel] | None = None

    @property
    def path(self) -> str:
        return ".".join(self.parts)


def locate(model: type[BaseModel], loc) -> _Place:
    """Follow a pydantic error location through the schema (unknown parts are kept as given)."""
    place = _Place(model)
    for element in loc:
        annotation, _ = unwrap_annotation(place.annotation)
        origin = typing.get_origin(annotation)
        if _is_model(annotation) and isinstance(element, str):
            place.container = annotation
            place.field = annotation.model_fields.get(element)
            place.parts.append(element)
            place.annotation = place.field.annotation if place.field is not None else None
        elif origin in (Union, types.UnionType):
            member = _union_member(annotation, element)
            if member is None:  # a member label of a plain union: not part of the key path
                continue
            place.annotation = member
        elif origin in (list, tuple) and isinstance(element, int):
            if place.parts:
                place.parts[-1] += f"[{element}]"
            else:
                place.parts.append(f"[{element}]")
            args = typing.get_args(annotation)
            place.annotation = args[0] if args else None
        else:
            place.parts.append(str(element))
            place.field = None
            place.annotation = None
    return place


def allowed_keys(model) -> list[str]:
    annotation, _ = unwrap_annotation(model)
    return list(annotation.model_fields) if _is_model(annotation) else []


def unknown_key_message(key: str, allowed: list[str]) -> str:
    message = "unknown key"
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    if close:
        message += f" (did you mean {close[0]!r}?)"
    if allowed:
        message += f"; allowed keys: {', '.join(allowed)}"
    return message


_EXPECTED_TYPE = {
    "float_type": "a number",
    "float_parsing": "a number",
    "finite_number": "a finite number",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "tuple_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
}

_RANGE_TYPES = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def _literal_choices(annotation) -> str | None:
    annotation, _ = unwrap_annotation(annotation) if annotation is not None else (None, [])
    if typing.get_origin(annotation) is Literal:
        return ", ".join(repr(a) for a in typing.get_args(annotation))
    return None


def message_for(error: dict, model: type[BaseModel], top_level_extra=()) -> tuple[str, str]:
    """(dotted path, message) for one pydantic error dict (``top_level_extra``: more allowed top keys)."""
    kind = error["type"]
    loc = tuple(error["loc"])
    value = error.get("input")
    got = f", got {format_value(value)}"
    if kind == "extra_forbidden":
        place = locate(model, loc[:-1])
        key = str(loc[-1])
        path = ".".join(place.parts + [shown_key(key)])
        allowed = allowed_keys(place.annotation) + (list(top_level_extra) if not place.parts else [])
        return path, unknown_key_message(key, allowed)
    place = locate(model, loc)
    path = place.path or "(top level)"
    ctx = error.get("ctx", {}) or {}
    if kind == "missing":
        return path, "required key is missing"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        discriminator = str(ctx.get("discriminator", "")).strip("'\"")
        path = f"{path}.{discriminator}" if discriminator else path
        if kind == "union_tag_not_found":
            return path, "required key is missing"
        return path, f"must be one of {ctx.get('expected_tags')}, got {format_value(ctx.get('tag'))}"
    if kind in _RANGE_TYPES:
        text = range_text(place.field)
        if text is None:
            bound = next(iter(ctx.values()), "?")
            text = {
                "greater_than": "greater than",
                "greater_than_equal": "at least",
                "less_than": "less than",
                "less_than_equal": "at most",
            }[kind] + f" {format_number(bound)}"
        return path, f"must be {text}{got}"
    if kind == "literal_error":
        return path, f"must be one of {_literal_choices(place.annotation) or ctx.get('expected')}{got}"
    if kind in _EXPECTED_TYPE:
        text = _EXPECTED_TYPE[kind]
        bounds = range_text(place.field) if kind.startswith(("float", "int", "finite")) else None
        if bounds:
            text += f" ({bounds})"
        return path, f"must be {text}{got}"
    if kind in ("too_short", "too_long"):
        return path, "has the wrong number of items" + got
    if kind == "string_pattern_mismatch":
        return path, f"must match {ctx.get('pattern')}{got}"
    if kind == "aerostab":
        return path, f"{error['msg']}{got}"
    return path, f"is not valid{got}"


def issues_from_validation_error(
    exc: ValidationError, model: type[BaseModel], top_level_extra=()
) -> list[tuple[str, str]]:
    """Our (dotted path, message) pairs for every error of a pydantic ValidationError."""
    return [message_for(error, model, top_level_extra) for error in exc.errors(include_url=False)]


def join_issue(path: str, message: str) -> str:
    return f"{path}: {message}"
