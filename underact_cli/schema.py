"""The base of every config and sweep-file section: a strict, frozen pydantic model.

Unknown keys are rejected (``extra="forbid"``), so a misspelt key is an error
naming it rather than a setting silently ignored; so are non-finite numbers
(``allow_inf_nan=False``: no setting of a robot, a motion or a solver means
anything at ``.nan`` or ``.inf``) and a boolean where a number is expected
(pydantic would read ``mass: true`` as 1.0).
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator


class Strict(BaseModel):
    """A config section: unknown keys, non-finite numbers and booleans for numbers rejected, values frozen
    after validation."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_boolean_for_a_number(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        for key in _numeric_fields(cls):
            value = data.get(key)
            if value is True or value is False or (isinstance(value, list)
                                                   and any(v is True or v is False for v in value)):
                raise ValueError(f"{key}: expected a number, not the boolean {str(value).lower()}")
        return data


@functools.cache
def _numeric_fields(model: type[BaseModel]) -> tuple[str, ...]:
    """The fields of a section that take no boolean."""
    return tuple(key for key, field in model.model_fields.items() if not _admits_bool(field.annotation))


def _admits_bool(annotation: Any) -> bool:
    """Whether a field's type takes a boolean (``bool`` anywhere in it, or a type that is not a number)."""
    if annotation is bool:
        return True
    args = typing.get_args(annotation)
    if args:
        return any(_admits_bool(a) for a in args if a is not type(None))
    numeric = isinstance(annotation, type) and issubclass(annotation, (int, float))
    return annotation not in (int, float) and not numeric


# -- the key reference (docs/configs.md) ------------------------------------------------------------
def key_rows(model: type[BaseModel], prefix: str = "", note: str = "") -> list[tuple[str, str, str, str]]:
    """Every key of a config model, depth first: ``(dotted key, type, default, description)``.

    A list of sections is written ``key[]``; the members of a union of sections (the robot kinds) each give
    their keys, their description prefixed by the kind.

    Parameters
    ----------
    model : type of BaseModel
        A config section, e.g. :class:`~underact_cli.config.experiment.ExperimentConfig`.
    prefix : str
        Dotted path of the section.
    note : str
        Prefix of each description (the union member it belongs to).

    Returns
    -------
    list of tuple of str
    """
    rows = []
    for name, field in model.model_fields.items():
        key = f"{prefix}{name}"
        sections = _sections(field.annotation)
        if sections:
            for suffix, section, kind in sections:
                rows += key_rows(section, f"{key}{suffix}.", f"({kind}) " if kind else note)
        else:
            kind = " ".join([_type_name(field.annotation), *_bounds(field.metadata)])
            rows.append((key, kind, _default(field), note + (field.description or "")))
    return rows


@functools.cache
def dotted_keys(model: type[BaseModel]) -> tuple[str, ...]:
    """Every key of a config model as :func:`key_rows` writes it (``robot.links[].mass``), once each."""
    return tuple(dict.fromkeys(row[0] for row in key_rows(model)))


def _sections(annotation: Any) -> list[tuple[str, type[BaseModel], str]]:
    """The sections a field holds: itself, each of a list, or each member of a union (with its ``kind``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [("", annotation, "")]
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) is list and args and isinstance(args[0], type) and issubclass(args[0], BaseModel):
        return [("[]", args[0], "")]
    members = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
    if len(members) == 1:  # an optional section
        return [("", members[0], "")]
    if len(members) > 1:
        return [("", m, str(typing.get_args(m.model_fields["kind"].annotation)[0])) for m in members]
    return []


@dataclasses.dataclass(frozen=True)
class TypeWords:
    """Metadata of an ``Annotated`` type: its words in the key tables (where the type alone says too little)."""

    words: str


def _type_name(annotation: Any) -> str:
    """A field's type in words: ``number > 0``, ``list of number``, ``torque | acceleration``."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Literal:
        return " | ".join(str(a) for a in args)
    if origin is typing.Annotated:
        words = [m.words for m in annotation.__metadata__ if isinstance(m, TypeWords)]
        return " ".join([words[0] if words else _type_name(args[0]), *_bounds(annotation.__metadata__)])
    if origin is list:
        return f"list of {_type_name(args[0])}" if args else "list"
    if origin is dict:
        return f"mapping of {_type_name(args[0])} to {_type_name(args[1])}"
    if origin is tuple:
        return f"pair of {_type_name(args[0])}" if len(args) == 2 and args[0] == args[1] else "tuple"
    if annotation is typing.Any:
        return "any"
    if args:  # a union
        return " or ".join(_type_name(a) for a in args if a is not type(None)) + (
            " or none" if type(None) in args else "")
    return {float: "number", int: "integer", bool: "true | false", str: "text"}.get(annotation, str(annotation))


def _bounds(metadata: list[Any]) -> list[str]:
    """``> 0``, ``>= 1e-06`` ... of a field's constraints."""
    return [f"{op} {getattr(m, attr)}" for m in metadata
            for attr, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="), ("min_length", "at least"))
            if getattr(m, attr, None) is not None]


def _default(field: Any) -> str:
    from pydantic_core import PydanticUndefined

    if field.default_factory is not None:
        value = field.default_factory()
    elif field.default is PydanticUndefined:
        return "required"
    else:
        value = field.default
    if isinstance(value, BaseModel):
        return ""
    return "none" if value is None else str(value).lower() if isinstance(value, bool) else str(value)


def key_table(model: type[BaseModel]) -> str:
    """:func:`key_rows` as a markdown table."""
    lines = ["| key | type | default | meaning |", "|---|---|---|---|"]
    for key, kind, default, description in key_rows(model):
        cells = [f"`{key}`", kind, f"`{default}`" if default else "", description]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"

