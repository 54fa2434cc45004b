"""Example: the controllers on your own robot, from Python.

A 4-link arm in the horizontal plane with joints 1 and 3 active and 2 and 4
passive (any pattern with an active joint works), built from the experiment
config of the paper's VI-B motion with overrides, planned, and run in closed
loop with FF, EL and NO from an initial error on a plant with mismatch.

    python examples/four_link_arm.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import underact_cli as ua

ROOT = Path(__file__).resolve().parents[1]

LINK = {"length": 0.3, "mass": 0.8, "com": 0.15, "inertia": 0.006, "viscous": 0.01, "dry": 0.0}


def four_link_config() -> ua.ExperimentConfig:
    links = [dict(LINK, joint=j) for j in ("active", "passive", "active", "passive")]
    overrides = [
        f"robot.links={links}",
        "motion.start=[0, 0, 0, 0]",
        "motion.goal=[60, 0, -30, 0]",            # deg
        "controllers.mu_EL=1e-3",
        "perturbations.initial_error=[0, 2, 0, -2]",  # deg
        "perturbations.plant.scale.mass=1.03",        # every link 3 % heavier
        "reference=null",
        "name=four_link_example",
    ]
    return ua.load_config(ROOT / "configs" / "paper_vi_b_2link.yaml", overrides)


def main() -> None:
    config = four_link_config()
    plan = ua.plan(config)
    print(f"{config.name}: u_hat {plan.u_hat.shape} found by {plan.feedforward.strategy}, "
          f"residual {plan.feedforward.residual:.1e}")
    result = ua.run_experiment(config, plan, ["ff", "el", "no"])
    for name, run in result.runs.items():
        errors = "diverged" if run.diverged else np.array2string(np.degrees(run.final_error), precision=2)
        print(f"  {name:>3}: final errors [deg] {errors}")


if __name__ == "__main__":
    main()
