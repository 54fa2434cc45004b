"""The global search (:func:`plan_feedforward`): first attempts, continuations, the wider search and the
search rounds.

The problem is non-convex and has several local minimum-norm solutions, and plain iterations from a cold
start can fail (the 3-link 90 deg turn does). :func:`plan_feedforward` therefore tries: the direct problem
from zero and from seeded random starts, continuation in the goal (stepping the goal from the start to its
value and reusing each solution), continuation in the dry friction (stepping it from 0 to its value) when
nothing else converged, multiple shooting (:mod:`.shooting`, :func:`_shooting`) when still nothing did, a wider
search at larger scales when even that did not (:func:`_wide_search`), and then rounds of hops from the best
solution (:func:`_search`). It keeps the converged solution of smallest norm among those at a KKT point
(stationarity at most :data:`~.problem.KKT_TOLERANCE`), reports how it was found, and lists the distinct
local solutions of those points. With actuator limits, the limited problem is solved from them
(:func:`~.limited.within_limits`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..discretization import implied_torques
from ..errors import PlanningError
from ..limits import InputLimits
from ..models import PlanarArm, Robot
from ..timing import Timing
from .limited import within_limits
from .local import AttemptSpec, continuation
from .problem import KKT_TOLERANCE, Iterate, MotionProblem
from .results import Attempt, FeedforwardPlan, LocalSolution, PlanningProgress
from .settings import PlanningSettings
from .shooting import segment_count
from .stages import PlanningStages
from .weighted import search_timing, smoothing_problem, weighted_plan

Array = NDArray[np.float64]

#: Scales of the wider search's random starts, relative to the start scale.
_WIDE_SCALES = (1.0, 3.0)
#: The starts of a search round: hops from the best by a relative scale, random starts at a multiple of the
#: start scale.
_SEARCH_STARTS = (("hop", 0.3), ("hop", 1.0), ("random", 0.3), ("random", 3.0))
#: Fraction of the zero-input residual above which a failed plan made no real progress.
_NO_PROGRESS = 0.5
#: Relative distance of two inputs below which they are one local solution.
SAME_SOLUTION = 1e-4



def start_scale(robot: Robot, timing: Timing, q_start: Array, q_goal: Array) -> float:
    """Input scale of a bang-bang rest-to-rest motion of the active joints (the random starts' scale).

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The model.
    timing : Timing
        The motion's time grid.
    q_start, q_goal : ndarray, shape (n,)
        Start and goal positions [rad; m for a cart].

    Returns
    -------
    float
        [input units].
    """
    dq = np.max(np.abs(q_goal - q_start)[robot.active]) if robot.n_u else 1.0
    accel = 4.0 * max(dq, 1e-3) / timing.duration**2
    if robot.input_mode == "acceleration":
        return accel
    M = robot.mass_matrix(q_start)
    return accel * float(np.max(np.diag(M)[robot.active]))


def plan_feedforward(robot: Robot, timing: Timing, q_start: Array, q_goal: Array,
                     settings: PlanningSettings | None = None,
                     parallel_map: Callable[..., Any] = map,
                     limits: InputLimits | None = None,
                     progress: Callable[[PlanningProgress], None] | None = None) -> FeedforwardPlan:
    """Minimum-norm rest-to-rest feedforward ``u_hat`` (m values).

    With actuator limits, the least-norm local solutions found without them are
    the starts of the limited problem (:func:`~.limited.within_limits`). Under a first-order hold
    (``timing.input_hold``) or with the weights of :class:`PlanningSettings` set, the search's plan (zero-order
    hold, minimum norm) is the start of the weighted problem (:func:`~.weighted.weighted_plan`).

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The controller's model.
    timing : Timing
        The motion's time grid.
    q_start, q_goal : ndarray, shape (n,)
        Start and goal positions [rad; m for a cart].
    settings : PlanningSettings, optional
        The solver's settings; the defaults when not given.
    parallel_map : callable
        ``map``-like; runs the independent attempts of each round, e.g. a
        process pool's ``map``; the result does not depend on it. Results taken
        as they come are reported as they come.
    limits : InputLimits, optional
        Actuator limits that ``u_hat`` must respect at every sample.
    progress : callable, optional
        Called with a :class:`PlanningProgress` when a stage starts and after each of its runs.

    Returns
    -------
    FeedforwardPlan

    Raises
    ------
    PlanningError
        When no attempt reaches the terminal tolerance (the message gives each
        kind of attempt's best residual and, for a passive base, why), or when
        no plan within the limits does.
    """
    settings = settings or PlanningSettings()
    weighted = smoothing_problem(robot, timing, q_start, q_goal, settings, limits)  # checked before the search
    searched = search_timing(timing, settings)
    plan = search_plan(robot, searched, q_start, q_goal, settings, parallel_map, limits, progress)
    return plan if weighted is None else weighted_plan(weighted, plan, settings, searched)


def search_plan(robot: Robot, timing: Timing, q_start: Array, q_goal: Array, settings: PlanningSettings,
                parallel_map: Callable[..., Any] = map, limits: InputLimits | None = None,
                progress: Callable[[PlanningProgress], None] | None = None) -> FeedforwardPlan:
    """The least-norm plan of the search under the zero-order hold (:func:`plan_feedforward` without its
    weighted problem; the arguments as there)."""
    problem = MotionProblem.rest_to_rest(robot, timing, q_start, q_goal)
    x0, xg, shape, n = problem.x_start, problem.x_goal, problem.shape, robot.n
    rng = np.random.default_rng(settings.seed)
    sigma = settings.start_scale or start_scale(robot, timing, x0[:n], xg[:n])
    at_zero, rollout_time = _timed_terminal(problem, np.zeros(shape))
    stages = PlanningStages(parallel_map, progress, rollout_time * max(shape[0] * shape[1] - 2 * n, 1))

    fractions = np.linspace(0.0, 1.0, settings.continuation_stages + 1)[1:]
    toward_goal = [problem.toward(x0 + s * (xg - x0)) for s in fractions]
    specs = [AttemptSpec([problem], u0, settings, kind, strategy)
             for u0, kind, strategy in first_starts(shape, sigma, settings, rng)]
    specs.append(AttemptSpec(toward_goal, np.zeros(shape), settings, "goal continuation",
                             f"goal continuation in {len(toward_goal)} stages"))
    attempts = stages.run("first attempts", continuation, specs, parallel=True)
    if not any(a.converged for a in attempts):
        # first the goal without dry friction, then the friction up to its value
        frictionless = [stage.with_robot(robot.with_dry_friction_scaled(0.0)) for stage in toward_goal]
        friction = [problem.with_robot(robot.with_dry_friction_scaled(s)) for s in fractions]
        attempts += stages.run("dry-friction continuation", continuation, [
            AttemptSpec(frictionless + friction, np.zeros(shape), settings, "dry-friction continuation",
                        f"goal then dry-friction continuation in {2 * len(fractions)} stages")])
    stages.start_budget(settings.time_budget)
    search_settings, segments = settings, 1
    if not any(a.converged for a in attempts):
        # an unstable or long motion: the constraint split into segments (a swing-up)
        segments = segment_count(settings, shape[0])
        attempts += _shooting(problem, sigma, rng, settings, segments, stages)
    if not any(a.converged for a in attempts):
        # a hard problem: wider starts, and long attempts from here on
        search_settings, segments = replace(settings, max_iterations=settings.wide_iterations), 1
        attempts += _wide_search(problem, sigma, rng, search_settings, stages)
    attempts += _search(problem, attempts, sigma, rng, search_settings, stages, segments)
    if not any(a.converged for a in attempts):
        raise _failure(robot, attempts, x0[:n], xg[:n], settings.tolerance,
                       at_zero.residual if at_zero is not None else np.inf)
    plan = replace(least_norm_plan(problem, attempts), budget_reached=stages.budget_reached)
    if limits is None or not limits.any:
        return plan
    return replace(within_limits(problem, plan, limits, settings, stages), budget_reached=stages.budget_reached)


def least_norm_plan(problem: MotionProblem, attempts: list[Attempt],
                    limits: InputLimits | None = None) -> FeedforwardPlan:
    """The plan of the least-norm converged attempt among the first-order optimal ones (among all converged
    ones where none is: a minimum-norm phase may stop short of a KKT point).

    Parameters
    ----------
    problem : MotionProblem
        The motion planned.
    attempts : list of Attempt
        Every attempt, at least one converged.
    limits : InputLimits, optional
        The limits the attempts kept (none by default).

    Returns
    -------
    FeedforwardPlan
    """
    converged = [a for a in attempts if a.converged]
    optimal = [a for a in converged if a.stationarity <= KKT_TOLERANCE] or converged
    best = min(optimal, key=lambda a: a.norm)
    return FeedforwardPlan(best.u, problem.x_start, problem.x_goal, best.residual, best.strategy, best.stationarity,
                           attempts, local_solutions(problem, optimal), limits or InputLimits())


def first_starts(shape: tuple[int, int], sigma: float, settings: PlanningSettings,
                 rng: np.random.Generator) -> list[tuple[Array, str, str]]:
    """The starts of the direct first attempts: zero, then :attr:`PlanningSettings.random_starts` seeded
    random starts of scale ``sigma`` (drawn from ``rng``).

    Parameters
    ----------
    shape : tuple of int
        ``(m, n_u)``.
    sigma : float
        Scale of the random starts (:func:`start_scale`).
    settings : PlanningSettings
        Gives the number of random starts.
    rng : numpy.random.Generator
        Seeded with :attr:`PlanningSettings.seed`; the planner draws its later starts from it too.

    Returns
    -------
    list of (ndarray, str, str)
        Each start, shape ``(m, n_u)``, its :attr:`Attempt.kind` and how it was made.
    """
    starts = [(np.zeros(shape), "direct from zero", "direct from zero")]
    starts += [(sigma * rng.standard_normal(shape), "random starts", f"direct from random start {i}")
               for i in range(settings.random_starts)]
    return starts


def _timed_terminal(problem: MotionProblem, u: Array) -> tuple[Iterate | None, float]:
    """:meth:`MotionProblem.terminal` at ``u``, and the seconds of one rollout (the second of two: the first may
    load the compiled kernels)."""
    problem.terminal(u)
    t0 = time.perf_counter()
    it = problem.terminal(u)
    return it, time.perf_counter() - t0


def _shooting(problem: MotionProblem, sigma: float, rng: np.random.Generator, settings: PlanningSettings,
              segments: int, stages: PlanningStages) -> list[Attempt]:
    """One round of :attr:`PlanningSettings.round_starts` multiple-shooting attempts (:mod:`.shooting`): from zero
    and from random starts at the start scale, the states on the straight line from start to goal."""
    if stages.over_budget():
        return []
    starts = [np.zeros(problem.shape)] + [sigma * rng.standard_normal(problem.shape)
                                          for _ in range(settings.round_starts - 1)]
    specs = [AttemptSpec([problem], u0, settings, "multiple shooting",
                         f"multiple shooting in {segments} segments from {'zero' if i == 0 else f'random start {i}'}",
                         segments) for i, u0 in enumerate(starts)]
    return stages.run("multiple shooting", continuation, specs, parallel=True)


def _wide_search(problem: MotionProblem, sigma: float, rng: np.random.Generator, settings: PlanningSettings,
                 stages: PlanningStages) -> list[Attempt]:
    """Rounds of random starts at 1 and 3 times the start scale, until one converges.

    For motions whose solutions lie far from the small inputs of the first attempts, which then end
    in a local minimum of the residual (a highly underactuated arm that must swing its passive
    links to bring them to rest). The attempts take :attr:`PlanningSettings.wide_iterations`
    iterations, as do those of the search that follows. At most
    :attr:`PlanningSettings.wide_rounds` rounds of :attr:`PlanningSettings.round_starts`, none
    started after the time budget.
    """
    found: list[Attempt] = []
    for r in range(settings.wide_rounds):
        if stages.over_budget():
            break
        scales = [_WIDE_SCALES[i % len(_WIDE_SCALES)] for i in range(settings.round_starts)]
        specs = [AttemptSpec([problem], scale * sigma * rng.standard_normal(problem.shape), settings, "wide search",
                             f"wide search round {r + 1}: random start at {scale:g} sigma") for scale in scales]
        found += stages.run(f"wide search round {r + 1}", continuation, specs, parallel=True)
        if any(a.converged for a in found):
            break
    return found


def _search(problem: MotionProblem, attempts: list[Attempt], sigma: float, rng: np.random.Generator,
            settings: PlanningSettings, stages: PlanningStages, segments: int = 1) -> list[Attempt]:
    """Rounds of further attempts that look for a local solution of lower norm than the best so far.

    Each round of :attr:`PlanningSettings.round_starts` attempts mixes hops from the best solution
    (relative perturbations of 30 % and 100 %) with random starts at 0.3 and 3 times the start scale;
    with ``segments`` > 1 each attempt starts by multiple shooting (where that found the first solution); the
    search ends after :attr:`PlanningSettings.search_rounds` rounds, or after
    :attr:`PlanningSettings.patience` rounds that did not lower the best norm, or at the time budget. Nothing
    is searched before a first attempt converged. Deterministic for a seed (a round depends only on the
    ones before) unless the time budget cuts it short.
    """
    found: list[Attempt] = []
    best = min((a for a in attempts if a.converged), key=lambda a: a.norm, default=None)
    idle = 0
    for r in range(settings.search_rounds):
        if best is None or idle >= settings.patience or stages.over_budget():
            break
        specs = []
        for i in range(settings.round_starts):
            start, scale = _SEARCH_STARTS[i % len(_SEARCH_STARTS)]
            noise = rng.standard_normal(best.u.shape)
            u0 = best.u * (1.0 + scale * noise) if start == "hop" else scale * sigma * noise
            what = f"{scale:.0%} hop from the best" if start == "hop" else f"random start at {scale:g} sigma"
            specs.append(AttemptSpec([problem], u0, settings, "search", f"search round {r + 1}: {what}", segments))
        round_attempts = stages.run(f"search round {r + 1}", continuation, specs, parallel=True)
        found += round_attempts
        better = min((a for a in round_attempts if a.converged and a.norm < best.norm * (1 - 1e-9)),
                     key=lambda a: a.norm, default=None)
        idle = 0 if better is not None else idle + 1
        best = better or best
    return found


def _failure(robot: Robot, attempts: list[Attempt], q_start: Array, q_goal: Array,
             tolerance: float, at_zero: float) -> PlanningError:
    """The error of a plan that no attempt converged: the best residual of each kind of attempt, whether
    any lowered it much below its value at zero input ``at_zero`` and, where the model shows it, why the
    goal cannot be reached."""
    kinds: dict[str, float] = {}
    for a in attempts:
        kinds[a.kind] = min(kinds.get(a.kind, np.inf), a.residual)
    best = min(attempts, key=lambda a: a.residual)
    per_kind = ", ".join(f"{kind} {r:.2e}" for kind, r in kinds.items())
    message = (f"planning did not reach the goal: best terminal residual {best.residual:.3e} > tolerance "
               f"{tolerance:.1e} after {len(attempts)} attempts (best of each: {per_kind})")
    if best.residual > _NO_PROGRESS * at_zero:
        message += (f"; no strategy lowered the residual below {_NO_PROGRESS:.0%} of its value at zero input "
                    f"({at_zero:.3e}): the goal is likely out of reach in m T")
    reach = passive_base_reach(robot, q_start, q_goal)
    if reach is None or abs(reach - q_goal[0]) < 1e-6:
        return PlanningError(message)
    frictionless = robot.links[0].viscous == 0 and robot.links[0].dry == 0  # type: ignore[union-attr]
    why = (f"; with a passive first joint in the horizontal plane the arm's angular momentum about joint 1 stays "
           f"zero from rest{'' if frictionless else ' but for that joint friction'}, which ties q1 to q2: for this "
           f"q2 goal a rest-to-rest motion ends at q1 = {np.degrees(reach):.2f} deg "
           f"{'(the goal cannot be reached)' if frictionless else 'without the friction'}")
    return PlanningError(message + why, unreachable=frictionless)


def passive_base_reach(robot: Robot, q_start: Array, q_goal: Array) -> float | None:
    """Where a 2-link arm with a passive first joint in the horizontal plane can put joint 1.

    Without friction at joint 1 its generalised momentum ``M_11(q_2) q_1' + M_12(q_2) q_2'`` is conserved
    (``q_1`` is cyclic and carries no torque), so from rest it stays 0 and
    ``q_1 = q_1(0) - int M_12 / M_11 dq_2`` along any motion: the final ``q_1`` follows from the final ``q_2``.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The model.
    q_start, q_goal : ndarray, shape (n,)
        Start and goal positions [rad].

    Returns
    -------
    float or None
        The final ``q_1`` [rad] for ``q_goal[1]``; None for any other robot.
    """
    from scipy.integrate import quad

    if not (isinstance(robot, PlanarArm) and robot.n == 2 and not robot.links[0].active and robot.gravity == 0):
        return None

    def slope(q2: float) -> float:
        M = robot.mass_matrix(np.array([0.0, q2]))
        return -M[0, 1] / M[0, 0]

    return float(q_start[0] + quad(slope, float(q_start[1]), float(q_goal[1]))[0])


def local_solutions(problem: MotionProblem, converged: list[Attempt]) -> list[LocalSolution]:
    """The distinct local solutions among converged attempts, least norm first.

    Two attempts found the same solution when their inputs agree to
    :data:`SAME_SOLUTION` relative to its norm.

    Parameters
    ----------
    problem : MotionProblem
        The motion planned.
    converged : list of Attempt
        Attempts that reached the goal.

    Returns
    -------
    list of LocalSolution
    """
    groups: list[list[Attempt]] = []
    for attempt in sorted(converged, key=lambda a: a.norm):
        same = next((g for g in groups if np.linalg.norm(attempt.u - g[0].u) <= SAME_SOLUTION * g[0].norm), None)
        if same is None:
            groups.append([attempt])
        else:
            same.append(attempt)
    out = []
    for group in groups:
        u = group[0].u
        samples = problem.timing.hold(u)
        torque = implied_torques(problem.robot, problem.model.trajectory(problem.x_start, samples), samples)
        out.append(LocalSolution(u, group[0].norm, float(np.max(np.abs(u))), float(np.max(np.abs(torque))),
                                 len(group)))
    return out
