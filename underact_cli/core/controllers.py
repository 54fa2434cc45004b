"""The feedback controllers of the paper, behind one interface.

Every controller is called once per controller sample ``k`` with the
measurement ``y_k`` taken at ``t = k T_S`` and returns the input ``u_k`` held
over ``[k T_S, (k + 1) T_S)``:

``ff``          the feedforward ``u_hat``, open loop.
``el``          extended-linearisation tracking control (section IV-A): at the
                start of sub-interval j (``k = j m_S``) apply
                ``u_hat + R_j (y_k - x_hat_k)`` over its ``m_S`` samples.
``el_initial``  the one-shot initial-error controller (eq. 4-9): one
                measurement at ``t = 0``, ``u_hat + R (y_0 - x_hat_0)``.
``no``          nonlinear online optimisation on shrinking horizons (section V).

The EL controllers use ``y_k`` at once, as the paper's EL does. The NO
controller avoids the feedback delay of its iterations by the prediction of
section V-B: ``u_k`` is computed during the previous sample from
``x~_k = f(y_{k-1}, u_{k-1})``, so it never depends on ``y_k``.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .closed_loop import within
from .discretization import DiscreteModel
from .errors import ROLLOUT_FAILURE, RolloutError
from .models.scratch import jit
from .motion_plan import MotionPlan
from .shrinking_horizon import AFTER, BEFORE, PASSED, STEPS

Array = NDArray[np.float64]


def within_half_turn(e: Array, angles: Array) -> Array:
    """A state deviation with each angle's entry (indices ``angles``) taken within half a turn, whole turns aside
    (an arm a turn away from a goal that repeats every turn is at it).

    Parameters
    ----------
    e : ndarray, shape (2n,)
        The deviation [rad, rad/s; m, m/s for a cart].
    angles : ndarray of int
        The revolute joints' position entries.

    Returns
    -------
    ndarray, shape (2n,)
        A new array.
    """
    e = np.array(e, dtype=float)
    _wrap(e, np.asarray(angles, dtype=np.int64))
    return e


@jit
def _wrap(e: Array, angles: NDArray[np.int64]) -> None:  # pragma: no cover (compiled)
    """``e``'s entries ``angles`` within half a turn, in place (rounding half to even, as numpy)."""
    for i in angles:
        e[i] -= 2 * np.pi * np.rint(e[i] / (2 * np.pi))


class Controller(ABC):
    """One controller run over one motion.

    Parameters
    ----------
    plan : MotionPlan
        The motion it tracks (``u_hat``, ``x_hat``, the gains ``R_j``).
    """

    #: short name used in configs, files and tables
    name: str = ""

    def __init__(self, plan: MotionPlan) -> None:
        self.plan = plan
        #: samples whose input the controller clipped to the plan's actuator limits
        self.clipped = 0
        self._bounds = plan.limits.bounds(plan.u_samples.shape[1])

    def _within_limits(self, u: Array) -> Array:
        """``u`` saturated at the plan's actuator limits, counted in :attr:`clipped` where that changes it (a
        NaN counts)."""
        limited = np.array(u, dtype=np.float64)
        if within(limited, *self._bounds):
            self.clipped += 1
        return limited

    @abstractmethod
    def step(self, k: int, y: Array) -> Array:
        """The input of sample k.

        Parameters
        ----------
        k : int
            Controller sample, ``0 <= k < a m m_S``.
        y : ndarray, shape (2n,)
            The measurement ``y_k``.

        Returns
        -------
        ndarray, shape (n_u,)
            ``u_k``, held over ``[k T_S, (k + 1) T_S)``.
        """

    def warm_up(self) -> None:  # noqa: B027 (a hook: most controllers have nothing to load)
        """Load what the controller's samples call before the motion starts, so that no sample's time pays for
        it (nothing by default)."""

    def statistics(self) -> dict[str, Array]:
        """Per-sample statistics of the run (empty for controllers without online work).

        Returns
        -------
        dict of str to ndarray, shape (a m m_S,)
        """
        return {}


class Feedforward(Controller):
    """Open loop: ``u_k = u_hat`` held at the controller samples.

    Parameters
    ----------
    plan : MotionPlan
        The motion.
    """

    name = "ff"

    def step(self, k: int, y: Array) -> Array:
        return self.plan.u_samples[k]


class ExtendedLinearization(Controller):
    """Tracking controller of section IV-A, one gain ``R_j`` per sub-interval; its input saturates at
    the plan's actuator limits.

    Parameters
    ----------
    plan : MotionPlan
        The motion with its gains ``R_j``.
    """

    name = "el"

    def __init__(self, plan: MotionPlan) -> None:
        super().__init__(plan)
        self._correction = np.zeros_like(plan.u_samples[: plan.timing.m_S])

    def step(self, k: int, y: Array) -> Array:
        m_S = self.plan.timing.m_S
        j, i = divmod(k, m_S)
        if i == 0:  # eq. (5): r(x_k) = u_hat_k + R_j (x_k - x_hat_k)
            delta = self.plan.gains[j].correction(y, self.plan.x_hat[k])
            self._correction = delta.reshape(m_S, -1)
        return self._within_limits(self.plan.u_samples[k] + self._correction[i])


class InitialErrorEL(Controller):
    """One-shot controller of eq. (4)-(9): corrects ``u_hat`` once, from ``y_0``; its input saturates at
    the plan's actuator limits.

    Parameters
    ----------
    plan : MotionPlan
        The motion with its one-shot gain.
    """

    name = "el_initial"

    def __init__(self, plan: MotionPlan) -> None:
        super().__init__(plan)
        self._u = plan.u_samples

    def step(self, k: int, y: Array) -> Array:
        if k == 0:  # the correction spans the motion's m values; a hold after it keeps u_hat
            plan = self.plan
            delta = plan.initial_gain.correction(y, plan.x_hat[0]).reshape(plan.u_hat.shape)
            self._u = plan.u_samples.copy()
            self._u[:plan.motion_samples] += plan.motion_timing.hold(delta, np.zeros(delta.shape[1]))
        return self._within_limits(self._u[k])


class Wrapped(Controller):
    """A controller around another (``inner``) that changes what it sees: it keeps the inner one's name, and its
    clipped samples, warm-up and statistics are the inner one's.

    Parameters
    ----------
    inner : Controller
        The controller wrapped.
    """

    def __init__(self, inner: Controller) -> None:
        super().__init__(inner.plan)
        self.inner, self.name = inner, inner.name

    @property
    def clipped(self) -> int:  # type: ignore[override]
        return self.inner.clipped

    @clipped.setter
    def clipped(self, value: int) -> None:
        pass  # the inner controller counts its own

    def warm_up(self) -> None:
        self.inner.warm_up()

    def statistics(self) -> dict[str, Array]:
        return self.inner.statistics()


@dataclass(frozen=True)
class Catch:
    """Where the holder of :class:`Sequenced` takes over before the motion's end: at the first sample from
    ``earliest`` on whose measured state lies within ``box`` of the goal (each revolute joint's angle within half
    a turn, whole turns aside), as a trajectory tracker hands over to a regulator once in its region.

    Attributes
    ----------
    earliest : int
        The first sample it may take over at.
    box : ndarray, shape (2n,)
        The largest deviation from the goal per coordinate [rad, rad/s; m, m/s].
    goal : ndarray, shape (2n,)
        The goal state.
    angles : ndarray of int
        The revolute joints' position entries.
    """

    earliest: int
    box: Array
    goal: Array
    angles: Array

    def within(self, k: int, y: Array) -> bool:
        """Whether the holder takes over at sample ``k`` with measurement ``y``."""
        return k >= self.earliest and bool(np.all(np.abs(within_half_turn(y - self.goal, self.angles)) <= self.box))


class Sequenced(Controller):
    """One controller tracks the motion, another holds the goal after it (``no+lqr``): ``first`` gives the
    inputs of the samples before ``switch`` (the motion's, :attr:`MotionPlan.motion_samples`), ``holder`` those
    from it on, from its measurement alone; with ``catch``, from the sample before it where the state is
    already within the holder's reach (:class:`Catch`) on.

    Parameters
    ----------
    first, holder : Controller
        Fresh controllers of the same plan.
    switch : int
        The first sample the holder gives (at the latest).
    name : str
        The run's name, ``FIRST+HOLDER``.
    catch : Catch, optional
        Where the holder takes over earlier.
    """

    def __init__(self, first: Controller, holder: Controller, switch: int, name: str,
                 catch: Catch | None = None) -> None:
        super().__init__(first.plan)
        self.first, self.holder, self.switch, self.name, self.catch = first, holder, switch, name, catch
        self.handover = switch  #: the first sample the holder gave

    def warm_up(self) -> None:
        self.first.warm_up()
        self.holder.warm_up()

    def step(self, k: int, y: Array) -> Array:
        if k < self.handover and self.catch is not None and self.catch.within(k, y):
            self.handover = k
        u = (self.first if k < self.handover else self.holder).step(k, y)
        self.clipped = self.first.clipped + self.holder.clipped
        return u

    def statistics(self) -> dict[str, Array]:
        """The first's statistics over its samples (after them none: NaN, 0 for counts; NO prepares one sample
        ahead, which the holder's input replaces), and with a catch where the holder gave the input (``holding``,
        1 from the handover on)."""
        out = {}
        for key, values in self.first.statistics().items():
            values = values.copy()
            values[self.handover:] = np.nan if values.dtype.kind == "f" else 0
            out[key] = values
        if self.catch is not None:
            out["holding"] = (np.arange(len(self.plan.u_samples)) >= self.handover).astype(float)
        return out


#: Residual ``||e||`` at which NO's iterations of a sample stop early.
NO_TOLERANCE = 1e-10


class ShrinkingHorizonNO(Controller):
    """Nonlinear online optimisation on shrinking horizons (section V).

    For sample ``k = s + j`` of the sub-interval starting at ``s``, minimise
    ``|| f^[m_S - j](x~_k, r) - x_hat_{s + m_S} ||^2`` (eq. 20) over the
    remaining ``m_S - j`` inputs by Levenberg-Marquardt steps (eq. 15) with
    parameter ``mu_NO``, from

    - ``j = 0``: the EL sequence ``u_hat + R_j (x~_k - x_hat_k)`` (eq. 19), or
      with ``guarded_start`` ``u_hat`` itself when its predicted residual is
      smaller (for large errors the linearised correction can be far worse
      than none),
    - ``j > 0``: the previous solution without its first element,

    at most ``iterations`` steps (and ``time_budget`` seconds) per sample,
    within the plan's actuator limits (the start is clipped to them and every
    step projected onto them). A step that does not lower the residual is not taken. With fixed damping
    (the paper's LM, ``mu = mu_NO`` throughout) it ends the sample's
    iterations; with adaptive damping (Marquardt) ``mu`` starts at ``mu_NO``
    each sample, falls by :data:`DAMPING_FACTOR` after every successful step
    and rises by it after a failed one, which is then retried. Adaptive
    damping matters because the passive directions of ``S`` have singular
    values far below any fixed ``mu`` that keeps the first steps stable.
    Only the first element is applied. ``x~_k = f(y_{k-1}, u_{k-1})``
    is the model's prediction (section V-B); at ``k = 0`` the robot is at rest
    before the start, so the prediction is ``y_0`` itself.

    A start whose rollout from the prediction fails (the model leaves its
    domain: a non-finite state) cannot be iterated from; the next one is taken,
    in the order of :meth:`starts` (the regular start, then ``u_hat``, then
    the last input held), and the statistic ``fallbacks`` counts the starts
    passed over. Where none has a rollout (all three passed over) the last
    input is held without iterations and its residuals are infinite: the
    controller always has an input, and a plant that runs away ends the run
    as a divergence.

    Parameters
    ----------
    plan : MotionPlan
        The motion with its gains (for eq. 19).
    model : DiscreteModel
        The controller's model at ``T_S``.
    mu : float
        ``mu_NO``.
    iterations : int
        Iteration budget ``p`` per sample.
    time_budget : float or None
        Wall-time budget per sample [s].
    tolerance : float
        Residual at which the iterations stop early.
    adaptive : bool
        Marquardt's adaptive damping (True) or the fixed ``mu_NO`` (False).
    guarded_start : bool
        Start a sub-interval from eq. (19) or ``u_hat``, whichever is closer
        (True), or from eq. (19) always (False, the paper).
    """

    name = "no"

    def __init__(self, plan: MotionPlan, model: DiscreteModel, mu: float, iterations: int,
                 time_budget: float | None = None, tolerance: float = NO_TOLERANCE, adaptive: bool = True,
                 guarded_start: bool = True) -> None:
        super().__init__(plan)
        self.model, self.mu, self.iterations = model, mu, iterations
        self.adaptive, self.guarded_start = adaptive, guarded_start
        self.time_budget, self.tolerance = time_budget, tolerance
        N = plan.timing.n_samples
        self._stats = {"iterations": np.zeros(N, dtype=np.int64), "residual_before": np.full(N, np.nan),
                       "residual_after": np.full(N, np.nan), "compute_time": np.full(N, np.nan),
                       "horizon": np.zeros(N, dtype=np.int64), "fallbacks": np.zeros(N, dtype=np.int64)}
        self._r = np.zeros((0, model.n_u))
        # the compiled sample's fixed arguments: contiguous plan and gains, "no gain" after a sub-interval's
        # start, the input bounds
        self._u_samples, self._x_hat = np.ascontiguousarray(plan.u_samples), np.ascontiguousarray(plan.x_hat)
        self._gains = [np.ascontiguousarray(g.R) for g in plan.gains]
        self._no_gain = np.zeros((0, model.nx))
        self._bounds = plan.limits.bounds(model.n_u)
        self._pending: Array | None = None

    def warm_up(self) -> None:
        m_S, x0 = self.plan.timing.m_S, self.plan.x_hat[0]
        self.model.step(x0, self.plan.u_samples[0])
        if self.time_budget is None:
            self._compiled_sample(0, x0, self.plan.u_samples[0], True)
        else:
            self.model.lm_solve(x0, self.plan.u_samples[:m_S], self.plan.x_hat[m_S], self.mu, 1)

    def step(self, k: int, y: Array) -> Array:
        if k == 0:
            self._pending = self._next(0, y, self.plan.u_samples[0], predict=False)
        assert self._pending is not None
        u = self._pending
        if k + 1 < self.plan.timing.n_samples:
            # computed during [k T_S, (k+1) T_S), ready at k + 1 (section V-B)
            self._pending = self._next(k + 1, y, u, predict=True)
        return u

    def _next(self, k: int, y: Array, u_last: Array, predict: bool) -> Array:
        """The input of sample ``k`` from ``x~_k`` (``f(y, u_last)`` with ``predict``, else ``y``): without a
        time budget in one compiled call (:func:`~.shrinking_horizon.no_sample`), with one by the iterations
        in chunks between readings of the clock."""
        if self.time_budget is None:
            return self._solve_compiled(k, y, u_last, predict)
        return self._solve(k, self.model.step(y, u_last) if predict else y, u_last)

    def statistics(self) -> dict[str, Array]:
        return self._stats

    def starts(self, k: int, x_pred: Array, target: Array, u_last: Array) -> list[Array]:
        """The sequences the iterations of sample ``k`` may start from, in the order they are tried.

        First the regular start: at a sub-interval's start eq. (19) (with ``guarded_start`` eq. (19) and
        ``u_hat``, the one of smaller predicted residual first), after it the previous solution without its
        first element; then ``u_hat`` over the remaining horizon and ``u_last`` held over it.

        Parameters
        ----------
        k : int
            Controller sample.
        x_pred : ndarray, shape (2n,)
            The prediction ``x~_k``.
        target : ndarray, shape (2n,)
            ``x_hat`` at the sub-interval's end.
        u_last : ndarray, shape (n_u,)
            The input applied over the sample before ``k``.

        Returns
        -------
        list of ndarray, each shape (m_S - j, n_u)
        """
        m_S = self.plan.timing.m_S
        j, i = divmod(k, m_S)
        u_hat = self.plan.u_samples[k:(j + 1) * m_S]
        if i > 0:
            tried = [self._r[1:], u_hat]
        else:
            r_el = u_hat + self.plan.gains[j].correction(x_pred, self.plan.x_hat[k]).reshape(m_S, -1)  # eq. (19)
            tried = [r_el, u_hat]
            if self.guarded_start and self._residual(x_pred, u_hat, target) < self._residual(x_pred, r_el, target):
                tried.reverse()
        return [*tried, np.tile(u_last, (len(u_hat), 1))]

    def _residual(self, x: Array, r: Array, target: Array) -> float:
        try:
            return self.model.distance(self.model.rollout(x, r, jacobians=False)[0], target)
        except RolloutError:
            return np.inf

    def _solve(self, k: int, x_pred: Array, u_last: Array) -> Array:
        t0 = time.perf_counter()
        m_S = self.plan.timing.m_S
        target = self.plan.x_hat[(k // m_S + 1) * m_S]
        for passed, start in enumerate(self.starts(k, x_pred, target, u_last)):  # noqa: B007 (read after it)
            try:
                r, res_before, res_after, tried = self._iterate(x_pred, start, target, t0)
                break
            except RolloutError:
                continue  # no rollout from this start: the next one
        else:  # no start has a rollout: the last input held, without iterations
            r, res_before, res_after, tried, passed = np.tile(u_last, (len(start), 1)), np.inf, np.inf, 0, passed + 1
        return self._solved(k, r, tried, res_before, res_after, passed, t0)

    def _solve_compiled(self, k: int, y: Array, u_last: Array, predict: bool) -> Array:
        t0 = time.perf_counter()
        r, stats = self._compiled_sample(k, y, u_last, predict)
        return self._solved(k, r, stats[STEPS], stats[BEFORE], stats[AFTER], stats[PASSED], t0)

    def _solved(self, k: int, r: Array, tried: float, before: float, after: float, passed: float,
                t0: float) -> Array:
        """Keeps sample ``k``'s solution ``r`` (for the next sample's start) and statistics; its first input."""
        self._r = r
        s = self._stats
        s["iterations"][k], s["residual_before"][k], s["residual_after"][k] = tried, before, after
        s["horizon"][k], s["fallbacks"][k] = len(r), passed
        s["compute_time"][k] = time.perf_counter() - t0
        return r[0]

    def _compiled_sample(self, k: int, y: Array, u_last: Array, predict: bool) -> tuple[Array, Array]:
        """:func:`~.shrinking_horizon.no_sample` for sample ``k``: the solution over the remaining horizon and
        the sample's statistics (``STEPS, BEFORE, AFTER, PASSED``)."""
        m_S = self.plan.timing.m_S
        j, i = divmod(k, m_S)
        u_hat, x_hat = self._u_samples[k:(j + 1) * m_S], self._x_hat
        r, stats = np.empty_like(u_hat), np.empty(4)
        model = self.model
        if not model.kernels.no_sample(*model.model_arguments, model.substeps, model.h,
                                       np.ascontiguousarray(y, dtype=np.float64),
                                       np.ascontiguousarray(u_last, dtype=np.float64), predict, u_hat,
                                       self._gains[j] if i == 0 else self._no_gain, x_hat[k], self._r,
                                       x_hat[(j + 1) * m_S], self.guarded_start, self.mu, self.adaptive,
                                       DAMPING_FACTOR, self.iterations, self.tolerance, *self._bounds, r, stats):
            raise RolloutError(ROLLOUT_FAILURE)
        return r, stats

    def _iterate(self, x: Array, r: Array, target: Array, t0: float) -> tuple[Array, float, float, int]:
        """LM steps (eq. 15) from ``r`` within the budgets, in compiled code.

        Returns the best ``r``, the residual norms before and after, and the
        number of LM steps tried (see :meth:`DiscreteModel.lm_solve`). With a
        time budget the steps run in chunks of :data:`TIME_CHECK_STEPS`, the
        clock read between them.
        """
        chunk = self.iterations if self.time_budget is None else TIME_CHECK_STEPS
        mu, tried, before = self.mu, 0, np.nan
        while True:
            todo = min(chunk, self.iterations - tried)
            result = self.model.lm_solve(x, r, target, mu, todo, self.tolerance, self.adaptive, DAMPING_FACTOR,
                                         self.plan.limits)
            r, mu = result.r, result.mu
            before = result.residual_before if tried == 0 else before
            tried += result.steps
            if (result.steps < todo or tried >= self.iterations
                    or (self.time_budget is not None and time.perf_counter() - t0 > self.time_budget)):
                return r, before, result.residual_after, tried


#: Marquardt's factor by which adaptive damping lowers mu after a successful
#: step and raises it after a failed one.
DAMPING_FACTOR = 10.0

#: LM steps between two readings of the clock when NO has a time budget.
TIME_CHECK_STEPS = 4
