"""Every benchmark under bench/ runs (``--quick``) and prints its figures as one JSON object of numbers.

The suite's ``bench`` stage (``pytest -m bench``, in CI): a change that breaks a benchmark fails there. The
figures of a quick run are not measurements; nothing here times anything.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from .conftest import ROOT

BENCHES = sorted((ROOT / "bench").glob("bench_*.py"))


def test_every_benchmark_is_checked_here():
    assert {p.name for p in BENCHES} >= {"bench_limits.py", "bench_mujoco_plant.py", "bench_kernels.py"}


@pytest.mark.bench
@pytest.mark.parametrize("script", BENCHES, ids=[p.stem for p in BENCHES])
def test_the_benchmark_runs_quick_and_prints_its_figures(script):
    proc = subprocess.run([sys.executable, str(script), "--quick", "--json"], capture_output=True, text=True,
                          cwd=ROOT, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    figures = json.loads(proc.stdout.strip().splitlines()[-1])
    assert isinstance(figures, dict) and figures, proc.stdout
    assert all(v is None or (isinstance(v, (int, float)) and math.isfinite(v)) for v in figures.values()), figures
    assert any(v is not None for v in figures.values()), figures


@pytest.mark.bench
def test_a_benchmark_tells_its_options():
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_kernels.py"), "--help"], capture_output=True,
                          text=True, cwd=ROOT)
    assert proc.returncode == 0 and "--quick" in proc.stdout and "--json" in proc.stdout
