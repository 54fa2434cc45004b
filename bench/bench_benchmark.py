"""Benchmark: NO's and LQR's compute per controller sample on the double-pendulum benchmark's swing-ups, against
the sample time T_S.

The shipped configs configs/benchmarks/{pendubot,acrobot}_swingup.yaml (T_S = 10 ms, the plant at the
benchmark's 2 ms): NO tracks the swing-up and holds the goal (`no`), or LQR holds it (`no+lqr`). NO's time is
its own statistic (the compiled sample's clock), over the motion's samples and the hold's; LQR's is the wall
time of its step (u = u_g - K (y - x_g), saturated) over the hold's measurements, the median of ROUNDS passes.
Each on the ideal plant, where the plan is exact and NO's iterations stop at once, and with the noise of the
benchmark's robustness protocol at a tenth of its range (velocity noise 0.05 rad/s, torque noise 0.11 N m),
where they work.

    python bench/bench_benchmark.py
"""

from __future__ import annotations

import os
import platform
import time
from datetime import date
from pathlib import Path

import numpy as np

import underact_cli as ua
from underact_cli.core.lqr import LQR
from underact_cli.experiment import controller_model

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "benchmarks"
ROUNDS = 5
NOISE = ["perturbations.noise.velocity=2.865", "perturbations.torque_noise=0.11", "perturbations.seed=1"]


def _lqr_step_times(config: ua.ExperimentConfig, plan: ua.MotionPlan, y: np.ndarray) -> np.ndarray:
    """Seconds of each of LQR's steps over the measurements ``y`` (the median of ROUNDS passes)."""
    lqr = LQR(plan, controller_model(config), **config.controllers.lqr.model_dump())
    passes = np.empty((ROUNDS, len(y)))
    for r in range(ROUNDS):
        for k, measured in enumerate(y):
            t0 = time.perf_counter()
            lqr.step(k, measured)
            passes[r, k] = time.perf_counter() - t0
    return np.median(passes, axis=0)


def _row(label: str, seconds: np.ndarray, T_S: float, steps: np.ndarray | None = None) -> str:
    seconds = seconds[np.isfinite(seconds)]
    us = seconds * 1e6
    text = (f"{label:<34} {np.median(us):>9.1f} {np.percentile(us, 99):>9.1f} {us.max():>9.1f} "
            f"{T_S / seconds.max():>10.0f}")
    return text + (f" {np.mean(steps):>7.2f}" if steps is not None else "")


def main() -> None:
    print(f"{date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}")
    print(f"{'config / controller / samples':<34} {'median us':>9} {'p99 us':>9} {'max us':>9} {'T_S / max':>10} "
          f"{'steps':>7}")
    for robot in ("pendubot", "acrobot"):
        base = ua.load_config(CONFIGS / f"{robot}_swingup.yaml")
        plan = ua.plan(base)
        for label, overrides in (("ideal", []), ("noisy", NOISE)):
            config = ua.load_config(CONFIGS / f"{robot}_swingup.yaml",
                                    ["simulation.controllers=[no, no+lqr]", *overrides])
            runs = [ua.run_experiment(config, plan).runs for _ in range(ROUNDS)]
            k, T_S = plan.motion_samples, plan.timing.T_S
            compute = np.median([r["no"].statistics["compute_time"] for r in runs], axis=0)
            steps = runs[0]["no"].statistics["iterations"]
            print(_row(f"{robot} {label} no: motion", compute[:k], T_S, steps[:k]))
            print(_row(f"{robot} {label} no: hold", compute[k:], T_S, steps[k:]))
            held = runs[0]["no+lqr"]
            print(_row(f"{robot} {label} lqr: hold", _lqr_step_times(config, plan, held.y[k:-1]), T_S))


if __name__ == "__main__":
    main()
