"""underact: discrete-time control of underactuated manipulators.

The Python API in a few lines::

    import underact_cli as ua

    config = ua.load_config("configs/paper_vi_b_2link.yaml")
    robot = config.build_robot()             # PlanarArm / CartPole
    plan = ua.plan(config)                   # feedforward, ideal trajectory, EL gains
    plan.u_hat, plan.x_hat, plan.gains[0].R  # numpy arrays

The core library (``underact_cli.core``) does no I/O; ``config``, ``storage``
and ``cli`` are the shell around it.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .config import ExperimentConfig, load_config  # noqa: E402
from .core.discretization import DiscreteModel  # noqa: E402
from .core.models import CartPole, Link, PlanarArm  # noqa: E402
from .core.offline import MotionPlan, plan_motion  # noqa: E402
from .core.timing import Timing  # noqa: E402


def plan(config: ExperimentConfig) -> MotionPlan:
    """Plan the experiment's motion: feedforward, ideal trajectory and EL gains."""
    c = config.controllers
    return plan_motion(config.build_robot(), config.build_timing(), config.q_start, config.q_goal,
                       c.mu_EL, c.G, config.planning.settings())


__all__ = ["CartPole", "DiscreteModel", "ExperimentConfig", "Link", "MotionPlan", "PlanarArm", "Timing",
           "load_config", "plan", "plan_motion", "__version__"]
