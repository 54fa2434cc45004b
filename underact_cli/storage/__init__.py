"""HDF5 result files: the one place that writes and reads every layout (``docs/hdf5_layout.md``).

- :mod:`.atomic`: output written atomically, a full disk one line;
- :mod:`.files`: what every file shares (format, layout version, kind, provenance, the shape checks);
- :mod:`.results`: plan and simulation files, one validated reader per use (the report's :class:`ResultData`,
  a reused feedforward's :class:`StoredPlan`, the export's :class:`StoredMotion`);
- :mod:`.sweeps`: sweep files (the report's :class:`SweepData`, ``--resume``'s records).

Every reader checks the layout it needs and names the file and what is missing.
"""

from .atomic import atomic_h5, atomic_path, check_output, write_durably
from .files import FORMAT, KINDS, LAYOUT_VERSION, open_result, result_kind, stored_yaml, write_provenance
from .results import (
                      ResultData,
                      StoredMotion,
                      StoredPlan,
                      read_motion,
                      read_plan_file,
                      read_result,
                      save_plan,
                      save_simulation,
                      write_plan,
                      write_plant,
                      write_run,
)
from .sweeps import SWEEP_SOLVER_STATISTICS, SweepData, SweepHeader, read_sweep, read_sweep_records, save_sweep

__all__ = ["FORMAT", "KINDS", "LAYOUT_VERSION", "SWEEP_SOLVER_STATISTICS", "ResultData", "StoredMotion", "StoredPlan",
           "SweepData", "SweepHeader", "atomic_h5", "atomic_path", "check_output", "open_result", "read_motion",
           "read_plan_file", "read_result", "read_sweep", "read_sweep_records", "result_kind", "save_plan",
           "save_simulation", "save_sweep", "stored_yaml", "write_durably", "write_plan", "write_plant",
           "write_provenance", "write_run"]
