"""Benchmark: one closed-loop run's wall time with the state estimator and without it, on the double-pendulum
benchmark's robustness setting.

configs/benchmarks/{pendubot,acrobot}_swingup.yaml with the `set` of {pendubot,acrobot}_robustness.yaml (the
estimator every point runs: 21 candidate measurement delays, the disturbance observer) on the unperturbed plant;
no+lqr and el+lqr over the whole run (10 s, 5000 samples of 2 ms), the plan computed once. Without the
estimator is the same run with `estimator.kind=none`. Each figure is the fastest of ROUNDS runs, the two
interleaved; the estimator's cost per sample is their difference over the samples.

    python bench/bench_estimator.py [--quick] [--json]

``--quick`` plans an easier motion (the torque limit lifted) with the planner's first attempts only, and times
one round.
"""

from __future__ import annotations

import time
from pathlib import Path

import yaml
from harness import QUICK_SWINGUP, Bench

import underact_cli as ua

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "benchmarks"
ROUNDS = 7
CONTROLLERS = ("no+lqr", "el+lqr")


def _seconds(config: ua.ExperimentConfig, plan: ua.MotionPlan, controller: str) -> float:
    """One run of ``controller`` [s]."""
    t0 = time.perf_counter()
    ua.run_experiment(config, plan, [controller])
    return time.perf_counter() - t0


def main() -> None:
    out = Bench(__doc__)
    rounds = out.pick(ROUNDS, 1)
    planning = QUICK_SWINGUP if out.quick else []
    out.line(f"{'robot / controller':<18} {'with [s]':>9} {'without [s]':>12} {'ratio':>6} {'estimator us/sample':>20}")
    for robot in ("pendubot", "acrobot"):
        setting = yaml.safe_load((CONFIGS / f"{robot}_robustness.yaml").read_text())["set"]
        path = CONFIGS / f"{robot}_swingup.yaml"
        with_estimator = ua.load_config(path, [*setting, *planning])
        plan = ua.plan(with_estimator)
        without = ua.load_config(path, [*setting, *planning, "estimator.kind=none"])
        for controller in CONTROLLERS:
            ua.run_experiment(with_estimator, plan, [controller])  # the kernels loaded
            ua.run_experiment(without, plan, [controller])
            seconds = {"with": float("inf"), "without": float("inf")}
            for _ in range(rounds):  # interleaved
                seconds["with"] = min(seconds["with"], _seconds(with_estimator, plan, controller))
                seconds["without"] = min(seconds["without"], _seconds(without, plan, controller))
            per_sample = (seconds["with"] - seconds["without"]) / plan.timing.n_samples * 1e6
            ratio = seconds["with"] / seconds["without"]
            out.line(f"{robot + ' ' + controller:<18} {seconds['with']:>9.3f} {seconds['without']:>12.3f} "
                     f"{ratio:>6.2f} {per_sample:>20.1f}")
            key = f"{robot}_{controller.replace('+', '_')}"
            out.figure(f"{key}_with_s", seconds["with"])
            out.figure(f"{key}_without_s", seconds["without"])
            out.figure(f"{key}_estimator_us_per_sample", per_sample)
    out.done()


if __name__ == "__main__":
    main()
