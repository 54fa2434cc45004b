"""The library's errors, all under :class:`UnderactError`; the command line reports them as one line.

:class:`PlanningError` and :class:`RolloutError` come from the core, which
knows no file; the errors defined here name the file and the key.
"""

from __future__ import annotations

from .core.errors import PlanningError, RolloutError, UnderactError

__all__ = ["ConfigError", "IdentificationError", "Interrupted", "PlanningError", "RecordingError", "ResultFileError",
           "RolloutError", "UnderactError", "WorkerDied"]


class ConfigError(UnderactError):
    """A configuration file, sweep file or override is malformed or invalid."""


class ResultFileError(UnderactError):
    """A result file is missing, not underact's, of another layout, or lacks a dataset."""


class RecordingError(UnderactError):
    """A robot's recording is missing, unreadable, or lacks what identification needs (a column, finite values,
    time running forwards, enough samples)."""


class IdentificationError(UnderactError):
    """Recordings cannot give the parameters asked for: an unknown parameter to hold, a base parameter they do
    not excite, a fit that is not a physical arm."""


class OutputError(UnderactError):
    """An output cannot be written where it was asked for (a directory, no permission, a full disk)."""


class Interrupted(UnderactError):
    """The user stopped a run (Ctrl-C); the message says what was kept."""

    exit_code = 130


class WorkerDied(UnderactError):
    """A worker process of a sweep died (killed by a signal, as the OOM killer does) twice on the same point."""
