"""Benchmark: the paper's closed loops on the internal plant and on MuJoCo (``perturbations.plant.engine``).

For VI-A and VI-B, as shipped (dry friction on: the model's smoothed ``c tanh(q'/eps)`` against MuJoCo's
``frictionloss`` constraint) and with dry friction off in model and plant: each controller's final errors on
either plant, and its run's wall time (median of 3, interleaved; the internal plant runs the compiled closed
loop, the MuJoCo plant the Python loop, and under acceleration input a Python callback at every RK4 stage).

    python bench/bench_mujoco_plant.py [--quick] [--json]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from harness import Bench

from underact_cli.config.experiment import load_config
from underact_cli.runtime.experiment import plan, run_experiment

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
    out = Bench(__doc__)
    out.line("config | dry friction | controller | internal plant [deg] | MuJoCo plant [deg] | wall internal | "
             "wall MuJoCo")
    out.line("---|---|---|---|---|---|---")
    for name in ("paper_vi_a_3link", "paper_vi_b_2link"):
        for dry, overrides in (("on", []), ("off", dry_off(name))):
            motion = plan(load_config(CONFIGS / f"{name}.yaml", overrides))
            runs: dict[str, list] = {"internal": [], "mujoco": []}
            for _ in range(out.pick(REPEATS, 1)):
                for engine in runs:
                    cfg = load_config(CONFIGS / f"{name}.yaml", [*overrides, f"perturbations.plant.engine={engine}"])
                    runs[engine].append(run_experiment(cfg, motion).runs)
            for controller in runs["internal"][0]:
                wall = {e: np.median([r[controller].wall_time for r in runs[e]]) * 1e3 for e in runs}
                out.line(f"{name} | {dry} | {controller} | {outcome(runs['internal'][0][controller])} | "
                         f"{outcome(runs['mujoco'][0][controller])} | {wall['internal']:.1f} ms | "
                         f"{wall['mujoco']:.1f} ms")
                key = f"{name}_dry_{dry}_{controller}"
                out.figure(f"mujoco_over_internal_{key}", wall["mujoco"] / wall["internal"])
                internal, mujoco = (runs[e][0][controller] for e in ("internal", "mujoco"))
                out.figure(f"final_error_difference_deg_{key}",
                           None if internal.diverged or mujoco.diverged
                           else float(np.degrees(np.max(np.abs(internal.final_error - mujoco.final_error)))))
    out.done()


if __name__ == "__main__":
    main()
