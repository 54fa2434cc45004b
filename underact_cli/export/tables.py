"""What an exported controller consists of: the motion's tables, the model and NO's settings (no I/O).

:func:`controller_tables` gathers them from a stored motion; :mod:`.c_code` and
:mod:`.json_tables` write them out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.controllers import DAMPING_FACTOR, NO_TOLERANCE
from ..core.discretization import DiscreteModel, ModelArguments
from ..errors import ResultFileError
from ..robots import KINDS, RobotKind
from ..storage import ResultData

Array = NDArray[np.float64]


@dataclass(frozen=True)
class NOExport:
    """NO's settings as the C controller runs them (``controllers.no``, section V).

    Attributes
    ----------
    mu : float
        ``mu_NO``, the damping of each sample's first LM step.
    iterations : int
        Iteration budget ``p`` per sample.
    adaptive : bool
        Marquardt's adaptive damping (True) or the fixed ``mu_NO`` (False).
    guarded : bool
        Start a sub-interval from eq. (19) or ``u_hat``, whichever is closer.
    tolerance : float
        Residual at which a sample's iterations stop early.
    factor : float
        Factor of the adaptive damping.
    time_budget : float or None
        The config's wall-time budget per sample [s]; not part of the export (its clock is the target's).
    """

    mu: float
    iterations: int
    adaptive: bool
    guarded: bool
    tolerance: float
    factor: float
    time_budget: float | None


@dataclass(frozen=True)
class ControllerTables:
    """Everything the exported FF, EL and NO controllers compute from, in SI units.

    Attributes
    ----------
    name : str
        The experiment's name.
    provenance : str
        One line: what was exported from which file by which underact.
    robot : dict
        The config's ``robot`` section.
    model : ModelArguments
        The controller's model as the kernels take it.
    param_names : list of str
        What each entry of ``model.params`` is.
    substeps : int
        RK4 steps per controller sample.
    h : float
        RK4 step ``T_S / substeps`` [s].
    timing : dict
        ``T`` [s], ``m``, ``a``, ``m_S``, ``T_S`` [s], ``n_samples``, ``n_sub_intervals``.
    u : ndarray, shape (N, n_u)
        The feedforward at every controller sample.
    x_hat : ndarray, shape (N + 1, 2n)
        The ideal states.
    R : ndarray, shape (a m, m_S n_u, 2n)
        The tracking gains ``R_j``.
    lower, upper : ndarray, shape (n_u,)
        Input limits (infinite where there is none).
    no : NOExport
        NO's settings.
    """

    name: str
    provenance: str
    robot: dict[str, Any]
    model: ModelArguments
    param_names: list[str]
    substeps: int
    h: float
    timing: dict[str, Any]
    u: Array
    x_hat: Array
    R: Array
    lower: Array
    upper: Array
    no: NOExport

    @property
    def kind(self) -> RobotKind:
        """The robot's kind (:mod:`underact_cli.robots`)."""
        return KINDS[str(self.robot["kind"])]

    @property
    def input_mode(self) -> str:
        """``torque`` or ``acceleration``."""
        return str(self.robot["input"])

    @property
    def input_units(self) -> str:
        """What the input ``u`` is, in words with its unit."""
        return self.kind.inputs[self.input_mode].description


def controller_tables(motion: ResultData, source: str, provenance: str) -> ControllerTables:
    """The tables, model and settings of a stored motion's controllers.

    Parameters
    ----------
    motion : ResultData
        A plan or simulation file (:func:`~underact_cli.storage.read_result`).
    source : str
        The file it came from (named in errors).
    provenance : str
        One line that the exported files carry.

    Returns
    -------
    ControllerTables

    Raises
    ------
    ResultFileError
        Where a table holds non-finite numbers.
    """
    config = motion.config
    for name, values in (("plan/u_samples", motion.u_samples), ("plan/x_hat", motion.x_hat), ("gains/R", motion.R)):
        if not np.all(np.isfinite(values)):
            raise ResultFileError(f"{source}: /{name} holds non-finite numbers; such a motion cannot be exported")
    t = config.run_timing()
    robot = config.build_robot()
    model = DiscreteModel(robot, t.T_S, t.substeps)
    no = config.controllers.no
    lower, upper = motion.feedforward.limits.bounds(robot.n_u)
    timing = {"T": t.T, "m": t.m, "a": t.a, "m_S": t.m_S, "T_S": t.T_S, "n_samples": t.n_samples,
              "n_sub_intervals": t.n_sub_intervals}
    return ControllerTables(config.name, provenance, config.robot.model_dump(mode="json"), model.model_arguments,
                            robot.kernel_param_names(), t.substeps, model.h, timing, motion.u_samples,
                            motion.x_hat, motion.R, lower, upper,
                            NOExport(no.mu, no.iterations, no.damping == "adaptive", no.start == "guarded",
                                     NO_TOLERANCE, DAMPING_FACTOR, no.time_budget))
