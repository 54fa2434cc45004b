"""Benchmark: one evaluation of (f^[m_S], A, S) and one LM step (eq. 15).

Compiled kernel (numba, exact sensitivities) against the plain-numpy
finite-difference reference, measured in the same run, for the 3-link and the
2-link arm of the shipped paper configs (m_S = 6, 4 RK4 substeps).

    python bench/bench_kernels.py [--quick] [--json]
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import reference  # bench/reference.py, beside this file
from harness import Bench

import underact_cli as ua

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def median_time(func, min_time: float = 1.0, max_runs: int = 20000) -> float:
    """Median wall time of ``func()`` [s] over repeated runs (after one warm-up)."""
    func()
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < max_runs and (time.perf_counter() - start < min_time or len(times) < 5):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench(config_name: str, out: Bench) -> None:
    config = ua.load_config(CONFIGS / config_name)
    robot, timing = config.build_robot(), config.build_timing()
    model = ua.DiscreteModel(robot, timing.T_S, timing.substeps)
    rng = np.random.default_rng(0)
    n = robot.n
    x0 = np.concatenate([rng.uniform(-1, 1, n), rng.normal(scale=0.5, size=n)])
    r = rng.normal(scale=0.3, size=(timing.m_S, robot.n_u))
    target = model.rollout(x0, r + 0.01, jacobians=False)[0]
    mu = config.controllers.no.mu

    rows = [
        ("f^[m_S], A, S", lambda: model.rollout(x0, r),
         lambda: reference.rollout_fd(robot, x0, r, timing.T_S, timing.substeps)),
        ("LM step (eq. 15)", lambda: model.lm_step(x0, r, target, mu),
         lambda: reference.lm_step_fd(robot, x0, r, target, mu, timing.T_S, timing.substeps)),
    ]
    out.line(f"\n{config.name}: n = {n}, m_S = {timing.m_S}, substeps = {timing.substeps}, "
             f"input = {robot.input_mode}")
    out.line(f"  {'operation':<18} {'compiled [us]':>14} {'numpy+FD [us]':>14} {'speed-up':>10}")
    for (label, fast, slow), key in zip(rows, ("rollout", "lm_step")):
        t_fast = median_time(fast, min_time=0.05 if out.quick else 1.0)
        t_slow = median_time(slow, min_time=0.05 if out.quick else 2.0, max_runs=30)
        out.line(f"  {label:<18} {t_fast * 1e6:>14.1f} {t_slow * 1e6:>14.0f} {t_slow / t_fast:>9.0f}x")
        out.figure(f"{key}_compiled_us_{config.name}", t_fast * 1e6)
        out.figure(f"{key}_speed_up_{config.name}", t_slow / t_fast)


if __name__ == "__main__":
    out = Bench(__doc__)
    for name in ("paper_vi_a_3link.yaml", "paper_vi_b_2link.yaml"):
        bench(name, out)
    out.done()
