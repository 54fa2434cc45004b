"""Errors of the library, under one base class.

Every error that a user can cause (a bad config, a goal that planning cannot
reach, a state that becomes non-finite, an unreadable file) is an
:class:`UnderactError`; the command line catches the base and prints its
message as one line. The errors raised here, by the core, know no file; the
shell's (:mod:`underact_cli.errors`) name the file and the key.
"""

from __future__ import annotations


class UnderactError(Exception):
    """A user-facing error: bad input, an unreachable goal, an unreadable file.

    The message is complete on its own; the CLI prints it as
    ``error: <message>`` and exits with :attr:`exit_code`.
    """

    #: exit status of the command line
    exit_code = 2
    #: whether the message names the file it is about (the CLI prefixes the config's otherwise)
    names_file = True


class PlanningError(UnderactError):
    """Planning could not reach the goal to the requested tolerance.

    Attributes
    ----------
    unreachable : bool
        The goal cannot be reached by any input (the model shows why): more
        iterations or starts do not help.
    limited : bool
        The goal is reached without the actuator limits but no plan within
        them was found.
    """

    exit_code = 3
    names_file = False

    def __init__(self, message: str, unreachable: bool = False, limited: bool = False) -> None:
        super().__init__(message)
        self.unreachable = unreachable
        self.limited = limited


#: What a failed rollout says.
ROLLOUT_FAILURE = "rollout failed: non-finite state or non-positive-definite mass matrix"


class RolloutError(UnderactError):
    """The state became non-finite, or the mass matrix lost positive definiteness."""

    exit_code = 3
    names_file = False
