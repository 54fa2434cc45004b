"""Offline feedforward planning (paper section IV; its ref. [5]).

The feedforward ``u_hat`` (m values, zero-order hold at ``T``) is the minimum-norm rest-to-rest input
sequence of a :class:`MotionProblem`,

    min ||u||^2   subject to   f^[m](x_hat_0, u) = x_hat_m,

with ``x_hat_0 = [q_start, 0]`` and ``x_hat_m = [q_goal, 0]``. The modules:

- :mod:`.problem`: the problem, its terminal constraint and the stationarity measure;
- :mod:`.local`: the local solver (Levenberg-Marquardt to the goal, Newton-KKT to a minimum-norm point);
- :mod:`.search`: :func:`plan_feedforward`, the global search over starts and continuations;
- :mod:`.limited`: the problem within actuator limits (SLSQP, then Newton-KKT on its active set);
- :mod:`.weighted`: the first-order hold and the weighted objective (a Gauss-Newton SQP from the search's plan);
- :mod:`.results`, :mod:`.stages`, :mod:`.settings`: what planning returns and reports, and its settings.
"""

from .limited import LimitedProblem, within_limits
from .local import AttemptSpec, continuation, kkt_point, min_norm_solve
from .problem import KKT_TOLERANCE, Iterate, MotionProblem, stationarity
from .results import ATTEMPT_KINDS, Attempt, FeedforwardPlan, LocalSolution, PlanningProgress
from .search import (
           SAME_SOLUTION,
           first_starts,
           least_norm_plan,
           local_solutions,
           passive_base_reach,
           plan_feedforward,
           search_plan,
           start_scale,
)
from .settings import MAX_ITERATION_STEPS, PlanningSettings, iteration_steps
from .stages import PlanningStages
from .weighted import (
    WEIGHT_SETTINGS,
    WeightedProblem,
    Weights,
    search_timing,
    smoothing_problem,
    weighted_plan,
    weighted_stationarity,
)

__all__ = ["ATTEMPT_KINDS", "Attempt", "AttemptSpec", "FeedforwardPlan", "Iterate", "KKT_TOLERANCE",
           "LimitedProblem", "LocalSolution", "MAX_ITERATION_STEPS", "MotionProblem", "PlanningProgress",
           "PlanningSettings", "PlanningStages", "SAME_SOLUTION", "WEIGHT_SETTINGS", "WeightedProblem", "Weights",
           "continuation", "first_starts", "iteration_steps", "kkt_point", "least_norm_plan", "local_solutions",
           "min_norm_solve", "passive_base_reach", "plan_feedforward", "search_plan", "search_timing",
           "smoothing_problem",
           "start_scale", "stationarity", "weighted_plan", "weighted_stationarity", "within_limits"]
