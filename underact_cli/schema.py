"""The base of every config and sweep-file section: a strict, frozen pydantic model.

Unknown keys are rejected (``extra="forbid"``), so a misspelt key is an error
naming it rather than a setting silently ignored; so are non-finite numbers
(``allow_inf_nan=False``): no setting of a robot, a motion or a solver means
anything at ``.nan`` or ``.inf``.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    """A config section: unknown keys and non-finite numbers rejected, values frozen after validation."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
