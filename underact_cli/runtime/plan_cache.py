"""A folder of feedforward plans, shared by the processes that plan the same motions.

Where the environment variable ``UNDERACT_PLAN_CACHE`` names a folder, :func:`cached_feedforward` takes a
motion's feedforward from it, or plans it and leaves it there: every process that plans a motion of the
same robot, timing, goal and planning settings (:func:`~underact_cli.runtime.experiment.motion_key`) and the same
underact version plans it once. Processes that need the same plan at the same time wait for the first
(a lock per motion), and a plan is written to a temporary name and renamed, so no reader sees half of it.
The test suite sets it for its run; a user may set it for a series of runs of one installation.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import pickle
from collections.abc import Callable, Iterator
from pathlib import Path

from ..core.planning import FeedforwardPlan
from ..version import __version__

#: The environment variable that names the cache's folder (unset or empty: no cache).
ENVIRONMENT = "UNDERACT_PLAN_CACHE"


def cache_folder() -> Path | None:
    """The cache's folder, from :data:`ENVIRONMENT`; None where it is not set."""
    folder = os.environ.get(ENVIRONMENT, "")
    return Path(folder) if folder else None


def cached_feedforward(key: str, make: Callable[[], FeedforwardPlan]) -> FeedforwardPlan:
    """The feedforward of the motion ``key`` from the cache, else ``make()``'s, stored for the next process.

    Parameters
    ----------
    key : str
        The motion's identity (:func:`~underact_cli.runtime.experiment.motion_key`).
    make : callable
        Plans the motion.

    Returns
    -------
    FeedforwardPlan
    """
    folder = cache_folder()
    if folder is None:
        return make()
    folder.mkdir(parents=True, exist_ok=True)
    name = hashlib.sha256(f"{__version__}\n{key}".encode()).hexdigest()[:32]
    path = folder / f"{name}.pickle"
    with _locked(folder / f"{name}.lock"):
        if path.exists():
            with path.open("rb") as f:
                return pickle.load(f)  # noqa: S301 (written by this installation into the user's own folder)
        feedforward = make()
        temporary = path.with_suffix(f".{os.getpid()}.tmp")
        with temporary.open("wb") as f:
            pickle.dump(feedforward, f)
        temporary.replace(path)
        return feedforward


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive lock on ``path`` while the block runs (released by the system if the process dies)."""
    with path.open("a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
