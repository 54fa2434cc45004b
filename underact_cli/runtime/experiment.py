"""From a validated config to a plan and closed-loop runs: the config level of the API (no I/O).

:func:`plan` and :func:`run_experiment` are what ``underact plan`` and
``underact simulate`` compute; :func:`build_plant`, :func:`initial_state` and
:func:`make_controller` build the objects of one experiment from its config.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config.controllers import CONTROLLERS, parts
from ..config.experiment import ExperimentConfig
from ..core.controllers import Catch, Controller, Sequenced
from ..core.discretization import DiscreteModel
from ..core.estimation import Estimated
from ..core.lab import DelayCompensated, Pulse, pulse_forces, random_pulses
from ..core.limits import InputLimits
from ..core.motion_plan import MotionPlan
from ..core.mujoco_plant import FileModel
from ..core.planning import (
    WEIGHT_SETTINGS,
    FeedforwardPlan,
    PlanningProgress,
    plan_feedforward,
    search_plan,
    search_timing,
    smoothing_problem,
    weighted_plan,
)
from ..core.plant import Actuation, Plant, Sensing, make_noise, perturbed_robot
from ..core.recovery import Recovering
from ..core.simulation import RunResult, simulate
from ..errors import ConfigError, PlanningError, UnderactError
from .plan_cache import cached_feedforward

Array = NDArray[np.float64]

#: Config sections that a feedforward depends on: two configs that agree on them have the same
#: feedforward (the gains are recomputed from ``controllers``).
PLAN_SECTIONS = ("robot", "motion", "timing", "planning")


def plan(config: ExperimentConfig, feedforward: FeedforwardPlan | None = None,
         parallel_map: Callable[..., Any] = map,
         progress: Callable[[PlanningProgress], None] | None = None) -> MotionPlan:
    """Plan the experiment's motion: feedforward, ideal trajectory and EL gains.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment.
    feedforward : FeedforwardPlan, optional
        A feedforward planned before for this motion (see :func:`check_same_motion`);
        planned here when not given (or taken from the plan cache, :mod:`.plan_cache`, where one is set).
    parallel_map : callable
        ``map``-like; runs the independent planning attempts (e.g. a process pool's ``map``).
    progress : callable, optional
        Called with the planner's :class:`PlanningProgress` as it goes.

    Returns
    -------
    MotionPlan

    Raises
    ------
    PlanningError
        When the goal is not reached, naming the config keys that decide whether it can be.
    """
    timing = config.build_timing()
    robot = config.build_robot()
    if feedforward is None:
        planner = _planner(config)  # before any work, the cache's too: a missing extra is an error either way
        try:
            feedforward = cached_feedforward(motion_key(config), lambda: _feedforward(config, planner, parallel_map,
                                                                                      progress))
        except PlanningError as exc:
            raise PlanningError(f"motion.goal {config.motion.goal} not reached in m T = {timing.duration:g} s "
                                f"({exc}){_advice(config, exc)}", exc.unreachable, exc.limited) from None
        except ArithmeticError as exc:  # an overflow in the planner's scales: numbers beyond floating point
            raise PlanningError(f"planning overflowed ({exc.__class__.__name__}: {exc}) for timing.T = "
                                f"{timing.T:g} s and m T = {timing.duration:g} s: timing.T or the robot's "
                                f"parameters are beyond the numbers the planner can scale") from None
    el = config.controllers.el
    try:
        return MotionPlan.from_feedforward(robot, timing, feedforward, el.mu, el.G, config.hold_periods)
    except ValueError as exc:  # a hold at a goal that is no equilibrium
        raise ConfigError(f"motion.hold: {exc}") from None


def _feedforward(config: ExperimentConfig, planner: Callable[..., FeedforwardPlan], parallel_map: Callable[..., Any],
                 progress: Callable[[PlanningProgress], None] | None) -> FeedforwardPlan:
    """The config's feedforward: the search's plan, and where the config asks for a first-order hold or weights,
    the weighted plan from it (:func:`~underact_cli.core.planning.smoothing_problem`); the search's plan is cached
    by its own key (the config without the hold and the weights), so that configs differing in them share it."""
    timing, robot, settings, limits = config.build_timing(), config.build_robot(), config.planning.settings(), \
        config.build_limits()
    weighted = smoothing_problem(robot, timing, config.q_start, config.q_goal, settings, limits)
    if weighted is None:
        return planner(robot, timing, config.q_start, config.q_goal, settings, parallel_map, limits, progress)
    grid = search_timing(timing, settings)
    search = config.model_dump(mode="json")
    search["timing"].update(T=grid.T, m=grid.m, a=grid.a, m_S=grid.m_S, input_hold="zero")
    search["planning"].update({name: None for name in (*WEIGHT_SETTINGS, "search_values")})
    searched = cached_feedforward(motion_key(search), lambda: search_plan(
        robot, grid, config.q_start, config.q_goal, settings, parallel_map, limits, progress))
    return weighted_plan(weighted, searched, settings, grid)


def _planner(config: ExperimentConfig) -> Callable[..., FeedforwardPlan]:
    """``plan_feedforward``-like, by ``planning.solver``: the LM planner, or IPOPT."""
    if config.planning.solver == "lm":
        return plan_feedforward
    from ..peers import require_casadi
    from ..peers.ipopt_planner import plan_feedforward_ipopt

    require_casadi()  # before any work: says how to install it
    return plan_feedforward_ipopt


def _advice(config: ExperimentConfig, exc: PlanningError) -> str:
    """The keys worth trying after a failed plan, in order, with their values."""
    if exc.unreachable:
        return ""
    p, t, r = config.planning, config.timing, config.robot
    limits = [f"a higher robot.{key} (now {getattr(r, key)})" for key in ("input_limit", "torque_limit")
              if getattr(r, key) is not None]
    keys = ([f"a longer motion timing.m (now {t.m})"] + limits if exc.limited else
            [f"planning.wide_rounds (now {p.wide_rounds})", f"planning.wide_iterations (now {p.wide_iterations})",
             *([] if p.time_budget is None else [f"a longer planning.time_budget (now {p.time_budget:g} s)"]),
             f"planning.random_starts (now {p.random_starts})", f"a longer motion timing.m (now {t.m})"])
    return "; worth trying, in this order: " + ", ".join(keys)


def motion_key(config: ExperimentConfig | dict[str, Any]) -> str:
    """The identity of a config's feedforward: its :data:`PLAN_SECTIONS` as canonical JSON.

    Parameters
    ----------
    config : ExperimentConfig or dict
        A config, or a resolved config as stored in a result file.

    Returns
    -------
    str
        Equal for two configs exactly when they have the same feedforward.
    """
    data = config.model_dump(mode="json") if isinstance(config, ExperimentConfig) else config
    sections = {s: data.get(s) for s in PLAN_SECTIONS}
    if isinstance(sections["motion"], dict):  # the hold after the motion is no part of its feedforward
        sections["motion"] = {k: v for k, v in sections["motion"].items() if k != "hold"}
    return json.dumps(sections, sort_keys=True)


def check_same_motion(config: ExperimentConfig, stored: ExperimentConfig, source: str) -> None:
    """Check that a stored feedforward was planned for this config's motion.

    Parameters
    ----------
    config : ExperimentConfig
        The config the feedforward is to be used with.
    stored : ExperimentConfig
        The config stored beside the feedforward.
    source : str
        The file it comes from, named in the error.

    Raises
    ------
    ConfigError
        If it was made for a different robot, motion, timing or planning
        setting; the message names the first differing key.
    """
    if motion_key(config) == motion_key(stored):
        return
    current, before = config.model_dump(mode="json"), stored.model_dump(mode="json")  # the first difference explains
    key = next(filter(None, (_first_difference(before.get(s), current[s], s) for s in PLAN_SECTIONS)),
               " / ".join(PLAN_SECTIONS))
    raise ConfigError(f"{source}: the plan was made for a different {key} than the config's")


def _first_difference(a: Any, b: Any, path: str) -> str | None:
    """The dotted path of the first key where two nested config values differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = list(a) + [k for k in b if k not in a]
        return next(filter(None, (_first_difference(a.get(k), b.get(k), f"{path}.{k}") for k in keys)), None)
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return next(filter(None, (_first_difference(x, y, f"{path}.{i}") for i, (x, y) in enumerate(zip(a, b)))),
                    None)
    return None if a == b else path


def build_plant(config: ExperimentConfig) -> Plant:
    """The perturbed robot, its finer integrator, the noise realisation and the actuator limits
    (``perturbations.input_limit`` where given, else ``robot.input_limit``).

    Parameters
    ----------
    config : ExperimentConfig
        The experiment; its ``perturbations`` section.

    Returns
    -------
    Plant
    """
    p = config.perturbations
    robot = perturbed_robot(config.build_robot(), p.plant.scale.model_dump(), p.plant.offset.model_dump(),
                            p.plant.inertia_about)
    if p.plant.motor_inertia:
        robot = replace(robot, motor_inertia=p.plant.motor_inertia, gear_ratio=p.plant.gear_ratio)
    timing = config.run_timing()
    std = np.concatenate([config.to_si(p.noise.position), config.to_si(p.noise.velocity)])
    limits = config.build_limits() if p.input_limit is None else InputLimits(np.full(robot.n_u, p.input_limit))
    own = _own_model(config) if p.plant.model == "file" else None
    return Plant(DiscreteModel(robot, timing.T_S, p.plant.substeps), make_noise(timing.n_samples, std, p.seed),
                 limits, build_sensing(config), build_actuation(config), p.plant.engine, own)


def _own_model(config: ExperimentConfig) -> FileModel:
    """The robot's own file as MuJoCo compiles it, for ``perturbations.plant.model: file``.

    Raises
    ------
    UnderactError
        Where MuJoCo cannot load the file, or it moves more than the chain.
    """
    import mujoco

    robot, n = config.robot, config.robot.n
    try:
        model = mujoco.MjModel.from_xml_path(robot.file)
    except ValueError as exc:
        raise UnderactError(f"robot.file: {robot.file}: MuJoCo cannot load it as the plant "
                            f"({' '.join(str(exc).split())})") from None
    if model.nv != n:
        raise UnderactError(f"robot.file: {robot.file}: MuJoCo's model of it has {model.nv} degrees of freedom, the "
                            f"arm {n}; perturbations.plant.model: file takes a file of the chain alone")
    scale = config.perturbations.plant.scale
    factors = {key: np.broadcast_to(np.asarray(getattr(scale, key) or 1.0, dtype=float), (n,))
               for key in ("mass", "inertia")}
    joints = robot.chain.joints
    return FileModel(model, tuple(j.name for j in joints), np.array([j.sign for j in joints]),
                     np.array([j.offset for j in joints]), factors["mass"], factors["inertia"])


def build_sensing(config: ExperimentConfig) -> Sensing:
    """The encoders, velocity estimate and measurement delay of ``perturbations`` (:class:`Sensing`)."""
    p = config.perturbations
    counts = p.encoder.counts_per_rev
    step = None
    if counts is not None:  # one revolution (2 pi rad) or one metre over the counts
        full = np.where(config.build_robot().coordinate_is_angle, 2.0 * np.pi, 1.0)
        step = full / np.broadcast_to(np.asarray(counts, dtype=float), full.shape)
    return Sensing(step, p.velocity.estimate, p.velocity.cutoff or np.inf, p.delay.measurement)


def build_actuation(config: ExperimentConfig) -> Actuation:
    """The input delay, motor lag and gain and the torque noise of ``perturbations`` (:class:`Actuation`); the
    noise drawn from its own stream of ``perturbations.seed``."""
    p, timing, n_u = config.perturbations, config.run_timing(), config.robot.n_active
    sigma = np.broadcast_to(np.asarray(p.torque_noise, dtype=float), (n_u,))
    noise = None
    if np.any(sigma > 0):
        noise = np.random.default_rng([p.seed, 1]).standard_normal((timing.n_samples, n_u)) * sigma
    return Actuation(p.delay.input, p.motor.time_constant, p.motor.gain, noise, _pushes(config),
                     p.motor.responsiveness)


def _pushes(config: ExperimentConfig) -> Array | None:
    """The pushes' forces on the plant's grid (:func:`~underact_cli.core.lab.pulse_forces`); None without any."""
    p, timing, n = config.perturbations.pushes, config.run_timing(), config.robot.n
    counts = list(np.broadcast_to(np.asarray(p.count), (n,)))
    pulses = [Pulse(q.joint - 1, q.start, q.width, q.amplitude) for q in p.pulses]
    if any(counts):
        pulses += random_pulses([int(c) for c in counts], p.width, p.magnitudes, p.spacing, timing.duration,
                                np.random.default_rng(p.seed), p.placement)
    if p.on == "actuators":
        driven = set(config.build_robot().active)
        pulses = [q for q in pulses if q.joint in driven]
    if not pulses:
        return None
    substeps = config.perturbations.plant.substeps
    return pulse_forces(pulses, n, timing.n_samples * substeps, timing.T_S / substeps, p.shape)


def initial_state(config: ExperimentConfig, motion_plan: MotionPlan) -> Array:
    """The plant's start: the ideal start plus the configured initial errors.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment; its ``perturbations`` section.
    motion_plan : MotionPlan
        The plan, for the ideal start.

    Returns
    -------
    ndarray, shape (2n,)
    """
    p = config.perturbations
    n = config.robot.n
    error = np.concatenate([config.to_si(p.initial_error or [0.0] * n),
                            config.to_si(p.initial_velocity_error or [0.0] * n)])
    return motion_plan.x_hat[0] + error


def controller_model(config: ExperimentConfig) -> DiscreteModel:
    """The controllers' model: the config's robot at ``T_S`` with its RK4 steps per sample."""
    timing = config.build_timing()
    return DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)


def make_controller(name: str, config: ExperimentConfig, motion_plan: MotionPlan,
                    model: DiscreteModel | None = None) -> Controller:
    """A fresh controller of the registry (:data:`~underact_cli.config.controllers.CONTROLLERS`) for one run.

    Parameters
    ----------
    name : str
        The controller's name (``ff``, ``el``, ``el_initial``, ``no``, ...; ``no+lqr``: NO over the motion, then
        LQR holding the goal, :class:`~underact_cli.core.controllers.Sequenced`).
    config : ExperimentConfig
        The experiment; the controller's section ``controllers.<name>``.
    motion_plan : MotionPlan
        The plan the controller tracks.
    model : DiscreteModel, optional
        The controllers' model (:func:`controller_model`), built here when not given.

    Returns
    -------
    Controller
    """
    model = model or controller_model(config)
    first, _ = parts(name)
    controller = _tracking(name, config, motion_plan, model)
    if config.recovery.kind == "replan" and first != "ff":  # the feedforward measures nothing
        controller = Recovering(controller, lambda plan: _tracking(name, config, plan, model), model,
                                config.recovery_settings(), motion_plan.mu_EL, motion_plan.G)
    # the tracker's own assumed measurement delay, over the whole run (its holder's too: one prediction, fed by
    # every input sent); never the plant's perturbation
    settings = getattr(config.controllers, first, None)
    assumed = getattr(settings, "assumed_delay", 0.0)
    if assumed > 0:
        return DelayCompensated(controller, model, assumed)
    if config.estimator_kind == "ekf" and first != "ff":  # the feedforward measures nothing
        return Estimated(controller, model, config.estimator_settings(), motion_plan.x_hat[0])
    return controller


def _tracking(name: str, config: ExperimentConfig, motion_plan: MotionPlan, model: DiscreteModel) -> Controller:
    """The run's controller ``name`` (``no``, ``no+lqr``, ...) on ``motion_plan``, unwrapped."""
    first, holder = parts(name)
    controller = _bare(first, config, motion_plan, model)
    if holder is None:
        return controller
    return Sequenced(controller, _bare(holder, config, motion_plan, model), motion_plan.motion_samples, name,
                     _catch(holder, config, motion_plan, model))


def _catch(holder: str, config: ExperimentConfig, motion_plan: MotionPlan, model: DiscreteModel) -> Catch | None:
    """Where the LQR holding the goal takes over before the motion's end (``controllers.lqr.catch_*``)."""
    s = config.controllers.lqr
    if holder != "lqr" or s.catch_angle == 0:
        return None
    n = model.robot.n
    lead = round(s.catch_lead / model.dt)
    goal = np.concatenate([motion_plan.x_hat[-1, :n], np.zeros(n)])
    box = np.concatenate([config.to_si(s.catch_angle), config.to_si(s.catch_velocity)])
    return Catch(max(motion_plan.motion_samples - lead, 0), box, goal,
                 np.flatnonzero(model.robot.coordinate_is_angle))


def _bare(name: str, config: ExperimentConfig, motion_plan: MotionPlan, model: DiscreteModel) -> Controller:
    """One controller of the registry as its entry builds it, from its section ``controllers.<name>``."""
    entry = CONTROLLERS[name]
    return entry.build(motion_plan, model, getattr(config.controllers, name) if entry.settings is not None else None)


@dataclass
class ExperimentResult:
    """The plan and one run per controller, on the same plant, start and noise.

    Attributes
    ----------
    plan : MotionPlan
        The motion.
    plant : Plant
        The plant every run shared.
    x0 : ndarray, shape (2n,)
        The plant's initial state.
    runs : dict of str to RunResult
        One run per controller, in the order run.
    """

    plan: MotionPlan
    plant: Plant
    x0: Array
    runs: dict[str, RunResult]


def run_experiment(config: ExperimentConfig, motion_plan: MotionPlan | None = None,
                   controllers: list[str] | None = None) -> ExperimentResult:
    """Plan (unless a plan is given) and run each controller on the same perturbed plant.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment.
    motion_plan : MotionPlan, optional
        A plan of this config's motion (from :func:`plan`); planned here when not given.
    controllers : list of str, optional
        The controllers to run; ``simulation.controllers`` when not given.

    Returns
    -------
    ExperimentResult
    """
    motion_plan = motion_plan or plan(config)
    plant = build_plant(config)
    x0 = initial_state(config, motion_plan)
    bound = config.to_si(config.simulation.divergence_bound)
    model = controller_model(config)  # one for every controller: a model is immutable
    runs = {name: simulate(motion_plan, make_controller(name, config, motion_plan, model), plant, x0, bound)
            for name in controllers or config.simulation.controllers}
    return ExperimentResult(motion_plan, plant, x0, runs)
