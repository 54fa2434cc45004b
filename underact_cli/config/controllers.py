"""The controllers that a config can select: one entry each.

An entry names the controller (in configs, result files and tables), gives
its config section ``controllers.<name>`` (if it has settings), builds it, and
says how its trajectories are drawn. The config schema
(:mod:`underact_cli.config.experiment`), the factory
(:func:`underact_cli.runtime.experiment.make_controller`), the figure styles and the
order of the report's tables all derive from :data:`CONTROLLERS`, so adding a
controller is one entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Annotated, Any, Literal

from pydantic import (
    BeforeValidator,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    WithJsonSchema,
)

from ..core.controllers import Controller, ExtendedLinearization, Feedforward, InitialErrorEL, ShrinkingHorizonNO
from ..core.discretization import DiscreteModel
from ..core.motion_plan import MotionPlan
from ..schema import Strict, TypeWords
from .yaml_input import did_you_mean


class ELSettings(Strict):
    """``controllers.el``: the extended-linearisation gains (section IV), also used by ``el_initial`` and
    by NO's initial value (eq. 19)."""

    mu: PositiveFloat = Field(description="mu_EL, the Tikhonov parameter of the gains (eq. 10)")
    G: float | list[float] = Field(0.0, description="error dynamics (eq. 6): g (G = g I) or diag(G); 0 = dead-beat")
    assumed_delay: NonNegativeFloat = Field(0.0, description="the measurement delay the controller assumes [s], "
                                            "its own setting (never the plant's): each measurement predicted "
                                            "forward over it with the model and the inputs sent; 0: none")


class NOSettings(Strict):
    """``controllers.no``: the nonlinear online optimisation on shrinking horizons (section V)."""

    mu: PositiveFloat = Field(0.01, description="mu_NO, the Levenberg-Marquardt parameter (eq. 15)")
    iterations: PositiveInt = Field(10, description="LM iterations per sample, p")
    time_budget: PositiveFloat | None = Field(None, description="wall time per sample [s]")
    damping: Literal["adaptive", "fixed"] = Field(
        "adaptive", description="LM damping: Marquardt's adaptive mu from mu_NO, or fixed mu_NO (the paper)")
    start: Literal["guarded", "el"] = Field(
        "guarded", description="initial value at a sub-interval start: eq. (19) or u_hat, whichever has the "
                               "smaller predicted residual, or eq. (19) always (the paper)")
    assumed_delay: NonNegativeFloat = Field(0.0, description="the measurement delay the controller assumes [s], "
                                            "its own setting (never the plant's): each measurement predicted "
                                            "forward over it with the model and the inputs sent; 0: none")


class NMPCSettings(Strict):
    """``controllers.nmpc``: tracking nonlinear MPC with CasADi, the peer of NO (needs the casadi extra)."""

    horizon: PositiveInt = Field(24, description="prediction horizon H [controller samples]")
    scheme: Literal["ipopt", "rti"] = Field("ipopt", description="ipopt: IPOPT to convergence each sample; "
                                            "rti: one Gauss-Newton SQP step (the real-time iteration)")
    iterations: PositiveInt = Field(20, description="IPOPT's iteration cap per sample (ipopt); the SQP steps of "
                                                    "the first solve (rti)")
    q_position: PositiveFloat = Field(1e4, description="weight per position error [1/rad^2]")
    q_velocity: PositiveFloat = Field(10.0, description="weight per velocity error [s^2/rad^2]")
    r: PositiveFloat = Field(1e-2, description="weight per deviation of the input from u_hat")
    terminal: PositiveFloat = Field(100.0, description="factor on the state weights at the horizon's end")


class LQRSettings(Strict):
    """``controllers.lqr``: the discrete LQR about the goal, on the model's exact A, B at T_S."""

    q_position: PositiveFloat = Field(100.0, description="weight per position deviation in Q [1/rad^2]")
    q_velocity: PositiveFloat = Field(1.0, description="weight per velocity deviation in Q [s^2/rad^2]")
    r: PositiveFloat = Field(1.0, description="weight per input deviation in R [1/(N m)^2; (s^2/rad)^2]")
    catch_angle: NonNegativeFloat = Field(0.0, description="as a holder (no+lqr), it takes over before the "
                                          "motion's end at the first sample within this of the goal on every "
                                          "joint [deg, m] (and catch_velocity); 0: at the motion's end")
    catch_velocity: PositiveFloat = Field(60.0, description="the velocity deviation the catch allows "
                                                            "[deg/s, m/s]")
    catch_lead: NonNegativeFloat = Field(0.5, description="the earliest the catch may take over, before the "
                                                          "motion's end [s]")


#: Okabe and Ito's colours, told apart by readers with any common colour-vision deficiency.
OKABE_ITO = {"orange": "#E69F00", "sky blue": "#56B4E9", "bluish green": "#009E73", "yellow": "#F0E442",
             "blue": "#0072B2", "vermillion": "#D55E00", "reddish purple": "#CC79A7", "black": "#000000"}


@dataclass(frozen=True)
class Style:
    """How a trajectory is drawn (after the paper's figures)."""

    linestyle: Any
    marker: str
    color: str


@dataclass(frozen=True)
class StatisticsPanel:
    """One panel of an online controller's per-sample figure (``<name>_statistics``): some of its statistics
    over the controller samples.

    Attributes
    ----------
    title, ylabel : str
        The panel's title and y label.
    series : tuple of (str, str, bool)
        Each line: the statistic, its label, and whether it is drawn in the desired trajectory's style (a
        reference, such as the residual before the iterations) rather than the controller's.
    log_y : bool
        A logarithmic y axis.
    scale : float
        Factor on the stored values (1e3: s to ms).
    deadline : bool
        The sample time ``T_S`` marked (in the panel's unit, ms).
    step : bool
        Drawn as steps (a count per sample).
    """

    title: str
    ylabel: str
    series: tuple[tuple[str, str, bool], ...]
    log_y: bool = False
    scale: float = 1.0
    deadline: bool = False
    step: bool = False


#: The panel every online controller has: its compute time per sample against the deadline ``T_S``.
COMPUTE_TIME_PANEL = StatisticsPanel("compute time per sample (the deadline is T_S)", "time [ms]",
                                     (("compute_time", "compute time", False),), log_y=True, scale=1e3, deadline=True)


@dataclass(frozen=True)
class ControllerEntry:
    """One controller.

    Attributes
    ----------
    name : str
        Its name in configs, result files and tables.
    title : str
        What it is, in a few words.
    build : callable
        ``build(plan, model, settings) -> Controller``: a fresh controller for
        one run, given the motion plan, the controller's model at ``T_S`` and
        its settings section (None for a controller without one).
    style : Style
        Its line in the figures.
    settings : type or None
        The pydantic model of its section ``controllers.<name>``.
    online : bool
        Whether it optimises online and records per-sample solver statistics
        (at least ``iterations``, ``compute_time``, ``residual_after``).
    iterations : str
        What its ``iterations`` statistic counts, for the tables.
    panels : tuple of StatisticsPanel
        Its per-sample figure, for an online controller: the statistics it records, as drawn
        (:data:`COMPUTE_TIME_PANEL` last).
    columns : tuple of str
        The fields of its run's :class:`~underact_cli.core.simulation.SolverSummary` that the sweep's
        point tables show (``underact report SWEEP --points``), for an online controller.
    """

    name: str
    title: str
    build: Callable[[MotionPlan, DiscreteModel, Any], Controller]
    style: Style
    settings: type[Strict] | None = None
    online: bool = False
    iterations: str = "LM steps"
    panels: tuple[StatisticsPanel, ...] = ()
    columns: tuple[str, ...] = ()

    @property
    def settings_required(self) -> bool:
        """Whether a config must give the section (it has a key without a default)."""
        if self.settings is None:
            return False
        try:
            self.settings()
        except ValidationError:
            return True
        return False


def _no(plan: MotionPlan, model: DiscreteModel, s: NOSettings) -> Controller:
    return ShrinkingHorizonNO(plan, model, s.mu, s.iterations, s.time_budget, adaptive=s.damping == "adaptive",
                              guarded_start=s.start == "guarded")


def _lqr(plan: MotionPlan, model: DiscreteModel, s: LQRSettings) -> Controller:
    from ..core.lqr import LQR
    from ..errors import ConfigError

    try:
        return LQR(plan, model, s.q_position, s.q_velocity, s.r)
    except ValueError as exc:
        raise ConfigError(f"simulation.controllers: lqr: {exc}") from None


def _nmpc(plan: MotionPlan, model: DiscreteModel, s: NMPCSettings) -> Controller:
    from ..peers.nmpc import TrackingNMPC

    return TrackingNMPC(plan, model, s.horizon, s.scheme, s.iterations, s.q_position, s.q_velocity, s.r,
                        s.terminal)


#: The summary statistics (of :class:`~underact_cli.core.simulation.SolverSummary`) of an online
#: controller's run in the sweep's point tables.
ONLINE_COLUMNS = ("iterations_median", "compute_median_ms", "compute_max_ms", "deadline_misses")

#: The controllers that can take a run over after another tracked the motion (``no+lqr``): they start from the
#: measurement alone, nothing of the samples before.
HOLDERS = ("el", "lqr")


def parts(name: str) -> tuple[str, str | None]:
    """A run's controller name as the one that tracks the motion and the one that holds the goal after it
    (``no+lqr``: ``("no", "lqr")``; ``no``: ``("no", None)``)."""
    first, plus, holder = name.partition("+")
    return first, holder if plus else None


class _Registry(dict[str, ControllerEntry]):
    """The entries by name; a name ``FIRST+HOLDER`` (``no+lqr``) of two of them is one too: the first's entry,
    drawn in the holder's colour, whose statistics are the first's."""

    def __missing__(self, name: str) -> ControllerEntry:
        first, holder = parts(name)
        if holder is None or not dict.__contains__(self, first) or holder not in HOLDERS:
            raise KeyError(name)
        entry, holds = self[first], self[holder]
        return replace(entry, name=name, title=f"{entry.title}; then {holder} holds the goal",
                       style=replace(entry.style, color=holds.style.color), settings=None)

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        first, holder = parts(name)
        return dict.__contains__(self, name) or (holder in HOLDERS and dict.__contains__(self, first))


#: Every controller, in the paper's order (the order of the tables).
CONTROLLERS: dict[str, ControllerEntry] = _Registry({e.name: e for e in (
    ControllerEntry("ff", "feedforward u_hat, open loop", lambda plan, model, s: Feedforward(plan),
                    Style("-.", "D", OKABE_ITO["vermillion"])),
    ControllerEntry("el", "extended-linearisation tracking controller (section IV-A)",
                    lambda plan, model, s: ExtendedLinearization(plan), Style(":", "v", OKABE_ITO["blue"]), ELSettings),
    ControllerEntry("el_initial", "one-shot initial-error controller (eq. 4-9)",
                    lambda plan, model, s: InitialErrorEL(plan),
                    Style((0, (5, 2, 1, 2)), "^", OKABE_ITO["reddish purple"])),
    ControllerEntry("no", "nonlinear online optimisation on shrinking horizons (section V)", _no,
                    Style("--", "s", OKABE_ITO["bluish green"]), NOSettings, online=True, panels=(
                        StatisticsPanel("LM steps per sample", "steps", (("iterations", "steps", False),), step=True),
                        StatisticsPanel("residual of eq. (20)", "||e|| (rad, rad/s)",
                                        (("residual_before", "before", True), ("residual_after", "after", False)),
                                        log_y=True),
                        COMPUTE_TIME_PANEL), columns=ONLINE_COLUMNS),
    ControllerEntry("nmpc", "tracking nonlinear MPC (CasADi: IPOPT or real-time iteration), the peer",
                    _nmpc, Style((0, (1, 1)), "o", OKABE_ITO["orange"]), NMPCSettings, online=True,
                    iterations="solver iterations", panels=(
                        StatisticsPanel("solver iterations per sample", "iterations",
                                        (("iterations", "iterations", False),), step=True),
                        StatisticsPanel("state error at the horizon's end", "||x_H - x_hat|| (rad, rad/s)",
                                        (("residual_after", "after", False),), log_y=True),
                        StatisticsPanel("solver status (0 solved, 1 at the iteration cap, 2 failed)", "status",
                                        (("status", "status", False),), step=True),
                        COMPUTE_TIME_PANEL), columns=ONLINE_COLUMNS),
    ControllerEntry("lqr", "discrete LQR about the goal (exact A, B at T_S), the classical baseline", _lqr,
                    Style((0, (3, 1, 1, 1, 1, 1)), "x", OKABE_ITO["sky blue"]), LQRSettings),
)})

#: The controllers' names, in the paper's order.
CONTROLLER_NAMES: tuple[str, ...] = tuple(CONTROLLERS)



def check_name(name: Any) -> str:
    """A controller name of a config, a sweep or the command line, in lower case: one of the registry's, or
    ``FIRST+HOLDER`` with a holder of :data:`HOLDERS`.

    Raises
    ------
    ValueError
        Naming the part that is not a controller, or that cannot hold.
    """
    if not isinstance(name, str):
        raise ValueError(f"a controller name is text, not {name!r}")
    name = name.strip().lower()
    first, holder = parts(name)
    if first not in CONTROLLER_NAMES:
        known = ", ".join(repr(c) for c in CONTROLLER_NAMES[:-1])
        raise ValueError(f"Input should be {known} or {CONTROLLER_NAMES[-1]!r}, or one of them then a holder: "
                         f"'no+lqr'{did_you_mean(first, CONTROLLER_NAMES)}")
    _check_holder(name, holder)
    return name


def check_names_option(text: str) -> list[str]:
    """The controllers of a comma-separated list (``--controllers el,no+lqr``), each checked as
    :func:`check_name` does.

    Raises
    ------
    ValueError
        Naming the first unknown controller (and the nearest known one).
    """
    names = [name.strip().lower() for name in text.split(",")]
    for name in names:
        first, holder = parts(name)
        if first not in CONTROLLER_NAMES:
            raise ValueError(f"unknown controller {first!r}{did_you_mean(first, CONTROLLER_NAMES)}; expected a "
                             f"comma-separated list of {', '.join(CONTROLLER_NAMES)} (each may be followed by a "
                             f"holder: no+lqr)")
        _check_holder(name, holder)
    return names


def _check_holder(name: str, holder: str | None) -> None:
    if holder is not None and holder not in HOLDERS:
        raise ValueError(f"{name}: {holder!r} cannot hold the goal after another controller "
                         f"(it starts from its own samples before); the controllers that can: {', '.join(HOLDERS)}")


#: The type of a controller name in configs and sweep files, in any case (``NO`` as the pages write it), a
#: controller of the registry or ``FIRST+HOLDER`` (``no+lqr``).
ControllerName = Annotated[str, BeforeValidator(check_name), WithJsonSchema({
    "type": "string", "pattern": f"^({'|'.join(CONTROLLER_NAMES)})(\\+({'|'.join(HOLDERS)}))?$",
    "description": f"one of {', '.join(CONTROLLER_NAMES)}, or one of them then a holder ({', '.join(HOLDERS)}): "
                   "no+lqr"}), TypeWords(f"{' | '.join(CONTROLLER_NAMES)}, each alone or + {' | '.join(HOLDERS)}")]

#: The style of the ideal (desired) trajectory in the figures.
DESIRED_STYLE = Style("-", "o", "black")


def paper_order(names: Any) -> list[str]:
    """Controller names sorted in the registry's order, a held run after its first's own (unknown names last, as
    given)."""
    names = list(names)

    def place(c: str) -> tuple[int, bool, int]:  # a run held by another after its first's own
        first, holder = parts(c)
        known = first in CONTROLLER_NAMES and (holder is None or c in CONTROLLERS)
        return (CONTROLLER_NAMES.index(first) if known else len(CONTROLLER_NAMES), holder is not None,
                names.index(c))

    return sorted(names, key=place)
