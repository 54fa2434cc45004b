"""Offline feedforward planning (paper section IV; its ref. [5]).

The feedforward ``u_hat`` (m values, zero-order hold at ``T``) is the
minimum-norm rest-to-rest input sequence

    min ||u||^2   subject to   f^[m](x_hat_0, u) = x_hat_m,

with ``x_hat_0 = [q_start, 0]`` and ``x_hat_m = [q_goal, 0]``. Each iteration
takes the Levenberg-Marquardt step of eq. (15) on the terminal error ``e``,

    u <- u - S_mu^+ e,    S_mu^+ = S^T (S S^T + mu^2 I)^{-1},

accepting it when it lowers the terminal residual ``||e||`` and adapting
``mu``; once the goal is reached, Newton's method on the solution set
(:func:`_kkt_point`) moves to a first-order optimal point of least norm
(``u`` in the row space of ``S``).

The problem is non-convex and has several local minimum-norm solutions, and
plain iterations from a cold start can fail (the 3-link 90 deg turn does).
:func:`plan_feedforward` therefore tries: the direct problem from zero and
from seeded random starts, continuation in the goal (stepping the goal from
the start to its value and reusing each solution), continuation in the dry
friction (stepping it from 0 to its value) when nothing else converged, a
wider search at larger scales when still nothing did (:func:`_wide_search`),
and then rounds of hops from the best solution (:func:`_search`). It keeps the
converged solution of smallest norm among those at a KKT point (stationarity
at most :data:`KKT_TOLERANCE`), reports how it was found, and lists the
distinct local solutions of those points. With actuator limits, SLSQP then
solves the limited problem from them (:func:`_within_limits`).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .discretization import DiscreteModel
from .errors import PlanningError, RolloutError
from .limits import InputLimits
from .models import PlanarArm, Robot
from .pseudoinverse import regularized_solve
from .timing import Timing

Array = NDArray[np.float64]


#: Most RK4 steps that one minimum-norm iteration of planning may take: it rolls the motion out
#: (m a m_S substeps steps) once per input (m n_u), so its time grows with the cube of m. The bound
#: admits m = 200 for the paper's arms (a = 2, m_S = 6, 4 substeps): an iteration of a few seconds, a plan
#: of up to an hour (docs/planning.md).
MAX_ITERATION_STEPS = 2_000_000


def iteration_steps(timing: Timing, n_u: int) -> int:
    """RK4 steps of one minimum-norm iteration: one rollout of ``timing.m`` samples per input."""
    return timing.m * n_u * timing.m * timing.samples_per_T * timing.substeps


#: Factors by which the planner's LM damping ``mu`` falls after an accepted step and rises after a
#: rejected one.
_DAMPING_DOWN = np.sqrt(5.0)
_DAMPING_UP = np.sqrt(8.0)


@dataclass(frozen=True)
class PlanningSettings:
    """Settings of the feedforward solver.

    Attributes
    ----------
    tolerance : float
        Required terminal residual ``||f^[m](x_0, u) - x_goal||`` (rad, rad/s mixed).
    max_iterations : int
        Iterations per attempt (per continuation stage).
    random_starts : int
        Seeded random initial sequences tried after the zero start.
    seed : int
        Seed of the random starts.
    start_scale : float or None
        Standard deviation of the random starts, in input units; ``None``
        derives it from a bang-bang estimate of the active-joint motion.
    continuation_stages : int
        Stages of the goal and friction continuations.
    mu0 : float
        Initial damping ``mu`` of the LM steps, relative to the RMS row norm of ``S``.
    stall_window, stall_decrease : int, float
        An attempt stops as stalled (at a local minimum of the residual) when
        ``stall_window`` iterations lowered the residual by less than the
        fraction ``stall_decrease``.
    stationarity_tolerance : float
        First-order optimality (:func:`stationarity`) at which the minimum-norm
        iterations stop.
    search_rounds, round_starts, patience : int
        The search for a lower-norm local solution (:func:`_search`): at most
        ``search_rounds`` rounds of ``round_starts`` attempts, ending after
        ``patience`` rounds without a lower norm.
    wide_rounds, wide_iterations : int
        Where no first attempt converged, the wider search (:func:`_wide_search`): at most
        ``wide_rounds`` rounds of ``round_starts`` random starts at larger scales, each
        with ``wide_iterations`` iterations.
    time_budget : float
        Seconds after which no further round of the wider search or of the search is started
        (the first attempts always run).
    kkt_iterations : int
        Most minimum-norm (Newton-KKT) iterations per attempt.
    """

    tolerance: float = 1e-10
    max_iterations: int = 200
    random_starts: int = 6
    seed: int = 0
    start_scale: float | None = None
    continuation_stages: int = 6
    mu0: float = 0.1
    stall_window: int = 25
    stall_decrease: float = 1e-3
    stationarity_tolerance: float = 1e-10
    kkt_iterations: int = 50
    search_rounds: int = 4
    round_starts: int = 8
    patience: int = 2
    wide_rounds: int = 4
    wide_iterations: int = 1000
    time_budget: float = 300.0


@dataclass
class Attempt:
    """Outcome of one solver run.

    Attributes
    ----------
    strategy : str
        How it started (zero, a random start, a continuation).
    u : ndarray, shape (m, n_u)
        Where it ended.
    residual : float
        Terminal residual there.
    iterations : int
        Iterations it took.
    converged : bool
        Whether it reached the terminal tolerance.
    stationarity : float
        :func:`stationarity` where it ended (NaN if it never got a Jacobian).
    """

    strategy: str
    u: Array
    residual: float
    iterations: int
    converged: bool
    stationarity: float = np.nan

    @property
    def norm(self) -> float:
        return float(np.linalg.norm(self.u))


@dataclass(frozen=True)
class PlanningProgress:
    """Where planning is; :func:`plan_feedforward` passes one to its ``progress`` callback when a stage
    starts and after each of the stage's runs.

    Attributes
    ----------
    stage : str
        ``"first attempts"``, a wider search or search round, or the limited problem.
    done, total : int
        Runs of the stage finished, and in it.
    elapsed : float
        Seconds since planning started.
    stage_elapsed : float
        Seconds since the stage started.
    best_norm : float
        Least ``||u||`` of a converged attempt so far (NaN before one).
    iteration_time : float
        Estimated seconds of one minimum-norm iteration (one rollout of the motion per input, timed once).
    budget_left : float or None
        Seconds until no further round starts (:attr:`PlanningSettings.time_budget`; None during the first
        attempts, which always run).
    """

    stage: str
    done: int
    total: int
    elapsed: float
    stage_elapsed: float
    best_norm: float
    iteration_time: float
    budget_left: float | None

    @property
    def stage_left(self) -> float | None:
        """Estimated seconds to the end of the stage: its time per finished run times the runs left
        (None before one finished)."""
        return self.stage_elapsed / self.done * (self.total - self.done) if self.done else None


class PlanningStages:
    """Runs a planner's stages, each a list of independent runs, and reports them to ``progress``.

    Parameters
    ----------
    parallel_map : callable
        ``map``-like, for the stages run in parallel.
    progress : callable or None
        Called with a :class:`PlanningProgress` at each stage's start and after each run.
    iteration_time : float
        The :attr:`PlanningProgress.iteration_time` to report (NaN where unknown).
    """

    def __init__(self, parallel_map: Callable[..., Any], progress: Callable[[PlanningProgress], None] | None,
                 iteration_time: float) -> None:
        self._map, self._progress, self._iteration_time = parallel_map, progress, iteration_time
        self._start = time.monotonic()
        self._deadline: float | None = None
        self._best_norm = np.nan

    def start_budget(self, seconds: float) -> None:
        """No further round starts ``seconds`` from now."""
        self._deadline = time.monotonic() + seconds

    def over_budget(self) -> bool:
        """Whether the time budget (:meth:`start_budget`) has run out."""
        return self._deadline is not None and time.monotonic() > self._deadline

    def run(self, stage: str, fn: Callable[[Any], Any], items: list[Any], parallel: bool = False) -> list[Any]:
        """``fn`` over ``items`` (over ``parallel_map`` if ``parallel``), reporting each result.

        Parameters
        ----------
        stage : str
            Its name in the reports.
        fn : callable
            One run; an :class:`Attempt` result updates the best norm.
        items : list
            The runs' arguments.
        parallel : bool
            Over ``parallel_map`` (else in this process).

        Returns
        -------
        list
            The results, in order.
        """
        t0 = time.monotonic()
        results: list[Any] = []
        self._report(stage, 0, len(items), t0)
        for result in (self._map if parallel else map)(fn, items):
            results.append(result)
            if isinstance(result, Attempt) and result.converged and not result.norm >= self._best_norm:
                self._best_norm = result.norm
            self._report(stage, len(results), len(items), t0)
        return results

    def _report(self, stage: str, done: int, total: int, stage_start: float) -> None:
        if self._progress is None:
            return
        now = time.monotonic()
        left = None if self._deadline is None else max(self._deadline - now, 0.0)
        self._progress(PlanningProgress(stage, done, total, now - self._start, now - stage_start, self._best_norm,
                                        self._iteration_time, left))


@dataclass(frozen=True)
class LocalSolution:
    """One distinct local solution of the minimum-norm problem, as the attempts found it.

    Attributes
    ----------
    u : ndarray, shape (m, n_u)
        The input sequence.
    norm : float
        ``||u||``.
    peak_input : float
        ``max |u|`` [input units].
    peak_torque : float
        Largest |active-joint torque| along the motion [N m; N for a cart]
        (the input itself in torque mode).
    attempts : int
        How many attempts ended at it.
    """

    u: Array
    norm: float
    peak_input: float
    peak_torque: float
    attempts: int


@dataclass
class FeedforwardPlan:
    """The planned motion.

    Attributes
    ----------
    u_hat : ndarray, shape (m, n_u)
        Feedforward input sequence.
    x_start, x_goal : ndarray, shape (2n,)
        Desired start and final states.
    residual : float
        Terminal residual ``||f^[m](x_start, u_hat) - x_goal||``.
    strategy : str
        How the kept solution was found.
    stationarity : float
        :func:`stationarity` of ``u_hat``: 0 at an exact minimum-norm (KKT) point.
    attempts : list of Attempt
        Every solver run, in order.
    solutions : list of LocalSolution
        The distinct local solutions the converged attempts found without the limits, least norm
        first (without limits ``u_hat`` is the first).
    limits : InputLimits
        The actuator limits ``u_hat`` respects (none by default).
    """

    u_hat: Array
    x_start: Array
    x_goal: Array
    residual: float
    strategy: str
    stationarity: float
    attempts: list[Attempt] = field(default_factory=list)
    solutions: list[LocalSolution] = field(default_factory=list)
    limits: InputLimits = field(default_factory=InputLimits)

    @property
    def iterations(self) -> int:
        return sum(a.iterations for a in self.attempts)


@dataclass
class _Iterate:
    """An input sequence with the values ``e`` of the constraints ``e(u) = 0`` there and their Jacobian ``S``
    (the terminal error and ``S`` of eq. (3); with actuator limits also the bounds the sequence is at)."""

    u: Array
    e: Array
    S: Array

    @property
    def residual(self) -> float:
        return float(np.linalg.norm(self.e))


#: The constraints of a minimum-norm problem at an input sequence (None where they cannot be evaluated).
Constraints = Callable[[Array], "_Iterate | None"]


def _evaluate(model: DiscreteModel, block_len: int, x0: Array, goal: Array, u: Array) -> _Iterate | None:
    """The terminal constraint ``f^[m](x0, u) - goal`` and ``S`` at ``u`` (None where the rollout fails)."""
    try:
        xm, _, S = model.rollout(x0, u, block_len)
    except RolloutError:
        return None
    if not np.all(np.isfinite(xm)):
        return None
    return _Iterate(u, xm - goal, S)


def _row_scale(S: Array) -> float:
    """RMS row norm of ``S``: the unit of the planner's damping ``mu``."""
    return float(np.sqrt(np.mean(np.sum(S**2, axis=1)))) or 1.0


def _feasibility(model: DiscreteModel, block_len: int, x0: Array, goal: Array, it0: _Iterate,
                 settings: PlanningSettings, max_iterations: int) -> tuple[_Iterate, int]:
    """Levenberg-Marquardt on the terminal error, steps ``-S_mu^+ e`` (eq. 15)."""
    cur = it0
    scale = _row_scale(cur.S)
    mu = settings.mu0 * scale
    it = 0
    history = [cur.residual]
    while it < max_iterations and cur.residual >= settings.tolerance and mu < 1e6 * scale:
        if len(history) > settings.stall_window and \
                cur.residual > (1.0 - settings.stall_decrease) * history[-1 - settings.stall_window]:
            break  # stalled at a local minimum of the residual
        it += 1
        step = -regularized_solve(cur.S, cur.e, mu).reshape(cur.u.shape)  # eq. (15)
        new = _evaluate(model, block_len, x0, goal, cur.u + step)
        if new is not None and new.residual < cur.residual:
            cur = new
            mu = max(mu / _DAMPING_DOWN, 1e-7 * scale)
        else:
            mu *= _DAMPING_UP
        history.append(cur.residual)
    return cur, it


def _min_norm_solve(model: DiscreteModel, block_len: int, x0: Array, goal: Array, u0: Array,
                    settings: PlanningSettings, strategy: str) -> Attempt:
    """Reach the goal from ``u0`` (:func:`_feasibility`), then a minimum-norm point of the solution set
    (:func:`_kkt_point`)."""
    cur = _evaluate(model, block_len, x0, goal, u0)
    if cur is None:
        return Attempt(strategy, u0, np.inf, 0, False, np.nan)
    cur, iterations = _feasibility(model, block_len, x0, goal, cur, settings, settings.max_iterations)
    if cur.residual < settings.tolerance:
        cur, kkt_iterations = _kkt_point(functools.partial(_evaluate, model, block_len, x0, goal), cur, settings)
        iterations += kkt_iterations
    converged = cur.residual < settings.tolerance
    return Attempt(strategy, cur.u, cur.residual, iterations, converged, stationarity(cur.S, cur.u))


def stationarity(S: Array, u: Array) -> float:
    """First-order optimality of ``min ||u||^2 s.t. f^[m](x_0, u) = x_goal`` at a feasible ``u``.

    At a KKT point ``u = -S^T lambda`` lies in the row space of ``S``; the
    measure is the part of ``u`` outside it, relative to ``u``.

    Parameters
    ----------
    S : ndarray, shape (2n, m n_u)
        ``d f^[m] / d u`` at ``u``.
    u : ndarray, shape (m, n_u)
        The input sequence.

    Returns
    -------
    float
        ``||(I - S^+ S) u|| / ||u||`` (0 at a KKT point).
    """
    u = np.ravel(u)
    return float(np.linalg.norm(u - np.linalg.pinv(S) @ (S @ u)) / max(np.linalg.norm(u), 1e-300))


def _project(evaluate: Constraints, it: _Iterate, tolerance: float) -> _Iterate | None:
    """Back onto the solution set ``e(u) = 0`` (``f^[m](x_0, u) = x_goal``) by minimum-norm Newton corrections
    ``u <- u - S^+ e`` (quadratic near it); None if they do not get there."""
    for _ in range(_PROJECTION_STEPS):
        if it.residual < tolerance:
            return it
        step = np.linalg.lstsq(it.S, it.e, rcond=None)[0]
        new = evaluate(it.u - step.reshape(it.u.shape))
        if new is None or new.residual >= it.residual:
            return None
        it = new
    return it if it.residual < tolerance else None


def _reduced_hessian(evaluate: Constraints, it: _Iterate, lam: Array, Z: Array) -> Array | None:
    """``Z^T (I + sum_i lambda_i d^2 e_i / du^2) Z``: the Hessian of the Lagrangian on the tangent space,
    by forward differences of its exact gradient ``u + S(u)^T lambda`` along the columns of ``Z`` (one
    rollout a column; the step balances truncation and rounding, so the Newton steps stay quadratic to
    about 1e-8)."""
    u = it.u.ravel()
    h = _HESSIAN_STEP * max(1.0, float(np.linalg.norm(u)))
    HZ = Z.copy()
    for j in range(Z.shape[1]):
        side = evaluate((u + h * Z[:, j]).reshape(it.u.shape))
        if side is None:
            return None
        HZ[:, j] += (side.S - it.S).T @ lam / h
    M = Z.T @ HZ
    return 0.5 * (M + M.T)


def _kkt_point(evaluate: Constraints, cur: _Iterate, settings: PlanningSettings) -> tuple[_Iterate, int]:
    """From a feasible ``cur``, a KKT point of ``min 1/2 ||u||^2 s.t. e(u) = 0`` (``f^[m](x_0, u) = x_goal``,
    and the active bounds of a limited problem, :meth:`LimitedProblem.polish`).

    Newton's method on the solution set (SQP with a second-order correction):
    the multipliers ``lambda`` solve ``u + S^T lambda = 0`` in least squares,
    the step ``d = -Z M^{-1} Z^T u`` lies in the null space ``Z`` of ``S``
    with ``M`` the reduced Hessian of the Lagrangian (its eigenvalues kept
    positive, so that ``d`` descends, and its length at most half of
    ``||u||``), and the trial ``u + alpha d`` is
    projected back onto the solution set (:func:`_project`); where no step
    length of it helps, steepest descent on the solution set is tried. A trial is
    accepted when it lowers ``||u||`` (:func:`_better`); the iterations stop at a stationarity
    (:func:`stationarity`) of :attr:`PlanningSettings.stationarity_tolerance`.
    Every iterate stays feasible, so ``||u||`` is the merit function.
    """
    iterations = 0
    while iterations < settings.kkt_iterations and stationarity(cur.S, cur.u) > settings.stationarity_tolerance:
        iterations += 1
        u = cur.u.ravel()
        _, sv, Vt = np.linalg.svd(cur.S)
        rank = int(np.sum(sv > sv[0] * 1e-13))
        Z = Vt[rank:].T  # null space of S: the tangent space of the solution set
        lam = -np.linalg.lstsq(cur.S.T, u, rcond=None)[0]  # multipliers: u + S^T lambda = 0
        M = _reduced_hessian(evaluate, cur, lam, Z)
        if M is None:
            break
        w, V = np.linalg.eigh(M)  # negative curvature: the step follows it with the curvature's magnitude
        w = np.maximum(np.abs(w), _MIN_CURVATURE * max(1.0, float(np.max(np.abs(w)))))
        newton = -Z @ (V @ ((V.T @ (Z.T @ u)) / w))
        accepted = None
        for d in (newton, -Z @ (Z.T @ u)):  # the Newton step, else steepest descent on the solution set
            d = d * min(1.0, _MAX_STEP * float(np.linalg.norm(u)) / max(float(np.linalg.norm(d)), 1e-300))
            accepted = _line_search(evaluate, cur, d, settings.tolerance)
            if accepted is not None:
                break
        if accepted is None:
            break
        cur = accepted
    return cur, iterations


def _line_search(evaluate: Constraints, cur: _Iterate, d: Array, tolerance: float) -> _Iterate | None:
    """The first of ``u + d, u + d / 2, ...`` that, projected back onto the solution set, is
    :func:`_better`; None if none of :data:`_STEP_HALVINGS` is."""
    for alpha in 0.5 ** np.arange(_STEP_HALVINGS):
        trial = evaluate((cur.u.ravel() + alpha * d).reshape(cur.u.shape))
        if trial is not None:
            trial = _project(evaluate, trial, tolerance)
        if trial is not None and _better(trial, cur):
            return trial
    return None


def _better(trial: _Iterate, cur: _Iterate) -> bool:
    """A lower ``||u||``; or, where the decrease is below rounding (near a KKT point), a lower
    stationarity at a norm that rounding cannot tell apart."""
    norm, cur_norm = float(np.linalg.norm(trial.u)), float(np.linalg.norm(cur.u))
    if norm < cur_norm * (1.0 - _ROUNDING):
        return True
    return norm <= cur_norm * (1.0 + _ROUNDING) and stationarity(trial.S, trial.u) < stationarity(cur.S, cur.u)


#: Stationarity up to which a converged attempt counts as a first-order optimal (KKT) point.
KKT_TOLERANCE = 1e-8
#: Minimum-norm Newton corrections that :func:`_project` takes at most.
_PROJECTION_STEPS = 8
#: Relative step of the forward differences of the Lagrangian's gradient (about the root of the rounding unit).
_HESSIAN_STEP = 1e-8
#: Smallest curvature kept in the reduced Hessian, relative to its largest.
_MIN_CURVATURE = 1e-3
#: Longest KKT step, relative to ``||u||``.
_MAX_STEP = 0.5
#: Relative change of ``||u||`` below which it is rounding.
_ROUNDING = 1e-13
#: Step halvings of a KKT iteration before it gives up.
_STEP_HALVINGS = 20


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


@dataclass
class _AttemptSpec:
    """One independent solver run: a sequence of (model, goal) stages from ``u0``; picklable."""

    models: list[DiscreteModel]
    goals: list[Array]
    block_len: int
    x0: Array
    u0: Array
    settings: PlanningSettings
    strategy: str


def _continuation(spec: _AttemptSpec) -> Attempt:
    """Solve a sequence of problems, each started from the previous solution (one stage: a direct solve);
    stops at the first stage that does not converge, with the residual to the last stage's goal."""
    u, total = spec.u0, 0
    attempt = None
    for model, goal in zip(spec.models, spec.goals):
        attempt = _min_norm_solve(model, spec.block_len, spec.x0, goal, u, spec.settings, spec.strategy)
        total += attempt.iterations
        if not attempt.converged:  # the path of solutions is lost: later stages start from a non-solution
            break
        u = attempt.u
    assert attempt is not None
    if not attempt.converged and len(spec.goals) > 1:
        final = _evaluate(spec.models[-1], spec.block_len, spec.x0, spec.goals[-1], attempt.u)
        attempt.residual = final.residual if final is not None else np.inf  # against the final goal
    attempt.iterations = total
    return attempt


def plan_feedforward(robot: Robot, timing: Timing, q_start: Array, q_goal: Array,
                     settings: PlanningSettings | None = None,
                     parallel_map: Callable[..., Any] = map,
                     limits: InputLimits | None = None,
                     progress: Callable[[PlanningProgress], None] | None = None) -> FeedforwardPlan:
    """Minimum-norm rest-to-rest feedforward ``u_hat`` (m values).

    With actuator limits, the least-norm local solutions found without them are
    the starts of the limited problem (:func:`_within_limits`).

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
    n = robot.n
    x0 = np.concatenate([np.asarray(q_start, float), np.zeros(n)])
    xg = np.concatenate([np.asarray(q_goal, float), np.zeros(n)])
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    block_len = timing.samples_per_T
    shape = (timing.m, robot.n_u)
    rng = np.random.default_rng(settings.seed)
    sigma = settings.start_scale or start_scale(robot, timing, x0[:n], xg[:n])
    at_zero, rollout_time = _timed_evaluate(model, block_len, x0, xg, np.zeros(shape))
    stages = PlanningStages(parallel_map, progress, rollout_time * max(shape[0] * shape[1] - 2 * n, 1))

    def direct(u0: Array, strategy: str) -> _AttemptSpec:
        return _AttemptSpec([model], [xg], block_len, x0, u0, settings, strategy)  # late binding: the current settings

    fractions = np.linspace(0.0, 1.0, settings.continuation_stages + 1)[1:]
    goals = [x0 + s * (xg - x0) for s in fractions]
    specs = [direct(u0, strategy) for u0, strategy in first_starts(shape, sigma, settings, rng)]
    specs.append(_AttemptSpec([model] * len(goals), goals, block_len, x0, np.zeros(shape), settings,
                              f"goal continuation in {len(goals)} stages"))
    attempts = stages.run("first attempts", _continuation, specs, parallel=True)
    if not any(a.converged for a in attempts):
        # first the goal without dry friction, then the friction up to its value
        frictionless = DiscreteModel(robot.with_dry_friction_scaled(0.0), timing.T_S, timing.substeps)
        models = [frictionless] * len(fractions)
        models += [DiscreteModel(robot.with_dry_friction_scaled(s), timing.T_S, timing.substeps) for s in fractions]
        attempts += stages.run("dry-friction continuation", _continuation, [
            _AttemptSpec(models, goals + [xg] * len(fractions), block_len, x0, np.zeros(shape), settings,
                         f"goal then dry-friction continuation in {2 * len(fractions)} stages")])
    stages.start_budget(settings.time_budget)
    if not any(a.converged for a in attempts):
        # a hard problem: wider starts, and long attempts from here on
        settings = replace(settings, max_iterations=settings.wide_iterations)
        attempts += _wide_search(direct, shape, sigma, rng, settings, stages)
    attempts += _search(attempts, direct, sigma, rng, settings, stages)
    converged = [a for a in attempts if a.converged]
    if not converged:
        raise _failure(robot, attempts, x0[:n], xg[:n], settings.tolerance,
                       at_zero.residual if at_zero is not None else np.inf)
    plan = least_norm_plan(robot, timing, model, x0, xg, attempts)
    if limits is None or not limits.any:
        return plan
    return _within_limits(robot, timing, model, plan, limits, settings, stages)


def least_norm_plan(robot: Robot, timing: Timing, model: DiscreteModel, x_start: Array, x_goal: Array,
                    attempts: list[Attempt], limits: InputLimits | None = None) -> FeedforwardPlan:
    """The plan of the least-norm converged attempt among the first-order optimal ones (among all converged
    ones where none is: a minimum-norm phase may stop short of a KKT point).

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The controller's model.
    timing : Timing
        The motion's time grid.
    model : DiscreteModel
        ``robot`` at ``T_S``.
    x_start, x_goal : ndarray, shape (2n,)
        The motion's rest states.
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
    return FeedforwardPlan(best.u, x_start, x_goal, best.residual, best.strategy, best.stationarity, attempts,
                           local_solutions(robot, timing, model, x_start, optimal), limits or InputLimits())


def first_starts(shape: tuple[int, int], sigma: float, settings: PlanningSettings,
                 rng: np.random.Generator) -> list[tuple[Array, str]]:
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
    list of (ndarray, str)
        Each start, shape ``(m, n_u)``, and how it was made.
    """
    starts = [(np.zeros(shape), "direct from zero")]
    starts += [(sigma * rng.standard_normal(shape), f"direct from random start {i}") for i in range(settings.random_starts)]
    return starts


def _timed_evaluate(model: DiscreteModel, block_len: int, x0: Array, goal: Array,
                    u: Array) -> tuple[_Iterate | None, float]:
    """:func:`_evaluate` at ``u``, and the seconds of one rollout (the second of two: the first may load the
    compiled kernels)."""
    _evaluate(model, block_len, x0, goal, u)
    t0 = time.perf_counter()
    it = _evaluate(model, block_len, x0, goal, u)
    return it, time.perf_counter() - t0


def _wide_search(direct: Callable[[Array, str], _AttemptSpec], shape: tuple[int, int], sigma: float,
                 rng: np.random.Generator, settings: PlanningSettings, stages: PlanningStages) -> list[Attempt]:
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
        specs = [direct(scale * sigma * rng.standard_normal(shape),
                        f"wide search round {r + 1}: random start at {scale:g} sigma") for scale in scales]
        found += stages.run(f"wide search round {r + 1}", _continuation, specs, parallel=True)
        if any(a.converged for a in found):
            break
    return found


#: Scales of the wider search's random starts, relative to the start scale.
_WIDE_SCALES = (1.0, 3.0)


def _search(attempts: list[Attempt], direct: Callable[[Array, str], _AttemptSpec], sigma: float,
            rng: np.random.Generator, settings: PlanningSettings, stages: PlanningStages) -> list[Attempt]:
    """Rounds of further attempts that look for a local solution of lower norm than the best so far.

    Each round of :attr:`PlanningSettings.round_starts` attempts mixes hops from the best solution
    (relative perturbations of 30 % and 100 %) with random starts at 0.3 and 3 times the start scale;
    the search ends after :attr:`PlanningSettings.search_rounds` rounds, or after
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
            kind, scale = _SEARCH_KINDS[i % len(_SEARCH_KINDS)]
            noise = rng.standard_normal(best.u.shape)
            u0 = best.u * (1.0 + scale * noise) if kind == "hop" else scale * sigma * noise
            what = f"{scale:.0%} hop from the best" if kind == "hop" else f"random start at {scale:g} sigma"
            specs.append(direct(u0, f"search round {r + 1}: {what}"))
        round_attempts = stages.run(f"search round {r + 1}", _continuation, specs, parallel=True)
        found += round_attempts
        better = min((a for a in round_attempts if a.converged and a.norm < best.norm * (1 - 1e-9)),
                     key=lambda a: a.norm, default=None)
        idle = 0 if better is not None else idle + 1
        best = better or best
    return found


#: The kinds of start in a search round: hops from the best by a relative scale, random starts at a
#: multiple of the start scale.
_SEARCH_KINDS = (("hop", 0.3), ("hop", 1.0), ("random", 0.3), ("random", 3.0))


def _failure(robot: Robot, attempts: list[Attempt], q_start: Array, q_goal: Array,
             tolerance: float, at_zero: float) -> PlanningError:
    """The error of a plan that no attempt converged: the best residual of each kind of attempt, whether
    any lowered it much below its value at zero input ``at_zero`` and, where the model shows it, why the
    goal cannot be reached."""
    kinds: dict[str, float] = {}
    for a in attempts:
        kind = ("wide search" if a.strategy.startswith("wide search") else
                "random starts" if "random start" in a.strategy else a.strategy)
        kinds[kind] = min(kinds.get(kind, np.inf), a.residual)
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


#: Fraction of the zero-input residual above which a failed plan made no real progress.
_NO_PROGRESS = 0.5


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


def local_solutions(robot: Robot, timing: Timing, model: DiscreteModel, x0: Array,
                    converged: list[Attempt]) -> list[LocalSolution]:
    """The distinct local solutions among converged attempts, least norm first.

    Two attempts found the same solution when their inputs agree to
    :data:`SAME_SOLUTION` relative to its norm.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The controller's model.
    timing : Timing
        The motion's time grid.
    model : DiscreteModel
        ``robot`` at ``T_S``.
    x0 : ndarray, shape (2n,)
        Start state.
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
        samples = timing.hold(u)
        torque = implied_torques(robot, model.trajectory(x0, samples), samples)
        out.append(LocalSolution(u, group[0].norm, float(np.max(np.abs(u))), float(np.max(np.abs(torque))),
                                 len(group)))
    return out


#: Relative distance of two inputs below which they are one local solution.
SAME_SOLUTION = 1e-4


def implied_torques(robot: Robot, x: Array, u_samples: Array) -> Array:
    """Active-joint torques along a motion (the input itself in torque mode).

    The input of sample k acts from sample k on; the last state takes the last input.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The model.
    x : ndarray, shape (N + 1, 2n)
        States at every sample.
    u_samples : ndarray, shape (N, n_u)
        Inputs at every sample.

    Returns
    -------
    ndarray, shape (N + 1, n_u)
        [N m; N for a cart].
    """
    n = robot.n
    u_at = np.vstack([u_samples, u_samples[-1:]])
    out = np.empty((len(x), robot.n_u))
    for k, (xk, u) in enumerate(zip(x, u_at)):
        qdd = robot.accelerations(xk[:n], xk[n:], u)
        out[k] = robot.implied_torque(xk[:n], xk[n:], qdd)
    return out


def implied_torque_sensitivities(robot: Robot, model: DiscreteModel, x0: Array, u: Array,
                                 block_len: int) -> tuple[Array, Array]:
    """Active-joint torques at every sample of a motion and their exact derivatives by the input values.

    The state's sensitivity ``Z_k = dx_k/du`` follows the sample maps, ``Z_{k+1} = A_k Z_k + B_k E_k``
    (``E_k`` selects the value held at sample k); at each sample the torque ``tau = ID_K(q, q', q'')``
    with ``q'' = f_c(x, u)`` differentiates as ``dID_K/dx + M_K dq''/dx`` by the state and ``M_K dq''/du``
    by the input (:meth:`DiscreteModel.inverse_dynamics`, :meth:`DiscreteModel.continuous_jacobians`).
    The last state takes the last input, as in :func:`implied_torques`.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The model.
    model : DiscreteModel
        ``robot`` at the sample time.
    x0 : ndarray, shape (2n,)
        Start state.
    u : ndarray, shape (m, n_u)
        Input values, each held for ``block_len`` samples.
    block_len : int
        Samples per value.

    Returns
    -------
    tau : ndarray, shape (N + 1, n_u)
        [N m; N for a cart], ``N = m block_len``.
    dtau : ndarray, shape (N + 1, n_u, m n_u)
        ``d tau_k / d u`` (columns as in ``S``).
    """
    n, n_u, active = robot.n, robot.n_u, robot.active
    samples = np.repeat(u, block_len, axis=0)
    N = len(samples)
    tau, dtau = np.empty((N + 1, n_u)), np.zeros((N + 1, n_u, u.size))
    x, Z = np.asarray(x0, dtype=float), np.zeros((2 * n, u.size))
    for k in range(N + 1):
        b = min(k, N - 1) // block_len
        uk = samples[min(k, N - 1)]
        xdot, fx, fu = model.continuous_jacobians(x, uk)
        force, dx, mass = model.inverse_dynamics(x, xdot[n:])
        tau[k] = force[active]
        dtau[k] = (dx[active] + mass[active] @ fx[n:]) @ Z
        dtau[k][:, b * n_u:(b + 1) * n_u] += mass[active] @ fu[n:]
        if k < N:
            x_next, A, B = model.rollout(x, uk[None, :])
            Z = A @ Z
            Z[:, b * n_u:(b + 1) * n_u] += B
            x = x_next
    return tau, dtau


def _within_limits(robot: Robot, timing: Timing, model: DiscreteModel, plan: FeedforwardPlan, limits: InputLimits,
                   settings: PlanningSettings, stages: PlanningStages) -> FeedforwardPlan:
    """The least-norm plan within actuator limits, from the local solutions found without them.

    A local solution within the limits is kept as it is; from each of the others (clipped to the
    input limits) and from zero, SLSQP solves ``min ||u||^2`` subject to the terminal constraint (with its
    exact Jacobian ``S``), the input bounds and the implied torque's bounds at every sample (with
    :func:`implied_torque_sensitivities`). The least-norm result within the limits and at the
    terminal tolerance becomes ``u_hat``; its stationarity is measured on the active set (the rows
    of ``S``, of the input bounds and of the torque bounds it is at).

    Raises
    ------
    PlanningError
        When none is within the limits at the terminal tolerance.
    """
    block_len = timing.samples_per_T
    limited = LimitedProblem(robot, model, block_len, plan.x_start, plan.x_goal, limits, settings)
    candidates: list[tuple[Array, str]] = []
    starts: list[tuple[Array, str]] = []
    for i, solution in enumerate(plan.solutions[:_LIMITED_STARTS]):
        if max(limited.excesses(solution.u)) == 0.0:
            candidates.append((solution.u, f"local solution {i + 1}, within the limits"))
        else:
            starts.append((solution.u, f"limited problem from local solution {i + 1}"))
    starts.append((np.zeros_like(plan.u_hat), "limited problem from zero"))
    kept, excesses = [np.inf], [np.inf]  # terminal residuals of the solves within the limits; excess of the others
    for (_, strategy), it in zip(starts, stages.run("limited problem", limited.solve, [u0 for u0, _ in starts])):
        if it is None:
            continue
        if limited.keeps(it.u):
            kept.append(it.residual)
            if it.residual < settings.tolerance:
                candidates.append((it.u, strategy))
        else:
            excesses.append(max(limited.excesses(it.u)))
    if not candidates:
        best = plan.solutions[0]
        needs = " and ".join(f"peak |{what}| {peak:.4g}" for what, peak, bound in
                             (("u", best.peak_input, limits.input), ("torque", best.peak_torque, limits.torque))
                             if bound is not None)
        ended = (f"the best that keeps the limits ends at terminal residual {min(kept):.2e}" if len(kept) > 1 else
                 f"none keeps the limits (the least excess over them {min(excesses):.1%})")
        raise PlanningError(f"no plan within the actuator limits reaches the goal: the least-norm plan without them "
                            f"needs {needs}; of the limited problem's solves from {len(starts)} starts, {ended}",
                            limited=True)
    u, strategy = min(candidates, key=lambda c: float(np.linalg.norm(c[0])))
    it = limited.terminal(u)
    return replace(plan, u_hat=u, residual=it.residual, strategy=strategy,
                   stationarity=stationarity(np.vstack([it.S, limited.active_rows(u)]), u), limits=limits)


#: Local solutions tried as starts of the limited problem.
_LIMITED_STARTS = 5
#: Relative excess over an input limit that rounding may leave (the inputs are clipped to it).
_LIMIT_SLACK = 1e-12
#: Relative excess over a torque limit that SLSQP's inequality constraints may leave.
_TORQUE_SLACK = 1e-9
#: Relative distance to an input limit, and to a torque limit, within which it counts as active.
_ACTIVE_INPUT, _ACTIVE_TORQUE = 1e-9, 1e-7


class LimitedProblem:
    """``min 1/2 ||u||^2`` s.t. ``f^[m](x_0, u) = x_goal``, the input bounds and, where set, the torque
    bounds at every sample: its constraints with their exact derivatives, SLSQP on it, and Newton's method on
    the active set where SLSQP ends."""

    def __init__(self, robot: Robot, model: DiscreteModel, block_len: int, x0: Array, goal: Array,
                 limits: InputLimits, settings: PlanningSettings) -> None:
        self.robot, self.model, self.block_len, self.x0, self.goal, self.limits, self.settings = \
            robot, model, block_len, x0, goal, limits, settings
        self._cache: dict[tuple[str, bytes], Any] = {}

    def _once(self, what: str, v: Array, compute: Callable[[], Any]) -> Any:
        """``compute()`` for the point ``v``, kept until another point is asked for."""
        key = (what, v.tobytes())
        if key not in self._cache:
            value = compute()
            self._cache = {k: c for k, c in self._cache.items() if k[1] == key[1]}
            self._cache[key] = value
        return self._cache[key]

    def terminal(self, u: Array) -> _Iterate:
        def compute() -> _Iterate:
            it = _evaluate(self.model, self.block_len, self.x0, self.goal, u)
            if it is None:
                raise RolloutError("a rollout failed inside the limited problem")
            return it
        return self._once("terminal", u, compute)

    def torques(self, u: Array) -> tuple[Array, Array]:
        """Implied torques (N + 1, n_u) and their derivatives (N + 1, n_u, m n_u)."""
        return self._once("torque", u, lambda: implied_torque_sensitivities(self.robot, self.model, self.x0, u,
                                                                            self.block_len))

    def excesses(self, u: Array) -> tuple[float, float]:
        """The largest relative excess of ``u``, and of its torques, over the limits (0 within them)."""
        torque = 0.0 if self.limits.torque is None else self.limits.torque_excess(self.torques(u)[0])
        return self.limits.excess(u), torque

    def keeps(self, u: Array) -> bool:
        """Whether ``u`` keeps the limits up to the slack that rounding may leave."""
        inputs, torque = self.excesses(u)
        return inputs <= _LIMIT_SLACK and torque <= _TORQUE_SLACK

    def sides(self, u: Array) -> Array:
        """The bounds ``u`` is at: +1 at an upper bound, -1 at a lower one, 0 within them, for each input value (in
        the order of ``u.ravel()``) and then, with torque limits, for the torque of each sample and active joint
        (as ``tau.ravel()``); within :data:`_ACTIVE_INPUT`, :data:`_ACTIVE_TORQUE` of a bound counts as at it."""
        flat = u.ravel()
        inputs = np.sign(flat) * (np.abs(flat) >= self._input_bound(u) * (1 - _ACTIVE_INPUT))
        if self.limits.torque is None:
            return inputs
        tau = self.torques(u)[0].ravel()
        return np.concatenate([inputs, np.sign(tau) * (np.abs(tau) >= self._torque_bound(tau) * (1 - _ACTIVE_TORQUE))])

    def _input_bound(self, u: Array) -> Array:
        return np.tile(self.limits.bounds(u.shape[1])[1], len(u))

    def _torque_bound(self, tau: Array) -> Array:
        assert self.limits.torque is not None
        return np.tile(self.limits.torque, tau.size // self.limits.torque.size)

    def at_bounds(self, sides: Array, u: Array) -> _Iterate | None:
        """The terminal constraint and the bounds that ``sides`` (as :meth:`sides` gives them) marks, held as
        equalities ``s v - bound = 0``: their values and gradients at ``u``, the bounds' rows signed so that the
        KKT multiplier of a bound that pushes inward is positive; None where a rollout fails."""
        flat = u.ravel()
        on = np.flatnonzero(sides)
        try:
            it = self.terminal(u)
            value, bound, grad = flat, self._input_bound(u), np.eye(flat.size)
            if sides.size > flat.size:
                tau, dtau = self.torques(u)
                value, bound = np.concatenate([value, tau.ravel()]), np.concatenate([bound, self._torque_bound(tau)])
                grad = np.vstack([grad, dtau.reshape(-1, flat.size)])
        except RolloutError:
            return None
        return _Iterate(u, np.concatenate([it.e, sides[on] * value[on] - bound[on]]),
                        np.vstack([it.S, sides[on, None] * grad[on]]))

    def active_rows(self, u: Array) -> Array:
        """Gradients of the bounds that ``u`` is at: with ``S`` they span the active constraints' gradients."""
        it = self.at_bounds(self.sides(u), u)
        assert it is not None  # u is the end of a solve: its rollouts succeeded
        return it.S[self.goal.size:]

    def polish(self, it: _Iterate) -> _Iterate:
        """From SLSQP's end ``it``, the KKT point of the limited problem by Newton's method on its active set.

        The bounds the point is at (:meth:`sides`) are held as equalities, and :func:`_kkt_point` moves to the
        minimum-norm point of them and the terminal constraint, to the planner's stationarity tolerance. Where a
        bound's multiplier has the wrong sign (it pulls outward) the most negative one leaves the active set;
        where the point crosses another bound, that one joins it; then the iterations start again, at most
        :data:`_ACTIVE_SET_ROUNDS` times. ``it`` itself is kept where no polished point keeps the limits with
        multipliers of the right sign.
        """
        u = it.u
        released = np.zeros(self.sides(u).size, dtype=bool)  # bounds that left the active set
        for _ in range(_ACTIVE_SET_ROUNDS):
            sides = self.sides(u)
            sides[released] = 0.0
            evaluate = functools.partial(self.at_bounds, sides)
            start = evaluate(u)
            cur = None if start is None else _project(evaluate, start, self.settings.tolerance)
            if cur is None:
                break
            cur, _ = _kkt_point(evaluate, cur, self.settings)
            u = cur.u
            if not self.keeps(u):
                continue  # the bound it crossed is at the next round's active set
            lam = -np.linalg.lstsq(cur.S.T, u.ravel(), rcond=None)[0]
            pushes = lam[self.goal.size:]  # the bounds' multipliers
            if pushes.size == 0 or pushes.min() >= -_MULTIPLIER_SLACK * max(1.0, float(np.max(np.abs(lam)))):
                return self.terminal(u)
            released[np.flatnonzero(sides)[int(np.argmin(pushes))]] = True
        return it

    def solve(self, u0: Array) -> _Iterate | None:
        """SLSQP from ``u0`` clipped to the input bounds, then Newton's method on the active set where SLSQP
        ended (:meth:`polish`); None if a rollout fails."""
        from scipy.optimize import minimize

        shape = u0.shape
        lower, upper = (np.tile(b, shape[0]) for b in self.limits.bounds(shape[1]))
        constraints = [{"type": "eq", "fun": lambda v: self.terminal(v.reshape(shape)).e,
                        "jac": lambda v: self.terminal(v.reshape(shape)).S}]
        if self.limits.torque is not None:
            bound = self.limits.torque

            def slack(v: Array) -> Array:  # bound - |tau| >= 0, as two smooth sides
                tau = self.torques(v.reshape(shape))[0]
                return np.concatenate([(bound - tau).ravel(), (bound + tau).ravel()])

            def slack_jacobian(v: Array) -> Array:
                dtau = self.torques(v.reshape(shape))[1].reshape(-1, v.size)
                return np.vstack([-dtau, dtau])

            constraints.append({"type": "ineq", "fun": slack, "jac": slack_jacobian})
        try:
            result = minimize(lambda v: 0.5 * float(v @ v), np.clip(u0.ravel(), lower, upper), jac=lambda v: v,
                              method="SLSQP", bounds=list(zip(lower, upper)), constraints=constraints,
                              options={"ftol": _SLSQP_TOLERANCE, "maxiter": _SLSQP_ITERATIONS})
            end = self.terminal(np.clip(np.asarray(result.x), lower, upper).reshape(shape))
        except RolloutError:
            return None
        return self.polish(end)


#: Iterations of SLSQP on the limited problem, and its tolerance on the objective: it has to find the active
#: set; :meth:`LimitedProblem.polish` takes the point to the stationarity tolerance.
_SLSQP_ITERATIONS, _SLSQP_TOLERANCE = 300, 1e-10
#: Rounds of :meth:`LimitedProblem.polish`, each with one change of the active set.
_ACTIVE_SET_ROUNDS = 4
#: Most negative multiplier of an active bound, relative to the largest, that counts as zero.
_MULTIPLIER_SLACK = 1e-8
