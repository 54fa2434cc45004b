"""From a validated config to closed-loop runs: the glue of ``underact simulate`` (no I/O)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .config import ExperimentConfig
from .errors import ConfigError
from .core.controllers import (Controller, ExtendedLinearization, Feedforward, InitialErrorEL,
                               ShrinkingHorizonNO)
from .core.discretization import DiscreteModel
from .core.offline import MotionPlan, complete_plan
from .core.planning import FeedforwardPlan, PlanningError, plan_feedforward
from .core.plant import Plant, make_noise, perturbed_robot
from .core.simulation import RunResult, simulate

Array = NDArray[np.float64]


def plan(config: ExperimentConfig, parallel_map: Callable[..., Any] = map) -> MotionPlan:
    """Plan the experiment's motion: feedforward, ideal trajectory and EL gains.

    ``parallel_map`` runs the independent planning attempts (e.g. a process pool's ``map``).
    """
    return plan_from_feedforward(config, feedforward(config, parallel_map))


def feedforward(config: ExperimentConfig, parallel_map: Callable[..., Any] = map) -> FeedforwardPlan:
    """The config's minimum-norm rest-to-rest feedforward (the expensive part of a plan).

    Raises
    ------
    PlanningError
        Naming the config keys that decide whether the goal is reachable.
    """
    timing = config.build_timing()
    try:
        return plan_feedforward(config.build_robot(), timing, config.q_start, config.q_goal,
                                config.planning.settings(), parallel_map)
    except PlanningError as exc:
        raise PlanningError(f"motion.goal {config.motion.goal} not reached in m T = {timing.duration:g} s "
                            f"({exc}); a longer motion (timing.m, timing.T) or more planning.random_starts "
                            "may reach it") from None


#: Config sections that a stored feedforward depends on; a plan file is reused
#: only if they agree (the gains are recomputed from ``controllers``).
PLAN_SECTIONS = ("robot", "motion", "timing", "planning")


def first_difference(a: Any, b: Any, path: str = "") -> str | None:
    """The dotted path of the first key where two nested config dicts differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            found = first_difference(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
            if found:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            found = first_difference(x, y, f"{path}.{i}")
            if found:
                return found
        return None
    return None if a == b else path


def reuse_plan(config: ExperimentConfig, stored_config: dict[str, Any], ff: FeedforwardPlan,
               source: str) -> MotionPlan:
    """A motion plan from a stored feedforward, after checking that it fits ``config``.

    Raises
    ------
    ConfigError
        If the stored plan was made for a different robot, motion, timing or
        planning setting (the message names the first differing key).
    """
    current = config.model_dump(mode="json")
    for section in PLAN_SECTIONS:
        key = first_difference(stored_config.get(section), current[section], section)
        if key:
            raise ConfigError(f"{source}: the plan was made for a different {key} than the config's")
    return plan_from_feedforward(config, ff)


def plan_from_feedforward(config: ExperimentConfig, ff: FeedforwardPlan) -> MotionPlan:
    """The ideal trajectory and the config's gains (``mu_EL``, ``G``) about a planned feedforward."""
    c = config.controllers
    return complete_plan(config.build_robot(), config.build_timing(), ff, c.mu_EL, c.G)


def build_plant(config: ExperimentConfig) -> Plant:
    """The perturbed robot, its finer integrator, the noise realisation and the input limit."""
    p = config.perturbations
    robot = perturbed_robot(config.build_robot(), p.plant.scale.model_dump(), p.plant.offset.model_dump())
    timing = config.build_timing()
    std = np.concatenate([config.to_si(p.noise.position), config.to_si(p.noise.velocity)])
    return Plant(DiscreteModel(robot, timing.T_S, p.plant.substeps), make_noise(timing.n_samples, std, p.seed),
                 p.input_limit)


def initial_state(config: ExperimentConfig, plan: MotionPlan) -> Array:
    """The plant's start: the ideal start plus the configured initial errors."""
    p = config.perturbations
    n = config.robot.n
    error = np.concatenate([config.to_si(p.initial_error or [0.0] * n),
                            config.to_si(p.initial_velocity_error or [0.0] * n)])
    return plan.x_hat[0] + error


def make_controller(name: str, config: ExperimentConfig, plan: MotionPlan) -> Controller:
    """A fresh controller of the given name (``ff``, ``el``, ``el_initial``, ``no``)."""
    c = config.controllers
    if name == "no":
        timing = config.build_timing()
        model = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)
        return ShrinkingHorizonNO(plan, model, c.mu_NO, c.iterations, c.time_budget,
                                  adaptive=c.damping == "adaptive", guarded_start=c.no_start == "guarded")
    return {"ff": Feedforward, "el": ExtendedLinearization, "el_initial": InitialErrorEL}[name](plan)


@dataclass
class ExperimentResult:
    """The plan and one run per controller, on the same plant, start and noise."""

    plan: MotionPlan
    plant: Plant
    x0: Array
    runs: dict[str, RunResult]


def run_experiment(config: ExperimentConfig, motion_plan: MotionPlan | None = None,
                   controllers: list[str] | None = None) -> ExperimentResult:
    """Plan (unless a plan is given) and run each controller on the same perturbed plant."""
    motion_plan = motion_plan or plan(config)
    plant = build_plant(config)
    x0 = initial_state(config, motion_plan)
    bound = float(np.deg2rad(config.simulation.divergence_bound))
    runs = {name: simulate(motion_plan, make_controller(name, config, motion_plan), plant, x0, bound)
            for name in controllers or config.simulation.controllers}
    return ExperimentResult(motion_plan, plant, x0, runs)
