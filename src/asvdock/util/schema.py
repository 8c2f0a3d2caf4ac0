"""File schemas with pydantic v2: one-line errors that name the file and the dotted field.

A data file's format is a tree of :class:`StrictModel` classes (unknown keys refused, NaN and infinity
refused). :func:`validated` checks a parsed table against one and turns the first error into a
:class:`~asvdock.util.config.ConfigError` such as::

    harbour.toml: obstacles[1].vertices: self-intersecting polygon
    harbour.toml: berth: unknown field; did you mean 'berths'?

so that every file format reports a bad value the same way (``where: field: what is wrong``).
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from collections.abc import Sequence
from typing import Annotated, Any, TypeVar

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, StrictFloat, StrictInt, TypeAdapter, ValidationError

from asvdock.util.config import ConfigError, closest_name

Model = TypeVar("Model", bound=BaseModel)


class StrictModel(BaseModel):
    """Base of every file schema: unknown keys are errors, numbers must be finite, values are frozen."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def _ordered(pair: tuple[float, float]) -> tuple[float, float]:
    if pair[0] > pair[1]:
        raise ValueError(f"lower bound {pair[0]} exceeds upper bound {pair[1]}")
    return pair


Range = Annotated[tuple[StrictFloat, StrictFloat], AfterValidator(_ordered)]
"""A ``[low, high]`` pair of numbers with ``low <= high``."""
Share = Annotated[StrictFloat, Field(ge=0.0, le=1.0)]
"""A share in [0, 1]."""
NonNegative = Annotated[StrictFloat, Field(ge=0.0)]
"""A number >= 0."""
PositiveNumber = Annotated[StrictFloat, Field(gt=0.0)]
"""A number > 0."""
Count = Annotated[StrictInt, Field(ge=1)]
"""A whole number >= 1."""

TYPE_WORDS = {
    "int_type": "must be a whole number",
    "int_from_float": "must be a whole number",
    "bool_type": "must be true or false",
    "float_type": "must be a number",
    "finite_number": "must be a finite number",
    "string_type": "must be a string",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
    "dict_type": "must be a table",
    "model_type": "must be a table",
    "dataclass_type": "must be a table",
}
"""Pydantic's type errors in words a file's author reads (``1.9`` for an integer: "must be a whole number")."""
BOUND_WORDS = {
    "greater_than_equal": "at least",
    "greater_than": "more than",
    "less_than_equal": "at most",
    "less_than": "less than",
}
"""Pydantic's bound errors in words: ``time_step: must be at least 0.001, got 0.0``."""


def dotted(loc: Sequence[str | int]) -> str:
    """A pydantic location as a dotted field: ``("obstacles", 1, "vertices")`` -> ``obstacles[1].vertices``."""
    text = ""
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def field_error(where: str, loc: Sequence[str | int], message: str) -> ConfigError:
    """``ConfigError("where: dotted.field: message")`` (the field left out where ``loc`` is empty)."""
    parts = [part for part in (where, dotted(loc), message) if part]
    return ConfigError(": ".join(parts))


def validated(model: type[Model], table: Any, where: str, at: Sequence[str | int] = ()) -> Model:
    """``model`` (a :class:`StrictModel` or a dataclass with a pydantic config) validated from ``table``; the
    first error raised as a one-line :class:`ConfigError` (its field under ``at`` where the table is a part
    of the file, such as ``("imitation",)``)."""
    try:
        if isinstance(model, type) and issubclass(model, BaseModel):
            return model.model_validate(table)
        return TypeAdapter(model).validate_python(table)
    except ValidationError as error:
        raise first_error(error, model, where, tuple(at)) from None


def first_error(error: ValidationError, model: type[BaseModel], where: str, at: tuple = ()) -> ConfigError:
    """The first error of a :class:`ValidationError` as ``where: dotted.field: message``."""
    detail = error.errors(include_url=False)[0]
    inner = tuple(part for part in detail["loc"] if isinstance(part, str | int))
    if detail["type"] in ("extra_forbidden", "unexpected_keyword_argument"):
        known = field_names(model, inner[:-1])
        close = closest_name(str(inner[-1]), known)
        hint = f"did you mean '{close}'?" if close else f"expected one of {', '.join(known)}"
        return field_error(where, (*at, *inner), f"unknown field; {hint}")
    return _error_in_words(detail, where, (*at, *inner))


def _error_in_words(detail: dict[str, Any], where: str, loc: tuple) -> ConfigError:
    """One error of pydantic's as ``where: dotted.field: message`` in the words of :data:`TYPE_WORDS` and
    :data:`BOUND_WORDS`."""
    kind = detail["type"]
    if kind == "missing" and isinstance(loc[-1], int):  # a tuple too short
        return field_error(where, loc[:-1], f"too few items: no item [{loc[-1]}]")
    if kind == "missing":
        return field_error(where, loc[:-1], f"missing field '{loc[-1]}'")
    if kind in TYPE_WORDS:
        return field_error(where, loc, f"{TYPE_WORDS[kind]}, got {detail['input']!r}")
    if kind == "literal_error":
        choices = re.findall(r"'([^']*)'", detail["ctx"]["expected"])
        close = closest_name(str(detail["input"]), choices, cutoff=0.7)  # short names: 'a2c' is not 'sac'

        hint = f"did you mean '{close}'? " if close else ""
        return field_error(where, loc, f"{hint}expected one of {', '.join(choices)}, got {detail['input']!r}")
    if kind in ("too_short", "too_long"):
        limit = detail["ctx"]["min_length" if kind == "too_short" else "max_length"]
        words = "at least" if kind == "too_short" else "at most"
        items = "item" if limit == 1 else "items"
        return field_error(where, loc, f"must hold {words} {limit} {items}, got {detail['ctx']['actual_length']}")
    if kind in BOUND_WORDS:
        (bound,) = detail["ctx"].values()
        return field_error(where, loc, f"must be {BOUND_WORDS[kind]} {bound}, got {detail['input']!r}")
    message = detail["msg"].removeprefix("Value error, ").removeprefix("Assertion failed, ")
    return field_error(where, loc, message)


def field_names(model: type[BaseModel], loc: Sequence[str | int]) -> list[str]:
    """The field names of the (sub)model at ``loc`` of ``model`` (empty if ``loc`` leads to no model)."""
    current: Any = model
    for part in loc:
        if isinstance(part, int):
            current = _element_type(current)
            continue
        holder = _model_in(current)
        if holder is None or part not in _fields_of(holder):
            return []
        current = _fields_of(holder)[part]
    current = _model_in(current)
    return list(_fields_of(current)) if current is not None else []


def _fields_of(holder: type) -> dict[str, Any]:
    """The field names of a pydantic model or dataclass, with their annotations."""
    if issubclass(holder, BaseModel):
        return {name: field.annotation for name, field in holder.model_fields.items()}
    return typing.get_type_hints(holder, include_extras=True)


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model (or dataclass) an annotation holds directly or as ``X | None``; None if it holds none."""
    if isinstance(annotation, type) and (issubclass(annotation, BaseModel) or dataclasses.is_dataclass(annotation)):
        return annotation
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        for option in typing.get_args(annotation):
            found = _model_in(option)
            if found is not None:
                return found
    return None


def _element_type(annotation: Any) -> Any:
    """The element type of a ``list[X]`` or ``tuple[X, ...]`` annotation (itself otherwise)."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        for option in typing.get_args(annotation):
            if typing.get_origin(option) in (list, tuple):
                return _element_type(option)
    args = typing.get_args(annotation)
    return args[0] if typing.get_origin(annotation) in (list, tuple) and args else annotation
