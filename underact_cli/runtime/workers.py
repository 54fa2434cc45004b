"""Worker processes that leave Ctrl-C to the main process.

Ctrl-C in a terminal signals the whole process group. Workers of a plain
``ProcessPoolExecutor`` then raise ``KeyboardInterrupt`` too, and an idle one
prints its traceback. The workers here ignore SIGINT; the main process gets
the ``KeyboardInterrupt`` and kills the workers at once instead of waiting
for their running tasks. SIGTERM is an interrupt too (:func:`interrupt`), and an
interrupt lost in a finalizer is raised again (:func:`reraise_lost_interrupts`).
"""

from __future__ import annotations

import multiprocessing.connection
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any


@contextmanager
def ignoring_sigint() -> Iterator[None]:
    """SIGINT ignored in this process for the block, and so in the processes started in it
    (a child inherits an ignored signal; Python then leaves it ignored). A no-op off the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _ignore_sigint_then(initializer: Callable[..., Any] | None, *initargs: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # the pool's way to stop a worker, not an interrupt here
    _die_with_parent()
    if initializer is not None:
        initializer(*initargs)


def _die_with_parent() -> None:
    """On Linux, have the kernel kill this worker when its parent dies (``PR_SET_PDEATHSIG``): a main
    process killed outright (SIGKILL) then leaves no idle worker behind. Elsewhere a no-op."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except OSError:
        pass


#: prctl option: the signal a process gets when its parent dies (linux/prctl.h).
_PR_SET_PDEATHSIG = 1


@contextmanager
def worker_pool(workers: int, initializer: Callable[..., Any] | None = None,
                initargs: tuple[Any, ...] = ()) -> Iterator[ProcessPoolExecutor]:
    """A process pool of ``workers`` processes whose workers ignore SIGINT.

    On leaving the block by an interrupt (``KeyboardInterrupt``, ``SystemExit``)
    the workers are killed and the pending tasks fail; by an error, the pending
    tasks are cancelled and the running ones finish (killing the workers of a
    pool that is still in use races with its manager thread); on a normal exit
    the pool shuts down as usual. Either way a worker that died meanwhile does
    not hold the shutdown up (:func:`_shutdown`).
    """
    pool = ProcessPoolExecutor(workers, initializer=_ignore_sigint_then, initargs=(initializer, *initargs))
    try:
        yield pool
    except Exception:
        _shutdown(pool, cancel_futures=True)
        raise
    except BaseException:
        _terminate(pool)
        raise
    _shutdown(pool, cancel_futures=False)


def _shutdown(pool: ProcessPoolExecutor, cancel_futures: bool) -> None:
    """Shut the pool down, its workers ending when their tasks are done; but once one of them has died
    (killed by a signal), the others are killed.

    A worker killed while it waits for a task dies holding the task queue's lock, and the other workers
    then wait for that lock for ever; a pool shutting down joins them without looking for the dead one
    (Python's ``ProcessPoolExecutor`` notices a dead worker only while tasks are pending). Killing the
    rest loses nothing: their tasks are done or, where the block ended by an error, cancelled.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())  # private, as in _terminate
    pool.shutdown(wait=False, cancel_futures=cancel_futures)
    alive = [p for p in processes if p.exitcode is None]
    while alive:
        if any(p.exitcode not in (None, 0) for p in processes):
            for process in alive:
                process.kill()
            break
        multiprocessing.connection.wait([p.sentinel for p in alive])
        alive = [p for p in alive if p.exitcode is None]
    pool.shutdown(wait=True)


def pool_map(pool: ProcessPoolExecutor) -> Callable[..., Iterator[Any]]:
    """A ``map`` over the pool's workers: every task submitted at once, the results yielded in order
    as they come; it cancels nothing when interrupted.

    ``Executor.map`` cancels its pending tasks when its caller is interrupted; a pool whose workers
    are then killed fails the same tasks from its manager thread, which before Python 3.12 raises
    ``InvalidStateError`` on a cancelled one and prints a traceback. Here the tasks are left to fail.
    """

    def mapped(fn: Callable[..., Any], items: Any) -> Iterator[Any]:
        futures = [pool.submit(fn, item) for item in items]
        return (future.result() for future in futures)

    return mapped


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the workers without waiting for their running tasks; the pending tasks fail with it.

    The workers are killed (SIGKILL, which they cannot handle or ignore): they hold nothing to clean up.
    They are killed before the pool shuts down, and the pending tasks are not cancelled: the pool's
    manager thread then fails every pending task as broken. Cancelling them as well races with it
    (before Python 3.12 it raises ``InvalidStateError`` on a cancelled task and prints a traceback).
    """
    kill_workers = getattr(pool, "kill_workers", None)  # Python >= 3.14
    if kill_workers is not None:
        kill_workers()
        return
    # before Python 3.14 the processes are only reachable privately, and only until shutdown
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.kill()
    pool.shutdown(wait=False)


def interrupt(signum: int, frame: Any) -> None:
    """A signal handler that makes the signal (SIGTERM) an interrupt, as Ctrl-C is."""
    raise KeyboardInterrupt


def reraise_lost_interrupts(unraisable: Any) -> None:
    """``sys.unraisablehook``: an interrupt that landed in a finalizer (a ``__del__``, a weakref callback),
    where Python can only print it and go on, is signalled again a moment later (from a thread: signalled
    here, it would land in this hook), to land in the code that runs next. The process pools' exit handler
    waking a pool thread whose pipe an interrupt has already closed (an ``OSError`` at interpreter shutdown,
    a race in Python 3.11's ``concurrent.futures`` that 3.12 guards) is dropped: the interrupt was reported.
    So is llvmlite's finalizer failing on an object that an interrupt cut half-way through its construction or
    its release (an ``AttributeError`` on ``_as_parameter_``, the pointer it never set or already deleted).
    Anything else is reported as Python does."""
    if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
        timer = threading.Timer(_REINTERRUPT_DELAY, os.kill, (os.getpid(), signal.SIGINT))
        timer.daemon = True  # never holds up the exit
        timer.start()
        return
    if any(_raised_in(unraisable, *race) for race in _FINALIZER_RACES):
        return
    sys.__unraisablehook__(unraisable)


#: Finalizers known to fail after an interrupt: (exception type, module, function).
_FINALIZER_RACES: tuple[tuple[type[BaseException], str, str], ...] = (
    (OSError, "concurrent.futures.process", "_python_exit"),
    (AttributeError, "llvmlite.binding.ffi", "detach"),
)


def _raised_in(unraisable: Any, exc_type: type[BaseException], module: str, function: str) -> bool:
    """Whether an unraisable exception of ``exc_type`` passed through ``function`` of ``module``."""
    if unraisable.exc_type is None or not issubclass(unraisable.exc_type, exc_type):
        return False
    tb = unraisable.exc_traceback
    while tb is not None:
        frame = tb.tb_frame
        if frame.f_code.co_name == function and frame.f_globals.get("__name__") == module:
            return True
        tb = tb.tb_next
    return False


#: Seconds after which an interrupt lost in a finalizer is signalled again.
_REINTERRUPT_DELAY = 0.01
