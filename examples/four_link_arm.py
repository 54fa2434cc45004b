"""Example: the controllers on your own robot, from Python objects (no config file).

A 4-link arm in the horizontal plane with joints 1 and 3 active and 2 and 4
passive (any pattern with an active joint works), driven by the accelerations
of its active joints. The motion is planned (minimum-norm feedforward, ideal
trajectory, EL gains) and run in closed loop with FF, EL and NO from a 2 deg
error of both passive joints, on a plant whose links are 3 % heavier than the
model's.

    python examples/four_link_arm.py
"""

from __future__ import annotations

import numpy as np

import underact_cli as ua

#: One link: 0.3 m of aluminium tube [m, kg, m, kg m^2, N m s/rad].
LENGTH, MASS, COM, INERTIA, VISCOUS = 0.3, 0.8, 0.15, 0.006, 0.01
JOINTS = ("active", "passive", "active", "passive")
GOAL_DEG = [60.0, 0.0, -30.0, 0.0]
INITIAL_ERROR_DEG = [0.0, 2.0, 0.0, -2.0]
MU_EL, MU_NO, LM_STEPS = 1e-3, 0.01, 10   # eq. (10), eq. (15), iterations per sample p
PLANT_SUBSTEPS = 16                        # RK4 steps per T_S of the plant (the model takes 4)


def four_link_arm() -> ua.PlanarArm:
    """The arm, base to tip."""
    links = tuple(ua.Link(LENGTH, MASS, COM, INERTIA, active=(joint == "active"), viscous=VISCOUS)
                  for joint in JOINTS)
    return ua.PlanarArm(links, input_mode="acceleration")


def run() -> tuple[ua.MotionPlan, dict[str, ua.RunResult]]:
    """Plan the motion and run FF, EL and NO on the heavier plant; the plan and the runs by name."""
    arm = four_link_arm()
    timing = ua.Timing(T=0.384, m=6, a=2, m_S=6)                 # the paper's sampling: T_S = 32 ms
    q_start, q_goal = np.zeros(arm.n), np.radians(GOAL_DEG)
    plan = ua.MotionPlan.from_feedforward(arm, timing, ua.plan_feedforward(arm, timing, q_start, q_goal), MU_EL)
    heavier = ua.perturbed_robot(arm, scale={"mass": 1.03}, offset={})
    plant = ua.Plant(ua.DiscreteModel(heavier, timing.T_S, PLANT_SUBSTEPS),
                     noise=ua.make_noise(timing.n_samples, np.zeros(2 * arm.n), seed=0))
    x0 = plan.x_hat[0] + np.concatenate([np.radians(INITIAL_ERROR_DEG), np.zeros(arm.n)])
    model = ua.DiscreteModel(arm, timing.T_S, timing.substeps)     # the controller's model
    controllers = [ua.Feedforward(plan), ua.ExtendedLinearization(plan),
                   ua.ShrinkingHorizonNO(plan, model, MU_NO, LM_STEPS)]
    return plan, {c.name: ua.simulate(plan, c, plant, x0) for c in controllers}


def main() -> None:
    plan, runs = run()
    ff = plan.feedforward
    print(f"four-link arm: u_hat {ff.u_hat.shape} found by {ff.strategy}, residual {ff.residual:.1e}")
    for name, r in runs.items():
        errors = "diverged" if r.diverged else np.array2string(np.degrees(r.final_error), precision=2)
        print(f"  {name:>3}: final errors [deg] {errors}")


if __name__ == "__main__":
    main()
