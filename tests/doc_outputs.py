"""The output blocks of the README and docs/: what the commands print today.

An output block is a ```text block whose lines starting with ``$ underact`` are commands, each followed by
what it prints (standard output, and an ``error:`` line from standard error). :func:`check` runs a block's
commands in a fresh folder (the shipped configs linked in) and compares; compute times (numbers on a line
with ``ms``) are masked. ``python -m tests.doc_outputs`` rewrites every block with what the commands print.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```text\n(\$ underact .*?)```", re.S)


def blocks(page: Path) -> list[str]:
    """The output blocks of a page, as written."""
    return BLOCK.findall(page.read_text())


def commands(block: str) -> list[str]:
    return [line[2:] for line in block.splitlines() if line.startswith("$ underact ")]


def run(block: str) -> str:
    """The block as its commands print it today."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "configs").symlink_to(ROOT / "configs")
        env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
        for command in commands(block):
            proc = subprocess.run(["bash", "-c", command], cwd=tmp, env=env, capture_output=True, text=True,
                                  timeout=900)
            errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
            printed = [line.rstrip() for line in proc.stdout.splitlines()] + errors
            out += [f"$ {command}", *printed]
    return "\n".join(out) + "\n"


def masked(text: str) -> list[str]:
    """Lines without trailing blanks, the numbers of compute times masked."""
    return [re.sub(r"\d+(\.\d+)?", "#", line) if " ms" in line else line.rstrip() for line in text.splitlines()]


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
