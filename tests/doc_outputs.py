"""The output blocks of the README and docs/: what the commands print today.

An output block is a ```text block whose lines starting with ``$ underact`` are commands, each followed by
what it prints (standard output, and an ``error:`` line from standard error). :func:`run` runs a block's
commands in a fresh folder (the shipped configs linked in) and compares them with :func:`differences`: the
text exactly (up to the spacing of table columns), the numbers within what another processor may change
(its BLAS and its compiled code round the last bits differently, and an iterative search drifts from there):

- a count (an integer) agrees exactly, but for a count of iterations (followed by ``iterations``): it comes
  from an iterative search and agrees within :data:`ITERATIONS_SPREAD`;
- a decimal number agrees within one unit of its last printed digit;
- a number below :data:`ROUNDING_LEVEL` in magnitude (a terminal residual, a stationarity, a converged error)
  is what the last bits make it: it agrees with one of the same order, within a factor of ten;
- a compute time (a number before ``ms``; not ``T_S = 32.0 ms``, a setting) is what the machine makes it: a
  median agrees within a factor of :data:`TIMING_FACTOR`, a longest sample (``ms max``, ``longest sample``),
  which the operating system's scheduling decides, within :data:`LONGEST_FACTOR`.

A command that two blocks run (the README's main job and the command-line page's) is run once, so that every
page shows the numbers of the same run.

``python -m tests.doc_outputs`` rewrites every block with what the commands print.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```text\n(\$ underact .*?)```", re.S)


def blocks(page: Path) -> list[str]:
    """The output blocks of a page, as written."""
    return BLOCK.findall(page.read_text())


def commands(block: str) -> list[str]:
    return [line[2:] for line in block.splitlines() if line.startswith("$ underact ")]


def run(block: str) -> str:
    """The block as its commands print it today (a block of commands run before, as they printed then)."""
    key = tuple(commands(block))
    if key not in _RUNS:
        out = []
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / "configs").symlink_to(ROOT / "configs")
            env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
            for command in key:
                proc = subprocess.run(["bash", "-c", command], cwd=tmp, env=env, capture_output=True, text=True,
                                      timeout=900)
                errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
                printed = [line.rstrip() for line in proc.stdout.splitlines()] + errors
                out += [f"$ {command}", *printed]
        _RUNS[key] = "\n".join(out) + "\n"
    return _RUNS[key]


_RUNS: dict[tuple[str, ...], str] = {}


#: Magnitude below which a printed number is at the level of the solvers' tolerances and rounding.
ROUNDING_LEVEL = 1e-5
#: Relative spread allowed to a count of iterations.
ITERATIONS_SPREAD = 0.05
#: Factor within which a median compute time agrees; and a longest sample's.
TIMING_FACTOR, LONGEST_FACTOR = 4.0, 100.0
#: A printed number: not part of a name (``e1``, ``2link``, ``f^[6]`` are text), optionally in exponent notation.
NUMBER = re.compile(r"((?<![\w.^\[])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.]))")


def _tokens(line: str) -> list[str]:
    """A line's text and numbers in order, the spacing of table columns taken out (runs of blanks and of one
    rule character are one)."""
    out = []
    for i, part in enumerate(NUMBER.split(line)):
        if i % 2 == 0:  # text between numbers (split by a capturing group alternates text and number)
            part = re.sub(r"([─━═│┃ ])\1+", r"\1", part.strip())
        out.append(part)
    return out


def _unit(number: str) -> float:
    """One unit of the last printed digit: ``0.001`` of ``3.004``, ``1e-15`` of ``1.523e-12``, 1 of ``121``."""
    mantissa, _, exponent = number.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def numbers_agree(printed: str, documented: str, after: str = "", before: str = "") -> bool:
    """Whether a number printed today agrees with the documented one (the rules of this module's docstring);
    ``after`` and ``before`` are the texts around it."""
    a, b = float(printed), float(documented)
    if a == b:
        return True
    if after.startswith("ms") and not before.rstrip().endswith("T_S ="):  # a compute time
        longest = after.startswith("ms max") or before.rstrip().endswith("longest sample")
        factor = LONGEST_FACTOR if longest else TIMING_FACTOR
        return a > 0 and b > 0 and max(a / b, b / a) <= factor
    if not any(c in printed + documented for c in ".e"):  # counts
        return after.startswith("iterations") and abs(a - b) <= ITERATIONS_SPREAD * max(abs(a), abs(b))
    if abs(a) < ROUNDING_LEVEL and abs(b) < ROUNDING_LEVEL:
        return a != 0 and b != 0 and abs(np.log10(abs(a) / abs(b))) <= 1.0
    return abs(a - b) <= max(_unit(printed), _unit(documented)) * (1 + 1e-9)


def differences(printed: str, documented: str) -> list[str]:
    """The lines of ``printed`` that do not agree with ``documented`` (empty where the block holds), each
    with its documented twin."""
    ours, theirs = printed.rstrip("\n").splitlines(), documented.rstrip("\n").splitlines()
    if len(ours) != len(theirs):
        return [f"{len(ours)} lines printed, {len(theirs)} documented"]
    out = []
    for line, twin in zip(ours, theirs):
        a, b = _tokens(line), _tokens(twin)
        same = len(a) == len(b) and all(
            x == y if i % 2 == 0 else numbers_agree(x, y, after=a[i + 1] if i + 1 < len(a) else "", before=a[i - 1])
            for i, (x, y) in enumerate(zip(a, b)))
        if not same:
            out.append(f"printed {line.strip()!r}, documented {twin.strip()!r}")
    return out


def rewrite(page: Path) -> None:
    """Replace every output block of ``page`` with what its commands print."""
    text = page.read_text()
    for block in blocks(page):
        text = text.replace(block, run(block), 1)
    page.write_text(text)


if __name__ == "__main__":
    for page in PAGES:
        if blocks(page):
            rewrite(page)
            print(f"rewrote {page.relative_to(ROOT)}")
