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

import re
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml
from pydantic import (BaseModel, ConfigDict, Field, NonNegativeFloat, PositiveFloat, PositiveInt,
                      ValidationError, model_validator)

from .core.models import CartPole, Link, PlanarArm, Robot
from .core.planning import PlanningSettings
from .core.timing import Timing
from .errors import ConfigError

InputModeName = Literal["torque", "acceleration"]
ControllerName = Literal["ff", "el", "el_initial", "no"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# -- robot -------------------------------------------------------------------
class LinkConfig(_Strict):
    """One link of a planar arm and its joint."""

    length: PositiveFloat = Field(description="joint to next joint [m]")
    mass: PositiveFloat = Field(description="[kg]")
    com: NonNegativeFloat = Field(description="joint to centre of mass, along the link [m]")
    inertia: NonNegativeFloat = Field(description="about the centre of mass [kg m^2]")
    joint: Literal["active", "passive"]
    viscous: NonNegativeFloat = Field(0.0, description="[N m s/rad]")
    dry: NonNegativeFloat = Field(0.0, description="Coulomb friction [N m]")


class PlanarArmConfig(_Strict):
    """A planar serial arm; ``links`` from base to tip."""

    kind: Literal["planar_arm"]
    links: list[LinkConfig] = Field(min_length=2)
    friction_smoothing: PositiveFloat = Field(0.05, description="dry-friction smoothing velocity [rad/s]")
    gravity: NonNegativeFloat = Field(0.0, description="in-plane gravity [m/s^2]; 0 = horizontal plane")
    input: InputModeName = "torque"

    @model_validator(mode="after")
    def _one_active(self) -> PlanarArmConfig:
        if not any(link.joint == "active" for link in self.links):
            raise ValueError("robot.links: no active joint; at least one joint must be active")
        return self

    @property
    def n(self) -> int:
        return len(self.links)

    def build(self) -> PlanarArm:
        links = tuple(Link(l.length, l.mass, l.com, l.inertia, l.joint == "active", l.viscous, l.dry)
                      for l in self.links)
        return PlanarArm(links, self.friction_smoothing, self.gravity, self.input)


class CartPoleConfig(_Strict):
    """A cart-pole; the pole angle is measured from upright."""

    kind: Literal["cart_pole"]
    cart_mass: PositiveFloat
    pole_mass: PositiveFloat
    pole_com: PositiveFloat = Field(description="pivot to centre of mass [m]")
    pole_inertia: NonNegativeFloat = Field(description="about the centre of mass [kg m^2]")
    pole_length: PositiveFloat = Field(description="for drawing [m]")
    gravity: NonNegativeFloat = 9.81
    cart_viscous: NonNegativeFloat = 0.0
    cart_dry: NonNegativeFloat = 0.0
    pole_viscous: NonNegativeFloat = 0.0
    pole_dry: NonNegativeFloat = 0.0
    friction_smoothing: PositiveFloat = 0.05
    input: InputModeName = "torque"

    @property
    def n(self) -> int:
        return 2

    def build(self) -> CartPole:
        return CartPole(**self.model_dump(exclude={"kind", "input"}), input_mode=self.input)


RobotConfig = Annotated[Union[PlanarArmConfig, CartPoleConfig], Field(discriminator="kind")]


# -- motion, timing, controllers, planning --------------------------------------
class MotionConfig(_Strict):
    """Rest-to-rest motion; angles in degrees (the cart position in metres)."""

    start: list[float]
    goal: list[float]


class TimingConfig(_Strict):
    """``T`` [s], ``m``, ``a``, ``m_S`` (DESIGN.md section 1) and RK4 substeps per ``T_S``."""

    T: PositiveFloat
    m: PositiveInt
    a: PositiveInt = 1
    m_S: PositiveInt
    substeps: PositiveInt = 4


class ControllersConfig(_Strict):
    """Parameters of the EL and NO controllers."""

    mu_EL: PositiveFloat = Field(description="Tikhonov parameter of the EL gains (eq. 10)")
    G: float | list[float] = Field(0.0, description="error dynamics: g (G = g I) or diag(G); 0 = dead-beat")
    mu_NO: PositiveFloat = Field(0.01, description="Levenberg-Marquardt parameter (eq. 15)")
    iterations: PositiveInt = Field(10, description="LM iterations per sample, p")
    time_budget: PositiveFloat | None = Field(None, description="wall time per sample for NO [s]")
    damping: Literal["adaptive", "fixed"] = Field(
        "adaptive", description="NO's LM damping: Marquardt's adaptive mu from mu_NO, or fixed mu_NO (the paper)")
    no_start: Literal["guarded", "el"] = Field(
        "guarded", description="NO's initial value at a sub-interval start: eq. (19) or u_hat, whichever has the "
                               "smaller predicted residual, or eq. (19) always (the paper)")


class PlanningConfig(_Strict):
    """Settings of the feedforward solver, see :class:`PlanningSettings`."""

    tolerance: PositiveFloat = 1e-10
    max_iterations: PositiveInt = 200
    random_starts: int = Field(6, ge=0)
    seed: int = 0
    start_scale: PositiveFloat | None = None
    continuation_stages: PositiveInt = 6
    stall_window: PositiveInt = Field(25, description="iterations over which a stalled attempt is detected")
    stall_decrease: float = Field(1e-3, ge=0, lt=1, description="least relative residual decrease in that "
                                  "window; 0 never stops an attempt as stalled")

    def settings(self) -> PlanningSettings:
        return PlanningSettings(self.tolerance, self.max_iterations, self.random_starts, self.seed,
                                self.start_scale, self.continuation_stages, stall_window=self.stall_window,
                                stall_decrease=self.stall_decrease)


# -- perturbations and reference -------------------------------------------------
PerLink = float | list[float]


class ParameterChange(_Strict):
    """Per-parameter factors (``scale``) or additions (``offset``); a number applies to every link."""

    mass: PerLink | None = None
    inertia: PerLink | None = None
    length: PerLink | None = None
    com: PerLink | None = None
    viscous: PerLink | None = None
    dry: PerLink | None = None


class PlantConfig(_Strict):
    """How the plant differs from the controller's model."""

    scale: ParameterChange = ParameterChange()
    offset: ParameterChange = ParameterChange()
    substeps: PositiveInt = Field(16, description="RK4 steps of the plant per T_S")


class NoiseConfig(_Strict):
    """Gaussian measurement noise (standard deviations)."""

    position: NonNegativeFloat = Field(0.0, description="[deg]")
    velocity: NonNegativeFloat = Field(0.0, description="[deg/s]")


class PerturbationsConfig(_Strict):
    """Initial errors, plant mismatch, measurement noise and input limits."""

    initial_error: list[float] | None = Field(None, description="position errors at t = 0 [deg]")
    initial_velocity_error: list[float] | None = Field(None, description="[deg/s]")
    plant: PlantConfig = PlantConfig()
    noise: NoiseConfig = NoiseConfig()
    input_limit: PositiveFloat | None = None
    seed: int = 0


class SimulationConfig(_Strict):
    """Which controllers ``underact simulate`` runs, and when a run counts as diverged."""

    controllers: list[ControllerName] = Field(default_factory=lambda: ["ff", "el", "no"], min_length=1)
    divergence_bound: PositiveFloat = Field(180.0, description="position error beyond which a run diverged [deg]")


class ReferenceConfig(_Strict):
    """The paper's reported results, shown beside ours."""

    source: str
    final_errors: dict[ControllerName, list[float]] = Field(description="final error per joint [deg]")


class ExperimentConfig(_Strict):
    """One experiment: robot, motion, timing, controllers and perturbations."""

    name: str
    description: str = ""
    robot: RobotConfig
    motion: MotionConfig
    timing: TimingConfig
    controllers: ControllersConfig
    planning: PlanningConfig = PlanningConfig()
    perturbations: PerturbationsConfig = PerturbationsConfig()
    simulation: SimulationConfig = SimulationConfig()
    reference: ReferenceConfig | None = None

    @model_validator(mode="after")
    def _dimensions(self) -> ExperimentConfig:
        n = self.robot.n
        per_joint = {"motion.start": self.motion.start, "motion.goal": self.motion.goal,
                     "perturbations.initial_error": self.perturbations.initial_error,
                     "perturbations.initial_velocity_error": self.perturbations.initial_velocity_error}
        if self.reference:
            per_joint.update({f"reference.final_errors.{k}": v for k, v in self.reference.final_errors.items()})
        for key, values in per_joint.items():
            if values is not None and len(values) != n:
                raise ValueError(f"{key}: has {len(values)} values, the robot has {n} joints")
        if isinstance(self.controllers.G, list) and len(self.controllers.G) != 2 * n:
            raise ValueError(f"controllers.G: has {len(self.controllers.G)} values, the state has {2 * n}")
        if isinstance(self.robot, PlanarArmConfig):
            for part in ("scale", "offset"):
                change = getattr(self.perturbations.plant, part)
                for name, value in change.model_dump(exclude_none=True).items():
                    if isinstance(value, list) and len(value) != n:
                        raise ValueError(f"perturbations.plant.{part}.{name}: has {len(value)} values, "
                                         f"the robot has {n} links")
        return self

    # -- derived objects --------------------------------------------------------
    def build_robot(self) -> Robot:
        """The controller's model."""
        return self.robot.build()

    def build_timing(self) -> Timing:
        t = self.timing
        return Timing(t.T, t.m, t.a, t.m_S, t.substeps)

    def to_si(self, values: list[float] | float) -> np.ndarray:
        """Per-joint values from config units (deg, m; deg/s, m/s) to SI (rad, m; rad/s, m/s)."""
        angle = self.build_robot().coordinate_is_angle
        v = np.broadcast_to(np.asarray(values, dtype=float), angle.shape)
        return np.where(angle, np.deg2rad(v), v)

    def from_si(self, values: np.ndarray) -> np.ndarray:
        """Per-joint values from SI (rad, m) to config units (deg, m); the inverse of :meth:`to_si`."""
        angle = self.build_robot().coordinate_is_angle
        return np.where(angle, np.degrees(values), values)

    @property
    def q_start(self) -> np.ndarray:
        return self.to_si(self.motion.start)

    @property
    def q_goal(self) -> np.ndarray:
        return self.to_si(self.motion.goal)


# -- loading ---------------------------------------------------------------------
class _Loader(yaml.SafeLoader):
    """Safe YAML loader with YAML 1.2 booleans: only true/false, so that the
    controller key ``no:`` stays a string (YAML 1.1 reads it as False)."""


_Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))


def _load_yaml(text: str) -> Any:
    return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)


def _parse_value(text: str) -> Any:
    try:
        return _load_yaml(text)
    except yaml.YAMLError:
        return text


def apply_override(data: dict, assignment: str, source: str) -> None:
    """Apply one ``dotted.path=value`` override to the raw config mapping, in place.

    List items are addressed by index (``robot.links.1.mass=1.2``). Missing
    mapping keys are created (validation then rejects unknown ones); list
    indices must exist. The value is parsed as YAML (``1e-4``, ``[0, -20]``).
    """
    if "=" not in assignment:
        raise ConfigError(f"{source}: override {assignment!r}: expected KEY=VALUE")
    path, text = assignment.split("=", 1)
    keys = path.strip().split(".")
    if not all(keys):
        raise ConfigError(f"{source}: override {assignment!r}: empty key in {path!r}")
    node: Any = data
    for depth, key in enumerate(keys):
        where = ".".join(keys[:depth + 1])
        last = depth == len(keys) - 1
        if isinstance(node, list):
            if not key.lstrip("-").isdigit() or not -len(node) <= int(key) < len(node):
                raise ConfigError(f"{source}: override {where}: no such item "
                                  f"({'.'.join(keys[:depth]) or 'top level'} has {len(node)} items)")
            if last:
                node[int(key)] = _parse_value(text)
            else:
                node = node[int(key)]
        elif isinstance(node, dict):
            if last:
                node[key] = _parse_value(text)
            else:
                node = node.setdefault(key, {})
        else:
            raise ConfigError(f"{source}: override {where}: {'.'.join(keys[:depth])} is a value, not a mapping")


def _format_validation_error(source: str, err: ValidationError) -> str:
    first = err.errors()[0]
    loc = [str(p) for p in first["loc"] if p not in ("planar_arm", "cart_pole")]
    msg = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    elif "input" in first and first["type"] not in ("missing",) and not isinstance(first["input"], dict):
        msg = f"{msg} (got {first['input']!r})"
    more = f" (+{len(err.errors()) - 1} more)" if len(err.errors()) > 1 else ""
    return f"{source}: {'.'.join(loc) + ': ' if loc else ''}{msg}{more}"


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping; errors name the file (and line)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc.__class__.__name__})") from None
    try:
        data = _load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: {where}invalid YAML: {problem}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data


def validate_config(data: dict, source: str) -> ExperimentConfig:
    """Validate a raw mapping; ``source`` names it in errors."""
    try:
        return ExperimentConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_validation_error(source, err)) from None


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
    for assignment in overrides:
        apply_override(data, assignment, str(path))
    return validate_config(data, str(path))


def config_to_yaml(config: ExperimentConfig) -> str:
    """The resolved config (defaults filled in) as YAML text."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
