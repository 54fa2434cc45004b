"""Errors that the command line reports as one line, without a traceback."""


class UnderactError(Exception):
    """A user-facing error: bad input, an unreachable goal, an unreadable file.

    The message is complete on its own (it names the file and the key where
    there is one); the CLI prints it as ``error: <message>`` and exits non-zero.
    """

    exit_code = 2


class ConfigError(UnderactError):
    """A configuration file or override is malformed or invalid."""


class Interrupted(UnderactError):
    """The user stopped a run (Ctrl-C); the message says what was kept."""

    exit_code = 130
