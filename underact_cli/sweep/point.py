"""One point of a sweep: plan (or reuse) its motion, run its controllers, keep what the file stores.

Runs in worker processes: :class:`PointJob` is what every worker holds, and
the motion plans of one process are cached, so points of one motion share
them (a plan's trajectory and gains cost a third of a VI-B point).
"""

from __future__ import annotations

import json
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..analysis.scoring import succeeded
from ..config.controllers import CONTROLLERS
from ..config.experiment import ExperimentConfig
from ..core.motion_plan import MotionPlan
from ..core.planning import FeedforwardPlan
from ..core.simulation import solver_statistics
from ..errors import PlanningError, UnderactError
from ..runtime.experiment import motion_key, plan, run_experiment
from ..storage import SWEEP_SOLVER_STATISTICS, ControllerOutcome, PointRecord

#: The base motion's ``(motion key, feedforward)``, planned once per sweep and sent with every task.
BaseMotion = tuple[str, FeedforwardPlan]


@dataclass
class PointJob:
    """What a worker needs to run any point: picklable, sent to each worker once.

    Attributes
    ----------
    configs : list of ExperimentConfig
        Every point's config.
    success_bound : float
        Every |final error| below it is a success [deg; m for a cart].
    keep_signals : bool
        Keep every run's states and inputs.
    """

    configs: list[ExperimentConfig]
    success_bound: float
    keep_signals: bool


#: Per process: feedforwards by motion key, and completed motion plans by (motion key, EL settings).
_FEEDFORWARDS: dict[str, FeedforwardPlan] = {}
_MOTION_PLANS: dict[str, MotionPlan] = {}
MOTION_PLAN_CACHE_SIZE = 64


def _motion_plan(config: ExperimentConfig, base: BaseMotion | None) -> MotionPlan:
    """The point's plan: the base feedforward when its motion is the base's, else planned (once per
    process); both completed with the point's gains, cached in this process."""
    key = motion_key(config)
    el = config.controllers.el
    full_key = json.dumps([key, el.mu, el.G])
    if full_key in _MOTION_PLANS:
        return _MOTION_PLANS[full_key]
    feedforward = base[1] if base is not None and key == base[0] else _FEEDFORWARDS.get(key)
    motion_plan = plan(config, feedforward)
    _FEEDFORWARDS[key] = motion_plan.feedforward
    if len(_MOTION_PLANS) >= MOTION_PLAN_CACHE_SIZE:
        _MOTION_PLANS.pop(next(iter(_MOTION_PLANS)))
    _MOTION_PLANS[full_key] = motion_plan
    return motion_plan


def plan_base(base: ExperimentConfig, configs: list[ExperimentConfig], todo: list[int],
              parallel_map: Callable[..., Any]) -> BaseMotion | None:
    """The base motion's feedforward, its planning attempts spread over the workers.

    Parameters
    ----------
    base : ExperimentConfig
        The sweep's base config.
    configs : list of ExperimentConfig
        Every point's config.
    todo : list of int
        The points to run.
    parallel_map : callable
        ``map``-like, over the workers.

    Returns
    -------
    (str, FeedforwardPlan) or None
        None if no point to run has the base motion, or it cannot be planned
        (then every point that needs it fails with the planner's message).
    """
    key = motion_key(base)
    if not any(motion_key(configs[i]) == key for i in todo):
        return None
    try:
        return key, plan(base, parallel_map=parallel_map).feedforward
    except PlanningError:
        return None


def run_point(job: PointJob, index: int, base: BaseMotion | None = None) -> PointRecord:
    """Run one point; never raises: a failure is recorded with its message.

    Parameters
    ----------
    job : PointJob
        The sweep's points.
    index : int
        The point to run.
    base : (str, FeedforwardPlan), optional
        The base motion, from :func:`plan_base`.

    Returns
    -------
    PointRecord
        Its status (``ok`` or ``failed`` with the message) and each controller's outcome: final error
        [deg; m], divergence, success, an online controller's solver statistics and, with ``keep_signals``,
        the states and inputs.
    """
    t0 = time.perf_counter()
    record = PointRecord(index, "ok", "", os.getpid(), 0.0)
    try:
        config = job.configs[index]
        result = run_experiment(config, _motion_plan(config, base))
        for name, run in result.runs.items():
            errors = config.from_si(run.final_error)
            summary = (solver_statistics(run.statistics, config.build_timing().T_S) if CONTROLLERS[name].online
                       else None)
            record.controllers[name] = ControllerOutcome(
                errors, run.diverged, succeeded(config, run, job.success_bound),
                {} if summary is None else {k: getattr(summary, k) for k in SWEEP_SOLVER_STATISTICS},
                run.x if job.keep_signals else None, run.u if job.keep_signals else None)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 (a point that raises is recorded, the sweep goes on)
        record = PointRecord(index, "failed", _one_line(exc), record.pid, 0.0)
    record.wall_time = time.perf_counter() - t0
    return record


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, UnderactError):
        return str(exc)
    where = traceback.extract_tb(exc.__traceback__)[-1]
    return f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})"
