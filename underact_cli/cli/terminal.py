"""The command line's standard output, as command-line tools treat it.

Output into a pipe that was closed (``underact sweep ... | head -1``) ends the command quietly with the exit
status of SIGPIPE (141), as ``cat`` or ``grep`` do; a standard output that cannot be written otherwise (a
full disk, ``> /dev/full``) is one error line on stderr. Either way the result files are complete: every
command writes its files before it prints what it wrote.
"""

from __future__ import annotations

import os
import sys
from typing import IO, Any

from rich.console import Console

from ..errors import UnderactError

#: The exit status of a command whose reader went away (128 + SIGPIPE).
BROKEN_PIPE = 141


class StdoutError(UnderactError):
    """The standard output cannot be written (not a closed pipe: that ends quietly)."""


def silence_stdout() -> None:
    """Point the standard output at ``/dev/null``: what is still buffered for it, and the interpreter's flush
    at exit, go nowhere instead of failing again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


class _Stdout:
    """``sys.stdout`` as it is at each write, whose errors other than a closed pipe are :class:`StdoutError`."""

    def write(self, text: str) -> int:
        try:
            return sys.stdout.write(text)
        except BrokenPipeError:
            raise
        except OSError as exc:
            silence_stdout()
            raise StdoutError(f"the standard output could not be written ({exc.strerror or exc})") from None

    def flush(self) -> None:
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            silence_stdout()
            raise StdoutError(f"the standard output could not be written ({exc.strerror or exc})") from None

    def __getattr__(self, name: str) -> Any:
        return getattr(sys.stdout, name)


class _Console(Console):
    """A console whose closed pipe ends the command quietly (rich's own exits with status 1)."""

    def on_broken_pipe(self) -> None:
        self.quiet = True
        silence_stdout()
        raise SystemExit(BROKEN_PIPE)


def stdout_console(**kwargs: Any) -> Console:
    """The console of the standard output (see the module docstring)."""
    stream: IO[str] = _Stdout()  # type: ignore[assignment]
    return _Console(file=stream, **kwargs)


def write_stdout(text: str) -> None:
    """``text`` to the standard output as is (a schema, a resolved config), a closed pipe ending quietly."""
    stream = _Stdout()
    try:
        stream.write(text)
        stream.flush()
    except BrokenPipeError:
        silence_stdout()
        raise SystemExit(BROKEN_PIPE) from None
