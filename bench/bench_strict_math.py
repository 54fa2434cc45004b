"""Benchmark: what the kernels' strict IEEE arithmetic costs against fast-math.

The kernels' source is compiled a second time with numba's fast-math flags (a copy of the core package in a
temporary folder whose ``jit`` and ``inline`` decorators, in ``core/models/scratch.py``, carry the flags; not
cached), and both are timed in this process, alternated three times: ``f^[m_S]`` with
``A`` and ``S`` and an LM solve of 10 steps, from random states, on the 2- and the 3-link arm of the
shipped configs (m_S = 6, 4 substeps). Medians per call [us].

    python bench/bench_strict_math.py [--quick] [--json]
"""

from __future__ import annotations

import importlib
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from harness import Bench

import underact_cli as ua
from underact_cli.core import kernels as strict

ROOT = Path(__file__).resolve().parents[1]
FASTMATH = '{"nsz", "arcp", "contract", "afn", "reassoc"}'
ROUNDS = 3


def fastmath_kernels(folder: Path):
    """The kernels module compiled with fast-math: a copy of the core package (it imports nothing of the shell)
    whose decorators carry numba's fast-math flags."""
    package = folder / "fastmath_core"
    shutil.copytree(ROOT / "underact_cli" / "core", package, ignore=shutil.ignore_patterns("__pycache__"))
    scratch = package / "models" / "scratch.py"
    source = scratch.read_text()
    for old in ('jit = njit(cache=True, error_model="numpy")',
                'inline = njit(cache=True, error_model="numpy", inline="always")'):
        assert old in source, old
        source = source.replace(old, old.replace("cache=True", f"fastmath={FASTMATH}"))
    scratch.write_text(source)
    sys.path.insert(0, str(folder))
    try:
        return importlib.import_module("fastmath_core.kernels")
    finally:
        sys.path.remove(str(folder))


def median_us(func, calls: int) -> float:
    func()
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def timings(kernels, name: str, calls: int) -> dict[str, float]:
    config = ua.load_config(ROOT / "configs" / f"{name}.yaml")
    t = config.build_timing()
    model = ua.DiscreteModel(config.build_robot(), t.T_S, t.substeps)
    args = model.model_arguments
    rng = np.random.default_rng(0)
    x0, u = rng.normal(size=model.nx) * 0.3, rng.normal(size=(t.m_S, model.n_u))
    target = x0 + 0.01
    X, Z = np.empty((t.m_S + 1, model.nx)), np.empty((model.nx, model.nx + u.size))
    lower, upper = np.full(model.n_u, -np.inf), np.full(model.n_u, np.inf)

    def rollout():
        kernels.rollout(*args, x0, u, 1, t.substeps, model.h, True, X, Z)

    def lm_solve():
        kernels.lm_solve(*args, x0, u.copy(), target, t.substeps, model.h, np.array([0.01]), True, 10.0, 10, 0.0,
                         lower, upper, X, Z, np.empty_like(u), np.zeros(3))

    return {f"{name} f^[m_S], A, S": median_us(rollout, 3 * calls), f"{name} LM solve, 10 steps": median_us(lm_solve,
                                                                                                         calls)}


def main() -> None:
    out = Bench(__doc__)
    with tempfile.TemporaryDirectory() as tmp:
        fast = fastmath_kernels(Path(tmp))
        results: dict[str, dict[str, list[float]]] = {"strict": {}, "fast-math": {}}
        for _ in range(out.pick(ROUNDS, 1)):
            for label, kernels in (("strict", strict), ("fast-math", fast)):
                for name in ("paper_vi_b_2link", "paper_vi_a_3link"):
                    for key, value in timings(kernels, name, out.pick(1000, 10)).items():
                        results[label].setdefault(key, []).append(value)
    out.line(f"{'':36} {'strict [us]':>12} {'fast-math [us]':>15} {'strict / fast':>14}")
    for key in results["strict"]:
        s, f = np.median(results["strict"][key]), np.median(results["fast-math"][key])
        out.line(f"{key:36} {s:>12.0f} {f:>15.0f} {s / f:>14.2f}")
        out.figure("strict_over_fast_math_" + key.replace(",", "").replace("^", "").replace(" ", "_"), float(s / f))
    out.done()


if __name__ == "__main__":
    main()
