"""Benchmark: the paper's closed loops on the internal plant and on MuJoCo (``perturbations.plant.engine``).

For VI-A and VI-B, as shipped (dry friction on: the model's smoothed ``c tanh(q'/eps)`` against MuJoCo's
``frictionloss`` constraint) and with dry friction off in model and plant: each controller's final errors on
either plant, and its run's wall time (median of 3, interleaved; the internal plant runs the compiled closed
loop, the MuJoCo plant the Python loop, and under acceleration input a Python callback at every RK4 stage).

    python bench/bench_mujoco_plant.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from underact_cli.config import load_config
from underact_cli.experiment import plan, run_experiment

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
REPEATS = 3


def dry_off(name: str) -> list[str]:
    n = load_config(CONFIGS / f"{name}.yaml").robot.n
    return [f"robot.links.{i}.dry=0" for i in range(n)] + ["perturbations.plant.offset.dry=0"]


def outcome(run) -> str:
    if run.diverged:
        return f"diverged at sample {run.diverged_at}"
    return ", ".join(f"{e:.2f}" for e in np.degrees(run.final_error))


def main() -> None:
    print("config | dry friction | controller | internal plant [deg] | MuJoCo plant [deg] | wall internal | "
          "wall MuJoCo")
    print("---|---|---|---|---|---|---")
    for name in ("paper_vi_a_3link", "paper_vi_b_2link"):
        for dry, overrides in (("on", []), ("off", dry_off(name))):
            motion = plan(load_config(CONFIGS / f"{name}.yaml", overrides))
            runs: dict[str, list] = {"internal": [], "mujoco": []}
            for _ in range(REPEATS):
                for engine in runs:
                    cfg = load_config(CONFIGS / f"{name}.yaml", [*overrides, f"perturbations.plant.engine={engine}"])
                    runs[engine].append(run_experiment(cfg, motion).runs)
            for controller in runs["internal"][0]:
                wall = {e: np.median([r[controller].wall_time for r in runs[e]]) * 1e3 for e in runs}
                print(f"{name} | {dry} | {controller} | {outcome(runs['internal'][0][controller])} | "
                      f"{outcome(runs['mujoco'][0][controller])} | {wall['internal']:.1f} ms | "
                      f"{wall['mujoco']:.1f} ms")


if __name__ == "__main__":
    main()
