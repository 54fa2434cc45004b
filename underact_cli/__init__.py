"""underact: discrete-time control of underactuated manipulators.

The config level, as the command line uses it::

    import underact_cli as ua

    config = ua.load_config("configs/paper_vi_b_2link.yaml", ["controllers.el.mu=0.05"])
    plan = ua.plan(config)                    # feedforward, ideal trajectory, EL gains
    result = ua.run_experiment(config, plan)  # FF, EL, NO on the perturbed plant
    result.runs["no"].final_error             # q(mT) - q_hat(mT) [rad]

A result file back in Python::

    sim = ua.load_result("results/paper_vi_b_2link_simulation.h5")   # config, plan, runs, plant
    points = ua.load_result("results/roc_vi_b_sweep.h5").to_records()  # one dict per sweep point

The object level, for your own robots and loops::

    arm = ua.PlanarArm((ua.Link(0.4, 2.0, 0.2, 0.027, active=True),
                        ua.Link(0.4, 1.0, 0.2, 0.013, active=False)), input_mode="acceleration")
    timing = ua.Timing(T=0.384, m=6, a=2, m_S=6)
    ff = ua.plan_feedforward(arm, timing, q_start, q_goal)            # min-norm u_hat
    plan = ua.MotionPlan.from_feedforward(arm, timing, ff, mu_EL=0.03)
    model = ua.DiscreteModel(arm, timing.T_S)                         # f, f^[m], A, S
    no = ua.ShrinkingHorizonNO(plan, model, mu=0.01, iterations=10)
    plant = ua.Plant(ua.DiscreteModel(arm, timing.T_S, 16), noise)
    run = ua.simulate(plan, no, plant, x0)

The core (``underact_cli.core``) does no I/O; ``config``, ``storage``,
``report``, ``figures``, ``sweep`` and ``cli`` are the shell around it. Every
error a user can cause is an :class:`UnderactError`.
"""

from __future__ import annotations

from .config.experiment import ExperimentConfig, load_config
from .core.controllers import Controller, ExtendedLinearization, Feedforward, InitialErrorEL, ShrinkingHorizonNO
from .core.discretization import DiscreteModel, LMResult
from .core.estimation import Estimated, EstimatorSettings, KalmanFilter
from .core.lab import DelayCompensated, Pulse, pulse_forces
from .core.models import CartPole, Link, PlanarArm
from .core.motion_plan import MotionPlan
from .core.planning import FeedforwardPlan, PlanningProgress, PlanningSettings, plan_feedforward
from .core.plant import Actuation, Plant, Sensing, make_noise, perturbed_robot
from .core.pseudoinverse import regularized_solve
from .core.simulation import RunResult, SolverSummary, simulate, solver_statistics
from .core.timing import Timing
from .errors import ConfigError, Interrupted, PlanningError, ResultFileError, RolloutError, UnderactError
from .runtime.benchmark_controller import BenchmarkController, benchmark_controller
from .runtime.experiment import ExperimentResult, plan, run_experiment
from .storage import ResultData, StoredPlant, SweepData, load_result
from .version import __version__

__all__ = [
    # config level
    "ExperimentConfig", "ExperimentResult", "load_config", "plan", "run_experiment",
    # the double-pendulum benchmark's controller interface
    "BenchmarkController", "benchmark_controller",
    # result files read back
    "ResultData", "StoredPlant", "SweepData", "load_result",
    # robots and their discrete map
    "CartPole", "Link", "PlanarArm", "DiscreteModel", "LMResult", "Timing",
    # offline: feedforward and gains
    "FeedforwardPlan", "MotionPlan", "PlanningProgress", "PlanningSettings", "plan_feedforward", "regularized_solve",
    # online: controllers, plant, closed loop
    "Controller", "ExtendedLinearization", "Feedforward", "InitialErrorEL", "ShrinkingHorizonNO",
    "Plant", "RunResult", "SolverSummary", "make_noise", "perturbed_robot", "simulate", "solver_statistics",
    # the lab between plant and controllers
    "Actuation", "DelayCompensated", "Pulse", "Sensing", "pulse_forces",
    # the state estimator
    "Estimated", "EstimatorSettings", "KalmanFilter",
    # errors
    "ConfigError", "Interrupted", "PlanningError", "ResultFileError", "RolloutError", "UnderactError",
    "__version__",
]
