"""Any result file back in Python: :func:`load_result`."""

from __future__ import annotations

from pathlib import Path

from .files import result_kind
from .results import ResultData, read_result
from .sweeps import SweepData, read_sweep


def load_result(path: str | Path) -> ResultData | SweepData:
    """A result file of ``underact plan``, ``simulate`` or ``sweep``, read and checked.

    Parameters
    ----------
    path : str or Path
        The HDF5 file.

    Returns
    -------
    ResultData or SweepData
        A plan or simulation file: its config, plan, gains, runs (each a :class:`~underact_cli.RunResult` with
        its states, measurements, inputs, final errors [rad; m] and solver statistics) and the plant they
        shared (:class:`~.results.StoredPlant`). A sweep file: its points (:meth:`SweepData.to_records`, final
        errors [deg; m]), per controller arrays and the base config.

    Raises
    ------
    ResultFileError
        One line naming the file and what is wrong with it.

    Examples
    --------
    >>> import underact_cli as ua
    >>> sim = ua.load_result("results/paper_vi_b_2link_simulation.h5")  # doctest: +SKIP
    >>> sim.runs["no"].final_error  # doctest: +SKIP
    """
    return read_sweep(path) if result_kind(path) == "sweep" else read_result(path)
