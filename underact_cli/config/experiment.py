"""Experiment configuration files (YAML, validated by pydantic).

A config declares the robot, the motion, the timing, the controllers, the
planning settings, the perturbations of the plant and, optionally, the paper's
reported results. Angles are in degrees, lengths in metres, masses in kg,
inertias in kg m^2, friction in N m s/rad (viscous) and N m (dry), times in s.
See ``configs/paper_vi_b_2link.yaml`` for a commented example.

Unknown keys and impossible values are rejected; every error is one line that
names the file and the key path (:class:`~underact_cli.errors.ConfigError`).
"""

from __future__ import annotations

import dataclasses
import re
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

import annotated_types
import numpy as np
import yaml
from pydantic import (
    Field,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)

from ..core.estimation import EstimatorSettings
from ..core.limits import InputLimits
from ..core.models import Robot
from ..core.planning import MAX_ITERATION_STEPS, WEIGHT_SETTINGS, PlanningSettings, iteration_steps, search_timing
from ..core.plant import joint_inertias, perturbed_robot
from ..core.recovery import RecoverySettings
from ..core.timing import Timing
from ..errors import ConfigError
from ..robots import KINDS, RobotConfig, RobotKind
from ..schema import Strict, dotted_keys
from .controllers import CONTROLLERS, ControllerName
from .estimator import EstimatorConfig
from .perturbations import PerturbationsConfig
from .recovery import RecoveryConfig
from .yaml_input import apply_override, read_yaml, validation_message


# -- motion, timing, controllers, planning --------------------------------------
class MotionConfig(Strict):
    """Rest-to-rest motion; angles in degrees (the cart position in metres)."""

    start: list[float] = Field(description="rest position per joint [deg; m for a cart]")
    goal: list[float] = Field(description="rest position to reach at m T [deg; m for a cart]")
    hold: float = Field(0.0, ge=0, description="time the controllers keep the goal after the motion [s], whole "
                                               "periods timing.T; the run lasts m T + hold")


class TimingConfig(Strict):
    """``T`` [s], ``m``, ``a``, ``m_S`` (DESIGN.md section 1) and RK4 substeps per ``T_S``."""

    T: float = Field(ge=1e-6, le=1e4, description="feedforward sample time [s], from 1 us to 10^4 s")
    m: PositiveInt = Field(description="feedforward values: the motion lasts m T")
    a: PositiveInt = Field(1, description="controller sub-intervals per T, each T / a")
    m_S: PositiveInt = Field(description="controller samples per sub-interval: T_S = T / (a m_S)")
    substeps: PositiveInt = Field(4, description="RK4 steps per T_S in the controller's model")
    input_hold: Literal["zero", "first"] = Field("zero", description="the feedforward between its values: zero: "
                                                 "held over T (the paper); first: linear from one value to the "
                                                 "next, the last to the goal's equilibrium input")


#: The controllers' settings, one section per controller of the registry that has settings
#: (``controllers.el``, ``controllers.no``); which controllers run is ``simulation.controllers``.
ControllersConfig = create_model(
    "ControllersConfig", __base__=Strict,
    __doc__="The settings of each controller, one section per controller (see underact_cli.config.controllers).",
    **{e.name: (e.settings, Field(... if e.settings_required else e.settings(), description=e.title))
       for e in CONTROLLERS.values() if e.settings is not None})


class _PlanningSection(Strict):
    """``planning``: the planner and its settings (:class:`PlanningSettings`, from which the keys are made)."""

    solver: Literal["lm", "ipopt"] = Field("lm", description="lm: the Levenberg-Marquardt planner with its "
                                           "searches; ipopt: IPOPT on the multiple-shooting problem from the "
                                           "same first starts (needs the casadi extra)")

    def settings(self) -> PlanningSettings:
        """The solver's settings."""
        return PlanningSettings(**self.model_dump(exclude={"solver"}))


def _planning_keys() -> dict[str, Any]:
    """The ``planning`` keys: each setting of :class:`PlanningSettings` with its type, default, description and
    bounds."""
    types = typing.get_type_hints(PlanningSettings)
    return {f.name: (_bounded(types[f.name], f.metadata["bounds"]),
                     Field(f.default, description=f.metadata["description"]))
            for f in dataclasses.fields(PlanningSettings)}


def _bounded(annotation: Any, bounds: dict[str, float]) -> Any:
    """``annotation`` with ``bounds`` on its number (``float | None``: on the float)."""
    if not bounds:
        return annotation
    optional = type(None) in typing.get_args(annotation)
    number = next(a for a in typing.get_args(annotation) if a is not type(None)) if optional else annotation
    kinds = {"gt": annotated_types.Gt, "ge": annotated_types.Ge, "lt": annotated_types.Lt}
    bounded = Annotated[(number, *(kinds[kind](value) for kind, value in bounds.items()))]
    return bounded | None if optional else bounded


#: The config's ``planning`` section, made from :class:`PlanningSettings` (one default and description each).
PlanningConfig = create_model("PlanningConfig", __base__=_PlanningSection, __doc__=_PlanningSection.__doc__,
                              **_planning_keys())


# -- simulation and reference -------------------------------------------------
class SimulationConfig(Strict):
    """Which controllers ``underact simulate`` runs, and when a run counts as diverged."""

    controllers: list[ControllerName] = Field(default_factory=lambda: ["ff", "el", "no"], min_length=1,
                                              description="the controllers simulate runs, each once")
    divergence_bound: PositiveFloat | list[PositiveFloat] = Field(
        180.0, description="position error beyond which a run diverged [deg; m for a cart]: one value for "
                           "every joint, or one per joint")
    success_bound: PositiveFloat = Field(2.0, description="a run reached the goal where every |final error| is "
                                                          "below this [deg; m for a cart]")
    success: Literal["final_error", "final_state", "swingup"] = Field(
        "final_error", description="when a run succeeded: final_error, every |final error| below success_bound; "
                                   "final_state, every final angle within success_bound of its goal up to whole "
                                   "turns and every |final velocity| below success_velocity_bound (the "
                                   "double-pendulum benchmark's robustness rule); swingup, the benchmark's rule "
                                   "(the end effector above 0.9 (l1 + l2) from some time to the end; a two-link arm "
                                   "under gravity)")
    success_velocity_bound: PositiveFloat | None = Field(
        None, description="with success: final_state, the bound on every |final velocity| [deg/s; m/s for a "
                          "cart]; none: velocities unchecked")

    @field_validator("controllers")
    @classmethod
    def _once_each(cls, names: list[str]) -> list[str]:
        return once_each(names)


def once_each(names: list[str]) -> list[str]:
    """A list of controllers, each at most once."""
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise ValueError(f"{', '.join(twice)} given more than once: each controller runs once")
    return names


class ReferenceConfig(Strict):
    """The paper's reported results, shown beside ours."""

    source: str = Field(description="where in the paper")
    final_errors: dict[ControllerName, list[float]] = Field(description="final error per joint [deg]")


def checked_name(name: str) -> str:
    """An experiment's or sweep's name: it becomes part of a file name, so letters, digits, ``_``, ``-``
    and ``.``, not starting with ``.``."""
    if not re.fullmatch(r"[A-Za-z0-9_\-][A-Za-z0-9_.\-]*", name):
        raise ValueError(f"{name!r} must be letters, digits, _, - and . (not first): it names the output files")
    return name


class ExperimentConfig(Strict):
    """One experiment: robot, motion, timing, controllers and perturbations."""

    name: str = Field(description="names the default outputs, results/NAME_plan.h5 and results/NAME_simulation.h5")
    description: str = Field("", description="free text, for the reader")
    robot: RobotConfig
    motion: MotionConfig
    timing: TimingConfig
    controllers: ControllersConfig  # type: ignore[valid-type]
    planning: PlanningConfig = PlanningConfig()
    perturbations: PerturbationsConfig = PerturbationsConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    recovery: RecoveryConfig = RecoveryConfig()
    simulation: SimulationConfig = SimulationConfig()
    reference: ReferenceConfig | None = None

    @field_validator("name")
    @classmethod
    def _file_name(cls, name: str) -> str:
        return checked_name(name)

    @model_validator(mode="after")
    def _dimensions(self) -> ExperimentConfig:
        n = self.robot.n
        per_joint = {"motion.start": self.motion.start, "motion.goal": self.motion.goal,
                     "perturbations.initial_error": self.perturbations.initial_error,
                     "perturbations.initial_velocity_error": self.perturbations.initial_velocity_error}
        if self.reference:
            per_joint.update({f"reference.final_errors.{k}": v for k, v in self.reference.final_errors.items()})
        if isinstance(self.simulation.divergence_bound, list):
            per_joint["simulation.divergence_bound"] = self.simulation.divergence_bound
        for key, values in per_joint.items():
            if values is not None and len(values) != n:
                raise ValueError(f"{key}: has {len(values)} values, the robot has {n} joints")
        n_u = self.robot.n_active
        if self.timing.m * n_u < 2 * n:
            raise ValueError(f"timing.m: {self.timing.m} input value{'s' if self.timing.m * n_u > 1 else ''} of "
                             f"{n_u} active joint{'s' if n_u > 1 else ''} cannot steer the {2 * n} states rest to rest "
                             f"(m n_u >= 2 n: timing.m >= {-(-2 * n // n_u)})")
        if self.planning.solver == "ipopt" and getattr(self.robot, "torque_limit", None) is not None:
            raise ValueError("planning.solver: ipopt does not take robot.torque_limit; use lm")
        steps = iteration_steps(self.build_timing(), n_u)
        if steps > MAX_ITERATION_STEPS:
            raise ValueError(f"timing.m: {self.timing.m} samples of {n_u} input{'s' if n_u > 1 else ''}, each "
                             f"{self.build_timing().samples_per_T * self.timing.substeps} RK4 steps (timing.a x m_S x "
                             f"substeps), make one minimum-norm iteration of planning {steps:,} steps, more than "
                             f"the {MAX_ITERATION_STEPS:,} planning takes on (its time grows with m^3; "
                             f"see docs/planning.md)")
        periods = self.motion.hold / self.timing.T
        if abs(periods - round(periods)) > 1e-9 * max(1.0, periods):
            raise ValueError(f"motion.hold: {self.motion.hold:g} s is not a whole number of periods timing.T = "
                             f"{self.timing.T:g} s")
        if self.simulation.success == "swingup" and not self.is_benchmark_arm:
            raise ValueError("simulation.success: swingup is the double-pendulum benchmark's rule, for a two-link "
                             "arm under gravity with torque input")
        held = [name for name in self.simulation.controllers if "+" in name]
        if held and not self.hold_periods:
            raise ValueError(f"simulation.controllers: {held[0]}: {held[0].split('+')[1]} holds the goal after the "
                             "motion, and motion.hold is 0 s")
        G = self.controllers.el.G
        if isinstance(G, list) and len(G) != 2 * n:
            raise ValueError(f"controllers.el.G: has {len(G)} values, the state has {2 * n}")
        for part in ("scale", "offset"):
            change = getattr(self.perturbations.plant, part)
            for name, value in change.model_dump(exclude_none=True).items():
                if isinstance(value, list) and len(value) != n:
                    raise ValueError(f"perturbations.plant.{part}.{name}: has {len(value)} values, "
                                     f"the robot has {n} joints")
        self._physical_plant()
        self._lab()
        self._engine()
        self._objective()
        return self

    def _objective(self) -> None:
        """The weighted objective and the first-order hold: some weight positive, the ipopt planner not asked for
        them, no torque limit of an acceleration input (they keep input limits)."""
        p = self.planning
        weights = {f"planning.{k}": getattr(p, k) for k in WEIGHT_SETTINGS}
        given = {k: v for k, v in weights.items() if v is not None}
        if given and not any(v > 0 for v in given.values()):
            raise ValueError(f"{', '.join(given)}: an objective of all-zero weights; set one of them > 0, or none "
                             "for the paper's minimum norm")
        values = p.search_values
        search_timing(self.build_timing(), p.settings())  # the search's grid: search_values divides timing.m
        smooth = [*given, *(["timing.input_hold"] if self.timing.input_hold == "first" else []),
                  *(["planning.search_values"] if values not in (None, self.timing.m) else [])]
        if not smooth:
            return
        if p.solver == "ipopt":
            raise ValueError(f"{smooth[0]}: the weighted objective and the first-order hold are planned by solver "
                             "lm, not ipopt")
        if getattr(self.robot, "torque_limit", None) is not None:
            raise ValueError(f"{smooth[0]}: the weighted objective and the first-order hold keep robot.input_limit, "
                             "not the torque limit of an acceleration input (robot.torque_limit)")

    def _engine(self) -> None:
        """MuJoCo as the plant: installed, and an arm; motor inertia on our own plant of an arm."""
        if self.perturbations.plant.motor_inertia and (self.robot.kind == "cart_pole"
                                                       or self.perturbations.plant.engine == "mujoco"):
            raise ValueError("perturbations.plant.motor_inertia: the motors' rotors are modelled on an arm's plant "
                             "of engine internal (not a cart_pole's, not MuJoCo's)")
        if getattr(self.robot, "motor_inertia", 0.0) and self.perturbations.plant.engine == "mujoco":
            raise ValueError("robot.motor_inertia: the motors' rotors are modelled on the plant of engine internal, "
                             "not MuJoCo's")
        if self.perturbations.plant.engine != "mujoco":
            if self.perturbations.plant.model == "file":
                raise ValueError("perturbations.plant.model: file needs engine: mujoco")
            return
        try:
            import mujoco  # noqa: F401
        except ImportError:
            raise ValueError("perturbations.plant.engine: mujoco needs MuJoCo, not installed here: "
                             "pip install 'underact[mujoco]'") from None
        if self.robot.kind == "cart_pole":
            raise ValueError("perturbations.plant.engine: mujoco is for arms (planar_arm, urdf), not a cart_pole")
        plant = self.perturbations.plant
        if plant.model != "file":
            return
        if self.robot.kind not in ("urdf", "mjcf"):
            raise ValueError("perturbations.plant.model: file needs a robot read from one (robot.kind urdf or mjcf)")
        changed = [f"{part}.{name}" for part in ("scale", "offset")
                   for name in getattr(plant, part).model_dump(exclude_none=True)
                   if name in ("length", "com") or (part == "offset" and name in ("mass", "inertia"))]
        if changed:
            raise ValueError(f"perturbations.plant.{changed[0]}: not with plant.model: file (the file's bodies keep "
                             "their geometry; scale mass and inertia, change viscous and dry)")

    def _lab(self) -> None:
        """Encoders, velocity estimate, delays and torque noise that the run can have."""
        p, timing = self.perturbations, self.run_timing()
        per = {"perturbations.encoder.counts_per_rev": (p.encoder.counts_per_rev, self.robot.n, "joints"),
               "perturbations.torque_noise": (p.torque_noise, self.robot.n_active, "active joints")}
        for key, (value, count, what) in per.items():
            if isinstance(value, list) and len(value) != count:
                raise ValueError(f"{key}: has {len(value)} values, the robot has {count} {what}")
        pushes = p.pushes
        if isinstance(pushes.count, list) and len(pushes.count) != self.robot.n:
            raise ValueError(f"perturbations.pushes.count: has {len(pushes.count)} values, the robot has "
                             f"{self.robot.n} joints")
        for key, (low, high) in (("width", pushes.width), ("amplitude", pushes.magnitudes)):
            if low > high:
                raise ValueError(f"perturbations.pushes.{key}: the range's first value {low:g} exceeds its "
                                 f"second {high:g}")
        counts = pushes.count if isinstance(pushes.count, list) else [pushes.count] * self.robot.n
        if pushes.placement == "staggered" and sum(counts):
            if (sum(counts) + 1) * pushes.spacing > timing.duration:
                raise ValueError(f"perturbations.pushes.count: {sum(counts)} pushes {pushes.spacing:g} s apart (and "
                                 f"from the start) do not fit into {self.run_span()}")
            if pushes.width[1] > 2 * pushes.spacing:
                raise ValueError(f"perturbations.pushes.width: staggered pushes up to {pushes.width[1]:g} s wide "
                                 f"need a spacing of at least half that ({pushes.spacing:g} s)")
        most = max(counts)
        if pushes.placement == "uniform" and most and \
                most * pushes.width[1] + (most - 1) * pushes.spacing >= timing.duration:
            raise ValueError(f"perturbations.pushes.count: {most} pushes of up to {pushes.width[1]:g} s, "
                             f"{pushes.spacing:g} s apart, do not fit into {self.run_span()}")
        if pushes.width[1] >= timing.duration:
            raise ValueError(f"perturbations.pushes.width: {pushes.width[1]:g} s is not shorter than "
                             f"{self.run_span()}")
        for i, pulse in enumerate(pushes.pulses):
            if pulse.joint > self.robot.n:
                raise ValueError(f"perturbations.pushes.pulses.{i}.joint: {pulse.joint}, the robot has "
                                 f"{self.robot.n} joints")
            if pulse.start + pulse.width > timing.duration:
                raise ValueError(f"perturbations.pushes.pulses.{i}: ends at {pulse.start + pulse.width:g} s, after "
                                 f"{self.run_span()}")
        nyquist = 1.0 / (2.0 * timing.T_S)
        if p.velocity.estimate == "filtered" and p.velocity.cutoff is None:
            raise ValueError("perturbations.velocity.cutoff: needed with estimate: filtered")
        if p.velocity.cutoff is not None and p.velocity.cutoff >= nyquist:
            raise ValueError(f"perturbations.velocity.cutoff: {p.velocity.cutoff:g} Hz is not below the Nyquist "
                             f"frequency {nyquist:g} Hz of T_S = {timing.T_S:g} s")
        for key in ("measurement", "input"):
            delay = getattr(p.delay, key)
            if delay >= timing.duration:
                raise ValueError(f"perturbations.delay.{key}: {delay:g} s is not shorter than the motion "
                                 f"(m T = {timing.duration:g} s)")
        for name in ("el", "no"):
            assumed = getattr(self.controllers, name).assumed_delay
            if assumed >= timing.duration:
                raise ValueError(f"controllers.{name}.assumed_delay: {assumed:g} s is not shorter than "
                                 f"{self.run_span()}")
            if assumed and self.estimator_kind == "ekf":  # the estimator's own delays carry it there
                raise ValueError(f"controllers.{name}.assumed_delay: not with an estimator (estimator.kind "
                                 f"{self.estimator.kind}): give the delay as estimator.delays, or set "
                                 f"estimator.kind: none")
        for delay in self.estimator.delays:
            samples = delay / timing.T_S
            if abs(samples - round(samples)) > 1e-6:
                raise ValueError(f"estimator.delays: {delay:g} s is not a whole number of controller samples "
                                 f"(T_S = {timing.T_S:g} s)")
            if delay >= timing.duration:
                raise ValueError(f"estimator.delays: {delay:g} s is not shorter than {self.run_span()}")
        if self.estimator.compensate and not self.estimator.disturbance:
            raise ValueError("estimator.compensate: needs estimator.disturbance > 0, the disturbance it takes off "
                             "the input")

    def _physical_plant(self) -> None:
        """The perturbed plant's parameters are physical: masses and lengths positive, the rest non-negative."""
        plant = self.perturbations.plant
        scale, offset = plant.scale.model_dump(exclude_none=True), plant.offset.model_dump(exclude_none=True)
        if plant.inertia_about == "joint" and self.robot.kind == "cart_pole":
            raise ValueError("perturbations.plant.inertia_about: joint is a planar arm's parameterisation, not a "
                             "cart_pole's")
        if not scale and not offset:  # the plant is the robot, whose own checks hold
            return
        robot = perturbed_robot(self.build_robot(), scale, offset, plant.inertia_about)
        if plant.inertia_about == "joint":  # its own inertia may be negative (a body no rigid one is): the benchmark's
            for i, about in enumerate(joint_inertias(robot)):
                if about <= 0:
                    raise ValueError(f"perturbations.plant: makes the plant's link {i + 1} inertia about its joint "
                                     f"{about:g}; it must be positive")
        for parameter, joint, value in robot.mismatch_values():
            positive = parameter in ("mass", "length")
            signed = plant.negative_friction and parameter in ("viscous", "dry")
            about_joint = parameter == "inertia" and plant.inertia_about == "joint" and plant.engine == "internal"
            if value > 0 or (value == 0 and not positive) or signed or about_joint:
                continue
            if parameter == "inertia" and plant.inertia_about == "joint":
                raise ValueError(f"perturbations.plant.engine: mujoco: the plant's {joint} inertia about its centre "
                                 f"of mass becomes {value:g} (its inertia about the joint below m r^2), which MuJoCo "
                                 "cannot take")
            key = "scale" if getattr(plant.scale, parameter) is not None else "offset"
            allow = " (or set perturbations.plant.negative_friction: true)" if parameter in ("viscous", "dry") else ""
            raise ValueError(f"perturbations.plant.{key}.{parameter}: makes the plant's {joint} {parameter} "
                             f"{value:g}; it must be {'positive' if positive else 'non-negative'}{allow}")

    # -- derived objects --------------------------------------------------------
    def build_robot(self) -> Robot:
        """The controller's model (a :class:`PlanarArm` or :class:`CartPole`)."""
        return self.robot.build()

    @property
    def robot_kind(self) -> RobotKind:
        """The robot's kind (:mod:`underact_cli.robots`): how its coordinates and input are named and drawn."""
        return KINDS[self.robot.kind]

    def build_limits(self) -> InputLimits:
        """The actuator limits (:class:`InputLimits`; none set by default)."""
        return self.robot.build_limits()

    def build_timing(self) -> Timing:
        """The motion's time grid (``T``, ``m``, ``a``, ``m_S``, substeps)."""
        t = self.timing
        return Timing(t.T, t.m, t.a, t.m_S, t.substeps, t.input_hold)

    @property
    def hold_periods(self) -> int:
        """The periods ``T`` of ``motion.hold``."""
        return round(self.motion.hold / self.timing.T)

    def run_timing(self) -> Timing:
        """The run's time grid: the motion's and the hold's periods (:meth:`Timing.with_hold`)."""
        return self.build_timing().with_hold(self.hold_periods)

    @property
    def is_benchmark_arm(self) -> bool:
        """Whether the robot is the double-pendulum benchmark's: a two-link arm under gravity with torque input."""
        r = self.robot
        return r.n == 2 and r.kind != "cart_pole" and r.input == "torque" and getattr(r, "gravity", 1.0) > 0

    @property
    def estimator_kind(self) -> str:
        """``ekf`` or ``none``: ``estimator.kind``, ``auto`` resolved (ekf where what the controllers measure is
        not the state: encoders, a velocity estimate, measurement noise or delay)."""
        if self.estimator.kind != "auto":
            return self.estimator.kind
        p = self.perturbations
        lab = (p.encoder.counts_per_rev is not None or p.velocity.estimate != "exact" or p.noise.position > 0
               or p.noise.velocity > 0 or p.delay.measurement > 0)
        return "ekf" if lab else "none"

    def estimator_settings(self) -> EstimatorSettings:
        """The ``estimator`` section in SI units, per coordinate (:meth:`to_si`)."""
        e = self.estimator
        return EstimatorSettings(self.to_si(e.process_position), self.to_si(e.process_velocity),
                                 self.to_si(e.measurement_position),
                                 None if e.measurement_velocity is None else self.to_si(e.measurement_velocity),
                                 self.to_si(e.initial_position),
                                 self.to_si(e.initial_velocity), e.divergence, tuple(e.delays), e.memory,
                                 e.prune, e.disturbance, e.compensate)

    def recovery_settings(self) -> RecoverySettings:
        """The ``recovery`` section in SI units (:meth:`to_si`)."""
        r = self.recovery
        return RecoverySettings(self.to_si(r.angle), self.to_si(r.velocity),
                                tuple(r.durations), r.starts, r.spread, r.iterations, r.retry, r.failures,
                                max(1, round(r.horizon / self.build_timing().T_S)), r.check, r.seed)

    def run_span(self) -> str:
        """The run's length in words, for messages: ``the motion (m T = 3 s)`` or with a hold ``the run (m T +
        hold = 10 s)``."""
        what = "the motion (m T" if not self.hold_periods else "the run (m T + hold"
        return f"{what} = {self.run_timing().duration:g} s)"

    def to_si(self, values: list[float] | float) -> np.ndarray:
        """Per-joint values from config units to SI.

        Parameters
        ----------
        values : float or list of float
            One value per joint (or one for all) in deg, m (deg/s, m/s).

        Returns
        -------
        ndarray, shape (n,)
            In rad, m (rad/s, m/s).
        """
        angle = self.build_robot().coordinate_is_angle
        v = np.broadcast_to(np.asarray(values, dtype=float), angle.shape)
        return np.where(angle, np.deg2rad(v), v)

    def from_si(self, values: np.ndarray) -> np.ndarray:
        """Per-joint values from SI to config units; the inverse of :meth:`to_si`.

        Parameters
        ----------
        values : ndarray, shape (..., n)
            In rad, m.

        Returns
        -------
        ndarray, shape (..., n)
            In deg, m.
        """
        angle = self.build_robot().coordinate_is_angle
        return np.where(angle, np.degrees(values), values)

    @property
    def q_start(self) -> np.ndarray:
        return self.to_si(self.motion.start)

    @property
    def q_goal(self) -> np.ndarray:
        return self.to_si(self.motion.goal)


def validate_config(data: dict, source: str) -> ExperimentConfig:
    """Validate a raw mapping; ``source`` names it in errors."""
    try:
        return ExperimentConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(validation_message(source, err, dotted_keys(ExperimentConfig))) from None


def load_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> ExperimentConfig:
    """Load, override and validate an experiment config.

    Parameters
    ----------
    path : path of the YAML file.
    overrides : ``dotted.path=value`` assignments applied before validation.

    Raises
    ------
    ConfigError
        With a one-line message naming the file and the key.
    """
    data = read_yaml(path)
    if "base" in data and "robot" not in data:
        raise ConfigError(f"{path}: a sweep file (it has base:), not an experiment config: run it with underact sweep")
    for assignment in overrides:
        apply_override(data, assignment, str(path))
    _files_relative_to(data, Path(path).parent)
    if any(not assignment.split("=", 1)[0].strip().startswith(REFERENCE_NEUTRAL) for assignment in overrides):
        data.pop("reference", None)  # the paper's results belong to the experiment as the file gives it
    return validate_config(data, str(path))


def _files_relative_to(data: dict, folder: Path) -> None:
    """A robot's description file (``robot.file``) named relative to the config, as the path from here."""
    robot = data.get("robot")
    if isinstance(robot, dict) and isinstance(robot.get("file"), str) and not Path(robot["file"]).is_absolute():
        robot["file"] = str(folder / robot["file"])


#: Keys whose override keeps a config the paper's experiment (its ``reference`` applies): what is run and
#: how it is judged, not what the experiment is.
REFERENCE_NEUTRAL = ("name", "description", "simulation.controllers", "simulation.success_bound", "reference")


def config_to_yaml(config: ExperimentConfig) -> str:
    """The resolved config (defaults filled in) as YAML text."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
