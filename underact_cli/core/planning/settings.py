"""The planner's settings and the bound on the work of one planning iteration."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..timing import Timing

Array = NDArray[np.float64]

#: Most RK4 steps that one minimum-norm iteration of planning may take: it rolls the motion out
#: (m a m_S substeps steps) once per input (m n_u), so its time grows with the cube of m. The bound
#: admits m = 200 for the paper's arms (a = 2, m_S = 6, 4 substeps): an iteration of a few seconds, a plan
#: of up to an hour (docs/planning.md).
MAX_ITERATION_STEPS = 2_000_000


class Damping:
    """The planner's Levenberg-Marquardt damping ``mu`` (eq. 15), in units of the RMS row norm of the first
    Jacobian: ``mu0`` of them at first, falling by ``sqrt 5`` after an accepted step (to no less than 1e-7 of
    them) and rising by ``sqrt 8`` after a rejected one; at 1e6 of them the iterations give up. Both the
    single-shooting and the multiple-shooting iterations take it.

    Parameters
    ----------
    S : ndarray, shape (p, q)
        The first Jacobian.
    mu0 : float
        :attr:`PlanningSettings.mu0`.
    """

    DOWN, UP = float(np.sqrt(5.0)), float(np.sqrt(8.0))

    def __init__(self, S: Array, mu0: float) -> None:
        self.scale = float(np.sqrt(np.mean(np.sum(S**2, axis=1)))) or 1.0
        self.mu = mu0 * self.scale

    @property
    def exhausted(self) -> bool:
        """Whether the damping has grown so large that no step will help."""
        return self.mu >= 1e6 * self.scale

    def accepted(self) -> None:
        """After a step that lowered the residual."""
        self.mu = max(self.mu / self.DOWN, 1e-7 * self.scale)

    def rejected(self) -> None:
        """After a step that did not, or whose rollout failed."""
        self.mu *= self.UP


def iteration_steps(timing: Timing, n_u: int) -> int:
    """RK4 steps of one minimum-norm iteration: one rollout of ``timing.m`` samples per input."""
    return timing.m * n_u * timing.m * timing.samples_per_T * timing.substeps


def _setting(default: Any, description: str, **bounds: float) -> Any:
    """A field of :class:`PlanningSettings`: its default, its description and its bounds (``gt``, ``ge``, ``lt``),
    from which the config's ``planning`` section is made (:class:`underact_cli.config.experiment.PlanningConfig`)."""
    return field(default=default, metadata={"description": description, "bounds": bounds})


@dataclass(frozen=True)
class PlanningSettings:
    """Settings of the feedforward solver (the config's ``planning`` section).

    Each field's default, description and bounds are given once, here (``dataclasses.fields``, the field's
    ``metadata``); the config's section, its validation and ``underact schema config --table`` are made from
    them. The search (:func:`~.search.plan_feedforward`): the first attempts; where none of them converged
    ``round_starts`` multiple-shooting attempts in ``shooting_segments`` segments; where none of those did the
    wider search (``wide_rounds`` rounds of ``round_starts`` starts, ``wide_iterations`` each); then at most
    ``search_rounds`` rounds of ``round_starts`` attempts for a lower norm, ending after ``patience`` rounds
    without one (or at ``time_budget``, where one is set: the plan then depends on the machine's speed, and says
    so, :attr:`~.results.FeedforwardPlan.budget_reached`). An attempt stops as stalled where ``stall_window``
    iterations lowered its residual by less than the fraction ``stall_decrease``.
    """

    tolerance: float = _setting(1e-10, "terminal residual ||x(mT) - x_goal|| that counts as reached", gt=0)
    max_iterations: int = _setting(200, "most LM iterations per attempt", gt=0)
    random_starts: int = _setting(6, "attempts from random starts besides the first ones", ge=0)
    seed: int = _setting(0, "seed of the random starts", ge=0)
    start_scale: float | None = _setting(None, "scale of the random starts [input units]; none: from the motion",
                                         gt=0)
    continuation_stages: int = _setting(6, "stages of the goal and dry-friction continuation", gt=0)
    mu0: float = _setting(0.1, "initial LM damping mu of an attempt, relative to the RMS row norm of S", gt=0)
    stall_window: int = _setting(25, "iterations over which a stalled attempt is detected", gt=0)
    stall_decrease: float = _setting(1e-3, "least relative residual decrease in that window; 0 never stops an "
                                           "attempt as stalled", ge=0, lt=1)
    stationarity_tolerance: float = _setting(1e-10, "first-order optimality at which the minimum-norm "
                                                    "(Newton-KKT) iterations stop", gt=0)
    kkt_iterations: int = _setting(50, "most minimum-norm iterations per attempt", gt=0)
    search_rounds: int = _setting(4, "rounds of the search for a lower-norm local solution (hops from the best "
                                     "and random starts); 0 searches no further", ge=0)
    round_starts: int = _setting(8, "attempts per search round", gt=0)
    patience: int = _setting(2, "search rounds without a lower norm that end the search", gt=0)
    wide_rounds: int = _setting(4, "rounds of random starts at larger scales where no first attempt converged "
                                   "(round_starts each)", ge=0)
    wide_iterations: int = _setting(1000, "iterations per attempt of those rounds", gt=0)
    shooting_segments: int = _setting(0, "segments of the multiple-shooting attempts where no first attempt "
                                         "converged; 0: one per 3 feedforward values", ge=0)
    weight_input: float | None = _setting(None, "weight R of the input in the weighted objective sum (u'R u + "
                                                 "du'R_d du + qdot'Q qdot) T_S [1/(unit^2 s)]; none of the three "
                                                 "set: the paper's minimum norm", ge=0)
    weight_rate: float | None = _setting(None, "weight R_d of the input's rate du = (u_(i+1) - u_i) / T_S "
                                               "[s/unit^2]", ge=0)
    weight_velocity: float | None = _setting(None, "weight Q of every joint's velocity [s/rad^2]", ge=0)
    search_values: int | None = _setting(None, "values of the search's zero-order hold over the motion, a divisor "
                                               "of timing.m; the weighted problem goes on from its plan to the "
                                               "motion's m values (planning at a fine T from a coarse search); "
                                               "none: timing.m", gt=0)
    time_budget: float | None = _setting(None, "seconds after which no further search round starts (the first "
                                                "attempts always run); none: the search ends on its counts alone, "
                                                "and the plan does not depend on the machine's speed", gt=0)


def _attributes_section(cls: type) -> str:
    """A numpydoc ``Attributes`` section of a settings class, made from its fields' types and descriptions."""
    lines = ["", "", "Attributes", "----------"]
    for f in fields(cls):
        lines += [f"{f.name} : {f.type}", f"    {f.metadata['description'][0].upper()}{f.metadata['description'][1:]}."]
    return "\n".join(lines)


PlanningSettings.__doc__ = (PlanningSettings.__doc__ or "").rstrip() + _attributes_section(PlanningSettings)
