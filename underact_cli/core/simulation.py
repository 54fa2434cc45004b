"""Closed-loop simulation of a controller on the plant (paper section VI)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from . import closed_loop
from .controllers import (
    DAMPING_FACTOR,
    Controller,
    ExtendedLinearization,
    Feedforward,
    InitialErrorEL,
    ShrinkingHorizonNO,
)
from .errors import ROLLOUT_FAILURE, RolloutError
from .lab import PlantRun, grid_cells, low_pass_factor, motor_lag
from .motion_plan import MotionPlan
from .plant import Plant
from .sized_kernels import pushed_closed_loop

Array = NDArray[np.float64]


@dataclass
class RunResult:
    """One closed-loop run of ``N = a m m_S`` samples.

    Attributes
    ----------
    controller : str
        The controller's name.
    t : ndarray, shape (N + 1,)
        Sample times [s].
    x : ndarray, shape (N + 1, 2n)
        Plant states; NaN after a divergence.
    y : ndarray, shape (N + 1, 2n)
        Measured states.
    u : ndarray, shape (N, n_u)
        Inputs applied (after saturation); NaN after a divergence.
    final_error : ndarray, shape (n,)
        ``q(m T) - q_hat(m T)`` [rad, m]; NaN if diverged.
    diverged : bool
        Whether the run diverged.
    diverged_at : int
        First sample at which the run diverged, -1 if it did not.
    reason : str
        Why it diverged ("" otherwise).
    statistics : dict of str to ndarray, shape (N,)
        Per-sample statistics of the controller (NO: iterations, residuals,
        compute time, horizon), see :func:`solver_statistics`.
    wall_time : float
        Wall time of the whole run [s].
    clipped : int
        Samples whose input the controller clipped to the plan's actuator limits.
    """

    controller: str
    t: Array
    x: Array
    y: Array
    u: Array
    final_error: Array
    diverged: bool
    diverged_at: int
    reason: str
    statistics: dict[str, Array] = field(default_factory=dict)
    wall_time: float = 0.0
    clipped: int = 0


def _beyond_bound(err: float, is_angle: bool) -> str:
    """The divergence message of a position error ``err`` [rad; m] beyond its bound, in deg (m)."""
    return (f"position error {np.degrees(err):.1f} deg beyond the bound" if is_angle else
            f"position error {err:.3g} m beyond the bound")


def simulate(plan: MotionPlan, controller: Controller, plant: Plant, x0: Array,
             divergence_bound: float | Array = np.pi, compiled: bool = True) -> RunResult:
    """Run ``controller`` on ``plant`` from the plant state ``x0`` over the whole motion.

    Where the controller and the plant have a compiled form (:mod:`.closed_loop`: FF, EL and NO without a time
    budget, on a model with kernels of its own) the run is one compiled call, else a
    Python loop over the samples; the two give the same numbers to the last bit.

    Parameters
    ----------
    plan : MotionPlan
        The motion the controller tracks.
    controller : Controller
        A fresh controller for this run.
    plant : Plant
        The simulated real system.
    x0 : ndarray, shape (2n,)
        Initial plant state (the ideal start plus the initial error).
    divergence_bound : float or ndarray, shape (n,)
        A run whose position error leaves ``|q_i - q_hat_i| <= bound_i`` [rad;
        m for a cart], one bound for every joint or one per joint, or whose
        state becomes non-finite, stops and is reported as diverged.
    compiled : bool
        Use the compiled closed loop where it serves (False: the Python loop always).

    Returns
    -------
    RunResult
    """
    t_start = time.perf_counter()
    N, nx = plan.timing.n_samples, len(x0)
    n = nx // 2
    bound = np.broadcast_to(np.asarray(divergence_bound, dtype=float), (n,))
    settings = _compiled_controller(controller, plant) if compiled else None
    if settings is not None:
        return _compiled_run(plan, controller, plant, x0, bound, settings, t_start)
    is_angle = plant.model.robot.coordinate_is_angle
    X = np.full((N + 1, nx), np.nan)
    Y = np.full((N + 1, nx), np.nan)
    U = np.full((N, plan.u_samples.shape[1]), np.nan)
    X[0] = x0
    run = PlantRun(plant, x0, N)
    controller.warm_up()
    diverged_at, reason = -1, ""
    info, err = np.zeros(4, dtype=np.int64), np.zeros(1)  # the compiled loop's divergence check's
    for k in range(N):
        Y[k] = run.measure(k)
        try:
            U[k] = plant.saturate(np.asarray(controller.step(k, Y[k]), dtype=float))
            X[k + 1] = run.advance(k, U[k])
        except RolloutError as exc:
            reason = str(exc)
        if not reason and closed_loop.diverged(X[k + 1], plan.x_hat[k + 1], bound, info, err):
            reason = _reason(int(info[closed_loop.REASON]), int(info[closed_loop.WORST]), float(err[0]), is_angle)
        if reason:
            diverged_at = k + 1
            X[k + 1] = np.nan
            break
    else:
        Y[N] = run.measure(N)
    diverged = diverged_at >= 0
    final = np.full(n, np.nan) if diverged else X[N, :n] - plan.x_hat[N, :n]
    return RunResult(controller.name, plan.t, X, Y, U, final, diverged, diverged_at, reason,
                     controller.statistics(), time.perf_counter() - t_start, controller.clipped)


#: NO's statistics in the order of the columns of the compiled loop's ``no_stats``, integer ones marked.
_NO_STATISTICS = (("iterations", True), ("residual_before", False), ("residual_after", False),
                  ("compute_time", False), ("horizon", True), ("fallbacks", True))


def _compiled_controller(controller: Controller, plant: Plant) -> tuple[int, tuple] | None:
    """The controller's code in :mod:`.closed_loop` and NO's settings, or None where the run needs the Python
    loop: another controller (NMPC, a delay-compensated one), NO with a time budget or with a model of
    another structure than the plant's, a model on the general kernels, a plant MuJoCo integrates."""
    if plant.model.kernels.closed_loop is None or plant.engine != "internal":
        return None
    no = (True, 1.0, True, DAMPING_FACTOR, 1, 0.0)  # unused but for NO
    if type(controller) is Feedforward:
        return closed_loop.FF, no
    if type(controller) is ExtendedLinearization:
        return closed_loop.EL, no
    if type(controller) is InitialErrorEL:
        return closed_loop.EL_INITIAL, no
    if type(controller) is ShrinkingHorizonNO and controller.time_budget is None:
        if controller.model.kernels != plant.model.kernels:  # kernels of another structure than the plant's
            return None
        return closed_loop.NO, (controller.guarded_start, float(controller.mu), controller.adaptive, DAMPING_FACTOR,
                                int(controller.iterations), float(controller.tolerance))
    return None


def _compiled_run(plan: MotionPlan, controller: Controller, plant: Plant, x0: Array, bound: Array,
                  settings: tuple[int, tuple], t_start: float) -> RunResult:
    """:func:`simulate` in one call of :func:`.closed_loop.closed_loop`."""
    code, no = settings
    model = plant.model
    ours = controller.model if code == closed_loop.NO else model  # the controller's model (NO) or the plant's
    args = ours.model_arguments
    timing, N, nx, n_u = plan.timing, plan.timing.n_samples, model.nx, model.n_u
    s, a = plant.sensing, plant.actuation
    cells = model.substeps
    measurement_cells, input_cells = grid_cells(s.delay, model.h), grid_cells(a.delay, model.h)
    lag_ends, lag_means = motor_lag(a.time_constant, model.h, cells)
    velocity = {"exact": closed_loop.EXACT, "difference": closed_loop.DIFFERENCE,
                "filtered": closed_loop.FILTERED}[s.velocity]
    initial = plan.initial_gain.R if code == closed_loop.EL_INITIAL else np.zeros((0, nx))
    X, Y, U = np.full((N + 1, nx), np.nan), np.full((N + 1, nx), np.nan), np.full((N, n_u), np.nan)
    stats = np.full((N, len(_NO_STATISTICS)), np.nan)
    stats[:, [i for i, (_, whole) in enumerate(_NO_STATISTICS) if whole]] = 0.0
    info, err = np.zeros(4, dtype=np.int64), np.zeros(1)
    c = np.ascontiguousarray
    run = ours.kernels.closed_loop if a.pushes is None else pushed_closed_loop(ours.kernels)
    robot = model.robot
    passive = np.setdiff1d(np.arange(nx // 2), robot.active).astype(np.int64)
    structure = ours.kernels.structure
    assert structure is not None  # a model with a closed loop has kernels of its own
    plant_inp = np.array(structure.inp if a.pushes is None else structure.pushed_inp, dtype=np.int64)
    run(
        *args, ours.substeps, ours.h, model.model_arguments.params, model.substeps, model.h,
        code, c(plan.u_samples), c(plan.x_hat), c(np.stack([g.R for g in plan.gains])), timing.m_S, c(initial),
        timing.samples_per_T, *plan.limits.bounds(n_u), *no, c(x0, dtype=np.float64), c(plant.noise),
        *plant.limits.bounds(n_u), np.zeros(0) if s.position_step is None else c(s.position_step, dtype=np.float64),
        velocity, low_pass_factor(s.cutoff, model.dt), model.dt, measurement_cells, input_cells,
        a.ideal and measurement_cells == 0, float(a.gain), float(a.responsiveness), a.time_constant > 0.0,
        lag_means, lag_ends,
        np.zeros((0, n_u)) if a.noise is None else c(a.noise), plant_inp,
        np.zeros((0, nx // 2)) if a.pushes is None else c(a.pushes, dtype=np.float64),
        c(robot.active, dtype=np.int64), passive, np.array(bound, dtype=np.float64), X, Y, U, stats, info, err)
    diverged_at = int(info[closed_loop.DIVERGED_AT])
    reason = _reason(int(info[closed_loop.REASON]), int(info[closed_loop.WORST]), float(err[0]),
                     model.robot.coordinate_is_angle)
    final = np.full(nx // 2, np.nan) if diverged_at >= 0 else X[N, :nx // 2] - plan.x_hat[N, :nx // 2]
    statistics = {} if code != closed_loop.NO else {
        name: stats[:, i].astype(np.int64) if whole else stats[:, i].copy()
        for i, (name, whole) in enumerate(_NO_STATISTICS)}
    return RunResult(controller.name, plan.t, X, Y, U, final, diverged_at >= 0, diverged_at, reason, statistics,
                     time.perf_counter() - t_start, int(info[closed_loop.CLIPPED]))


def _reason(code: int, worst: int, err: float, is_angle: NDArray[np.bool_]) -> str:
    """Why a run diverged, from the reason code of :func:`.closed_loop.diverged` and the worst coordinate's error:
    a non-finite value, the rollout's failure, or the position error of the coordinate furthest beyond its
    bound (rad; m for a cart), given in deg (m)."""
    if code == closed_loop.NONE:
        return ""
    if code == closed_loop.NON_FINITE:
        return "non-finite state"
    if code == closed_loop.ROLLOUT_FAILED:
        return ROLLOUT_FAILURE
    return _beyond_bound(err, bool(is_angle[worst]))


def reached(final_error: Array, bound: float) -> bool:
    """Whether a run ended within ``bound`` on every coordinate, ``|e_i| < bound`` (False without a final error:
    a diverged run's is NaN).

    Parameters
    ----------
    final_error : ndarray, shape (n,)
        The final errors, in the unit of ``bound``.
    bound : float
        The success bound.

    Returns
    -------
    bool
    """
    return bool(np.all(np.abs(final_error) < bound))


@dataclass(frozen=True)
class SolverSummary:
    """An online controller's per-sample statistics summarised over the samples it ran (medians, maxima and
    margin NaN where no sample ran).

    Attributes
    ----------
    iterations_median : float
    iterations_max : int
        Iterations per sample.
    compute_median_ms, compute_max_ms : float
        Computation time per sample [ms].
    T_S_ms : float
        The controller sample time [ms].
    real_time_margin : float
        ``T_S`` over the longest sample.
    deadline_misses : int
        Samples whose computation took longer than ``T_S``.
    residual_after_median : float
        Median terminal residual after a sample's iterations.
    fallbacks : int
        Samples whose iterations started from a fallback because the regular start's rollout failed
        (0 for a controller that does not record ``fallbacks``).
    """

    iterations_median: float
    iterations_max: int
    compute_median_ms: float
    compute_max_ms: float
    T_S_ms: float
    real_time_margin: float
    deadline_misses: int
    residual_after_median: float
    fallbacks: int


def solver_statistics(statistics: dict[str, Array], T_S: float) -> SolverSummary:
    """Summary of an online controller's per-sample statistics over the samples it ran.

    Parameters
    ----------
    statistics : dict of str to ndarray, shape (N,)
        :attr:`RunResult.statistics` of a controller that records
        ``compute_time`` [s], ``iterations`` and ``residual_after``.
    T_S : float
        Controller sample time [s].

    Returns
    -------
    SolverSummary
    """
    done = np.isfinite(statistics["compute_time"])
    ct, it = statistics["compute_time"][done], statistics["iterations"][done]
    fallbacks = int(np.sum(statistics["fallbacks"][done] > 0)) if "fallbacks" in statistics else 0
    if not np.any(done):  # the run diverged before its first sample
        return SolverSummary(np.nan, 0, np.nan, np.nan, T_S * 1e3, np.nan, 0, np.nan, fallbacks)
    return SolverSummary(float(np.median(it)), int(np.max(it)), float(np.median(ct) * 1e3), float(np.max(ct) * 1e3),
                         T_S * 1e3, float(T_S / np.max(ct)), int(np.sum(ct > T_S)),
                         float(np.median(statistics["residual_after"][done])), fallbacks)
