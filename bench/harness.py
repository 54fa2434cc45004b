"""What every benchmark under bench/ shares: its options ``--quick`` and ``--json``, the machine's line, and
its output (a table for a reader, or its figures as one JSON object).

``--quick`` runs the same code paths with few rounds, few calls and small sizes, in seconds, and gives the
same JSON keys as the full run: the suite's ``bench`` stage runs every benchmark so (tests/test_bench.py),
so that a change that breaks one fails there. Its figures are not measurements to quote.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
from collections.abc import Callable
from datetime import date
from pathlib import Path

#: ``--quick`` planning: the planner's first attempts only (no random starts, no search for a lower norm).
FIRST_ATTEMPTS = ["planning.search_rounds=0", "planning.random_starts=0"]
#: ``--quick`` planning of the double-pendulum benchmark's swing-ups: an easier motion (the torque limit lifted)
#: planned by the first attempts, 5 KKT iterations each, to a terminal residual of 1e-8 (the acrobot's first
#: attempts end at 5e-10).
QUICK_SWINGUP = [*FIRST_ATTEMPTS, "planning.kkt_iterations=5", "robot.input_limit=20", "planning.tolerance=1e-8"]


def cpu() -> str:
    """The processor's model name and core count (Linux), else the architecture."""
    try:
        names = [line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                 if line.startswith("model name")]
    except OSError:
        names = []
    return f"{names[0]}, {os.cpu_count()} cores" if names else f"{platform.machine()}, {os.cpu_count()} cores"


def machine() -> str:
    """Today's date, the processor and the load: the line every benchmark's table starts with."""
    return f"{date.today()}, {cpu()}, load {os.getloadavg()[0]:.2f}"


class Bench:
    """A benchmark's options and output.

    Parameters
    ----------
    doc : str
        The script's docstring (its first line is the help's description).
    arguments : callable, optional
        Adds the script's own arguments to the parser.
    """

    def __init__(self, doc: str | None, arguments: Callable[[argparse.ArgumentParser], None] | None = None) -> None:
        parser = argparse.ArgumentParser(description=(doc or "").strip().splitlines()[0])
        parser.add_argument("--quick", action="store_true",
                            help="seconds: few rounds and calls, small sizes; the same code paths and JSON keys")
        parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
        if arguments is not None:
            arguments(parser)
        self.args = parser.parse_args()
        self.quick: bool = self.args.quick
        self.figures: dict[str, float | int | str | None] = {}
        self._lines: list[str] = [machine() + (" (--quick: not a measurement)" if self.quick else "")]

    def pick(self, full: int, quick: int) -> int:
        """``full``, or ``quick`` under ``--quick``."""
        return quick if self.quick else full

    def line(self, text: str = "") -> None:
        """A line of the table (printed at the end, unless ``--json``)."""
        self._lines.append(text)

    def figure(self, key: str, value: float | int | str | None) -> None:
        """One figure of the JSON object (a non-finite number is written as null)."""
        if isinstance(value, float) and not math.isfinite(value):
            value = None
        self.figures[key] = round(value, 6) if isinstance(value, float) else value

    def done(self) -> None:
        """Print the table, or the figures as JSON."""
        print(json.dumps(self.figures) if self.args.json else "\n".join(self._lines))
