"""underact: discrete-time control of underactuated manipulators.

The Python API in a few lines::

    import underact_cli as ua

    config = ua.load_config("configs/paper_vi_b_2link.yaml")
    robot = config.build_robot()             # PlanarArm / CartPole
    plan = ua.plan(config)                   # feedforward, ideal trajectory, EL gains
    plan.u_hat, plan.x_hat, plan.gains[0].R  # numpy arrays
    result = ua.run_experiment(config, plan) # FF, EL, NO on the perturbed plant
    result.runs["no"].final_error            # q(mT) - q_hat(mT) [rad]

The core library (``underact_cli.core``) does no I/O; ``config``, ``storage``
and ``cli`` are the shell around it.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .config import ExperimentConfig, load_config  # noqa: E402
from .core.discretization import DiscreteModel  # noqa: E402
from .core.models import CartPole, Link, PlanarArm  # noqa: E402
from .core.offline import MotionPlan, plan_motion  # noqa: E402
from .core.simulation import RunResult, simulate  # noqa: E402
from .core.timing import Timing  # noqa: E402
from .experiment import ExperimentResult, plan, run_experiment  # noqa: E402

__all__ = ["CartPole", "DiscreteModel", "ExperimentConfig", "ExperimentResult", "Link", "MotionPlan",
           "PlanarArm", "RunResult", "Timing", "load_config", "plan", "plan_motion", "run_experiment",
           "simulate", "__version__"]
