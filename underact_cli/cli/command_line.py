"""The command line as click runs it: typer's command of the app, its flags shown bare in the help."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import typer


def built_command(app: typer.Typer) -> Any:
    """The command line as typer builds it, its flags shown without a value type in the help (typer writes
    ``<bool>`` after each, as if it took one)."""
    command = typer.main.get_command(app)
    subcommands = getattr(command, "commands", {}).values()
    for each in (command, *subcommands):
        for param in each.params:
            if getattr(param, "is_flag", False):
                param.metavar = ""
        each.get_help_option = _flag_shown_bare(each.get_help_option)
    return command


def _flag_shown_bare(get_help_option: Callable[..., Any]) -> Callable[..., Any]:
    """``get_help_option`` (click makes ``--help`` as each command's help is shown) without a value type."""
    def shown_bare(ctx: Any) -> Any:
        option = get_help_option(ctx)
        if option is not None:
            option.metavar = ""
        return option

    return shown_bare
