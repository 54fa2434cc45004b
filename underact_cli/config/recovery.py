"""The config's ``recovery`` section: re-planning online when the arm leaves the controller's reach."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeInt, PositiveFloat, PositiveInt

from ..schema import Strict


class RecoveryConfig(Strict):
    """``recovery``: from the end of the motion on, where the state the controller is given leaves a box about its
    reference (the goal, or a recovery motion being tracked) and the holder, predicted on the model, would not bring
    it back, a motion from the state to the goal is planned online and tracked by a fresh controller of the run's
    kind, which then holds the goal
    (:mod:`underact_cli.core.recovery`). Its settings are its own, never the plant's perturbation."""

    kind: Literal["none", "replan"] = Field("none", description="replan: plan a recovery motion where the state "
                                                                "leaves the box; none: never")
    angle: PositiveFloat = Field(15.0, description="the box's half-width on every joint angle [deg, m]")
    velocity: PositiveFloat = Field(170.0, description="the box's half-width on every joint velocity [deg/s, m/s]")
    durations: list[PositiveFloat] = Field([0.5, 1.0, 1.5], min_length=1,
                                           description="the recovery motion's lengths tried in order [s], each "
                                                       "rounded to whole periods T")
    starts: PositiveInt = Field(4, description="planning attempts per duration: from zero, then from random inputs")
    spread: PositiveFloat = Field(2.0, description="standard deviation of the random starts [input units]")
    iterations: PositiveInt = Field(200, description="LM steps per attempt at most")
    retry: PositiveInt = Field(50, description="controller samples after a failed re-plan before the next")
    failures: PositiveInt = Field(5, description="failed re-plans after which a run tries no more")
    horizon: PositiveFloat = Field(1.0, description="how far ahead the holder's own recovery is predicted on the "
                                                    "model before a re-plan is made [s]")
    check: PositiveInt = Field(10, description="controller samples between two such predictions while the holder "
                                               "is predicted to catch the arm")
    seed: NonNegativeInt = Field(0, description="seed of the random starts")
