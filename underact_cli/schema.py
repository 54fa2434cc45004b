"""The base of every config and sweep-file section: a strict, frozen pydantic model.

Unknown keys are rejected (``extra="forbid"``), so a misspelt key is an error
naming it rather than a setting silently ignored.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    """A config section: unknown keys rejected, values frozen after validation."""

    model_config = ConfigDict(extra="forbid", frozen=True)
