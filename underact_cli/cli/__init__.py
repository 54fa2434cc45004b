"""The ``underact`` command line: its commands, what it prints while it works, and the outputs it holds.

:mod:`.app`           the commands (typer) and the entry point :func:`~.app.main`
:mod:`.command_line`  typer's command as click runs it
:mod:`.terminal`      standard output as command-line tools treat it (closed pipes, full disks)
:mod:`.progress`      a planning run's progress line, a sweep's status
:mod:`.outputs`       a command's outputs, checked and held before any work
:mod:`.shipped`       the configs shipped with the package, by name
"""
