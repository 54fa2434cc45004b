"""HDF5 result files: the one place that writes and reads every layout (``docs/hdf5_layout.md``).

- :mod:`.atomic`: output written atomically, a full disk one line;
- :mod:`.lock`: one writer per output, the leftovers of a killed writer removed;
- :mod:`.files`: what every file shares (format, layout version, kind, provenance, the shape checks);
- :mod:`.results`: plan and simulation files and their one reader (:class:`ResultData`);
- :mod:`.sweeps`: sweep files, their points' records (:class:`PointRecord`) and their one reader
  (:class:`SweepData`);
- :mod:`.load`: :func:`load_result`, any of them back in Python.

Each reader checks every shape the file's stored config implies and names the file and what is wrong.
"""

from .atomic import atomic_h5, atomic_path, check_output, write_durably
from .files import FORMAT, KINDS, LAYOUT_VERSION, open_result, result_kind, stored_yaml, write_provenance
from .load import load_result
from .lock import holder, output_lock, remove_leftovers
from .results import (
           ResultData,
           StoredPlant,
           read_result,
           save_plan,
           save_simulation,
           write_plan,
           write_plant,
           write_run,
)
from .sweeps import (
           SWEEP_SOLVER_STATISTICS,
           ControllerOutcome,
           PointRecord,
           SweepData,
           SweepHeader,
           read_sweep,
           save_sweep,
)

__all__ = ["FORMAT", "KINDS", "LAYOUT_VERSION", "SWEEP_SOLVER_STATISTICS", "ControllerOutcome", "PointRecord",
           "ResultData", "SweepData", "SweepHeader", "atomic_h5", "atomic_path", "check_output", "open_result",
           "read_result", "read_sweep", "result_kind", "save_plan", "save_simulation", "save_sweep", "stored_yaml",
           "write_durably", "write_plan", "write_plant", "write_provenance", "write_run", "holder", "output_lock",
           "remove_leftovers", "load_result", "StoredPlant"]
