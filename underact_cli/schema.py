"""The base of every config and sweep-file section: a strict, frozen pydantic model.

Unknown keys are rejected (``extra="forbid"``), so a misspelt key is an error
naming it rather than a setting silently ignored; so are non-finite numbers
(``allow_inf_nan=False``: no setting of a robot, a motion or a solver means
anything at ``.nan`` or ``.inf``) and a boolean where a number is expected
(pydantic would read ``mass: true`` as 1.0).
"""

from __future__ import annotations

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
        for key, value in data.items():
            field = cls.model_fields.get(key) if isinstance(key, str) else None
            values = value if isinstance(value, list) else [value]
            if field is not None and any(isinstance(v, bool) for v in values) and not _admits_bool(field.annotation):
                raise ValueError(f"{key}: expected a number, not the boolean {str(value).lower()}")
        return data


def _admits_bool(annotation: Any) -> bool:
    """Whether a field's type takes a boolean (``bool`` anywhere in it, or a type that is not a number)."""
    if annotation is bool:
        return True
    args = typing.get_args(annotation)
    if args:
        return any(_admits_bool(a) for a in args if a is not type(None))
    return annotation not in (int, float) and not (isinstance(annotation, type) and issubclass(annotation, (int, float)))
