"""Benchmark: the paper's closed loops on the internal plant and on MuJoCo (``perturbations.plant.engine``).

For VI-A and VI-B, as shipped (dry friction on: the model's smoothed ``c tanh(q'/eps)`` against MuJoCo's
``frictionloss`` constraint) and with dry friction off in model and plant: each controller's final errors on
either plant, and its run's wall time (median of 3, interleaved; the internal plant runs the compiled closed
loop, the MuJoCo plant the Python loop, and under acceleration input a Python callback at every RK4 stage).

Then what one plant step costs (one RK4 step of the plant's ``h``, the torques held; median of 5 interleaved
rounds): MuJoCo's ``mj_step`` called from Python, and from a compiled loop through its C entry point (what a
compiled closed loop would pay for it), against the internal plant's compiled rollout. A run's plant steps cost
at least that many times the internal plant's, whatever loop drives them.

    python bench/bench_mujoco_plant.py [--quick] [--json]
"""

from __future__ import annotations

import ctypes
import functools
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np
from harness import Bench

from underact_cli.config.experiment import load_config
from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.mujoco_plant import arm_mjcf, load_mujoco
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


@functools.cache
def _compiled_steps() -> Any:
    """``steps(model_address, data_address, k)``: ``k`` calls of MuJoCo's ``mj_step(const mjModel*, mjData*)``
    from its shared library, in compiled code (compiled once per process)."""
    library = ctypes.CDLL(str(next(Path(load_mujoco().__file__).parent.glob("libmujoco.so*"))))
    c_step = library.mj_step
    c_step.argtypes, c_step.restype = [ctypes.c_void_p, ctypes.c_void_p], None

    @numba.njit
    def steps(model: int, data: int, k: int) -> None:
        for _ in range(k):
            c_step(model, data)
    return steps


def step_costs(name: str, steps: int, rounds: int) -> dict[str, float]:
    """Microseconds per plant step of the config's arm (torque input): MuJoCo from Python, MuJoCo from compiled
    code, the internal plant."""
    mujoco = load_mujoco()
    config = load_config(CONFIGS / f"{name}.yaml")
    arm, timing = config.build_robot().with_input_mode("torque"), config.build_timing()
    h = timing.T_S / config.perturbations.plant.substeps
    model = mujoco.MjModel.from_xml_string(arm_mjcf(arm, h))
    data = mujoco.MjData(model)
    compiled = _compiled_steps()
    internal = DiscreteModel(arm, h, 1)
    x0, torques = np.zeros(2 * arm.n), np.full((steps, arm.n_u), 0.1)

    def python_loop() -> None:
        for _ in range(steps):
            mujoco.mj_step(model, data)

    methods = {"mujoco_python": python_loop, "mujoco_compiled": lambda: compiled(model._address, data._address, steps),
               "internal": lambda: internal.trajectory(x0, torques)}
    for method in methods.values():
        method()  # compiled, warm
    times: dict[str, list[float]] = {key: [] for key in methods}
    for _ in range(rounds):
        for key, method in methods.items():
            t0 = time.perf_counter()
            method()
            times[key].append((time.perf_counter() - t0) / steps * 1e6)
    return {key: float(np.median(t)) for key, t in times.items()}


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
    out.line("")
    out.line("config | plant step: MuJoCo from Python | MuJoCo from compiled code | internal plant | MuJoCo compiled "
             "/ internal")
    out.line("---|---|---|---|---")
    for name in ("paper_vi_a_3link", "paper_vi_b_2link"):
        cost = step_costs(name, out.pick(20_000, 200), out.pick(5, 1))
        ratio = cost["mujoco_compiled"] / cost["internal"]
        out.line(f"{name} | {cost['mujoco_python']:.2f} us | {cost['mujoco_compiled']:.2f} us | "
                 f"{cost['internal']:.2f} us | {ratio:.1f}x")
        for key, value in cost.items():
            out.figure(f"plant_step_us_{key}_{name}", value)
        out.figure(f"plant_step_mujoco_compiled_over_internal_{name}", ratio)
    out.done()


if __name__ == "__main__":
    main()
