"""Benchmark: how close the kernels, NO and a sweep come to the machine's limit.

1. ``f^[m_S], A, S`` (one NO sub-interval with its Jacobians) on VI-B and VI-A: the model's own compiled
   rollout called from compiled code on preallocated buffers, against the same function generated as C by
   CasADi (``SymbolicModel.rollout``, expanded to scalar operations with shared subexpressions), compiled
   with the system compiler (``cc -O3``) and called from C on preallocated buffers; and against an
   estimate of the limit: CasADi's operation count at one operation per clock cycle; and the general
   kernels (what every model ran before it had its own).
2. NO per controller sample on VI-A and VI-B: the numba NO against the exported C NO, the closed loop's
   measurements replayed through both (as bench/bench_export.py).
3. Closed loops: one run of EL and of NO on VI-A and VI-B, the Python loop over the samples against the
   compiled closed loop (``simulate(..., compiled=False)`` and ``True``, the same numbers); and closed loops
   per second: the 10,000-point VI-B grid of EL and NO (configs/sweeps/roc_vi_b_fine.yaml; 9 points of it
   under ``--quick``) run by ``underact sweep`` on 2 workers.

Every comparison interleaves its methods over several rounds and gives the median; ratios are ours over
theirs. The kernels' ratio is the median of the rounds' own ratios (15 rounds of 10,000 calls, each side's
time per round the median of three), printed with their range: the machine's slow and fast phases then
cancel within a round.

    python bench/bench_limits.py            # all three, as a table
    python bench/bench_limits.py --json     # the figures as one JSON object
    python bench/bench_limits.py --no-grid  # without the grid of part 3 (a few minutes shorter)
    python bench/bench_limits.py --quick    # a minute: one round, few calls, CasADi's C at -O0, a 3 x 3 grid
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numba
import numpy as np

import underact_cli as ua
from underact_cli.core.simulation import simulate
from underact_cli.core.sized_kernels import GENERAL
from underact_cli.peers.casadi_model import SymbolicModel
from underact_cli.runtime.experiment import build_plant, initial_state, make_controller

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_export import c_no, no_harness, numba_no  # noqa: E402
from harness import Bench  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
PAPER = {"vi_b": CONFIGS / "paper_vi_b_2link.yaml", "vi_a": CONFIGS / "paper_vi_a_3link.yaml"}
ROUNDS = 5
#: Rounds of the kernel comparison (each a fraction of a second).
KERNEL_ROUNDS = 15

#: Times ``calls`` calls of the generated function on preallocated buffers; prints ns per call (median of
#: ``rounds``) and the outputs, for the check against ours.
CASADI_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "FUNCTION.c"

static int by_value(const void *a, const void *b)
{
    const double x = *(const double *)a, z = *(const double *)b;
    return (x > z) - (x < z);
}

int main(int argc, char **argv)
{
    long calls = atol(argv[1]), c;
    int rounds = atoi(argv[2]), r, i;
    casadi_int n_arg, n_res, n_iw, n_w;
    static casadi_real x0[NX], u[NU], x[NX], A[NX * NX], S[NX * NU], w[1 << 20], per_call[64];
    static casadi_int iw[1 << 16];
    const casadi_real *arg[8];
    casadi_real *res[8];
    struct timespec t0, t1;
    FUNCTION_work(&n_arg, &n_res, &n_iw, &n_w);
    if (n_w > (1 << 20) || n_iw > (1 << 16) || n_arg > 8 || n_res > 8 || rounds > 64)
        return 2;
    for (i = 0; i < NX; ++i)
        if (scanf("%lf", &x0[i]) != 1)
            return 1;
    for (i = 0; i < NU; ++i)
        if (scanf("%lf", &u[i]) != 1)
            return 1;
    arg[0] = x0, arg[1] = u, res[0] = x, res[1] = A, res[2] = S;
    for (r = 0; r < rounds; ++r) {
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (c = 0; c < calls; ++c)
            FUNCTION(arg, res, iw, w, 0);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        per_call[r] = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / calls;
    }
    qsort(per_call, rounds, sizeof *per_call, by_value);
    printf("%.1f\n", per_call[rounds / 2]);
    for (i = 0; i < NX * NU; ++i)
        printf("%.17g\n", S[i]);
    return 0;
}
"""


@numba.njit
def _calls(rollout, kind, mode, params, free, known, inp, n, x0, u, substeps, h, X, Z, calls):
    for _ in range(calls):
        rollout(kind, mode, params, free, known, inp, n, x0, u, np.int64(1), substeps, h, np.bool_(True), X, Z)


def _microseconds(arguments: tuple, calls: int) -> float:
    t0 = time.perf_counter()
    _calls(*arguments, calls)
    return (time.perf_counter() - t0) / calls * 1e6


def clock_hz() -> float:
    """The processor's clock (Linux: the first core's current MHz), for the limit's estimate."""
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("cpu MHz"):
            return float(line.split(":")[1]) * 1e6
    raise RuntimeError("no clock rate in /proc/cpuinfo")


def operations(function: ca.Function) -> int:
    """Scalar operations of an SX function (its instructions but inputs, outputs and constants)."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}
    return sum(function.instruction_id(k) not in skip for k in range(function.n_instructions()))


def kernel(name: str, folder: Path, rounds: int, calls: int, optimisation: str = "-O3") -> dict[str, float]:
    """Microseconds per call of the model's own kernel, the general one, CasADi's C (compiled with
    ``optimisation``; ``--quick`` takes ``-O0``, as VI-A's 6 MB of C take minutes at ``-O3``) and CasADi's
    operation count at one per clock cycle, for one config."""
    config = ua.load_config(PAPER[name])
    robot, timing = config.build_robot(), config.build_timing()
    model = ua.DiscreteModel(robot, timing.T_S, timing.substeps)
    function = SymbolicModel(robot, timing.T_S, timing.substeps).rollout(timing.m_S).expand()
    function = ca.Function(f"rollout_{name}", function.sx_in(), function.call(function.sx_in()))
    generator = ca.CodeGenerator(f"rollout_{name}.c", {"with_header": False})
    generator.add(function)
    generator.generate(str(folder) + "/")
    nx, nu = model.nx, timing.m_S * model.n_u
    harness = folder / f"bench_{name}.c"
    harness.write_text(f"#define NX {nx}\n#define NU {nu}\n" + CASADI_HARNESS.replace("FUNCTION", f"rollout_{name}"))
    binary = folder / f"bench_{name}"
    subprocess.run(["cc", optimisation, "-I", str(folder), str(harness), "-lm", "-o", str(binary)], check=True)

    rng = np.random.default_rng(0)
    x0 = np.concatenate([rng.uniform(-1, 1, robot.n), rng.normal(scale=0.5, size=robot.n)])
    u = rng.normal(scale=0.3, size=(timing.m_S, model.n_u))
    X, Z = np.empty((timing.m_S + 1, nx)), np.empty((nx, nx + u.size))
    # the numba dispatchers themselves (a KernelSet holds them behind the compile lock, which numba cannot call)
    arguments = {which: (kernels.rollout.kernel, *model.model_arguments, x0, u, timing.substeps, model.h, X, Z)
                 for which, kernels in (("own", model.kernels), ("general", GENERAL))}
    for args in arguments.values():
        _calls(*args, 1)
    stdin = " ".join(repr(float(v)) for v in [*x0, *u.ravel()])
    ours, general, theirs = [], [], []
    for _ in range(rounds):  # interleaved
        out = subprocess.run([str(binary), str(calls), "3"], input=stdin, capture_output=True, text=True,
                             check=True).stdout.split()
        theirs.append(float(out[0]) * 1e-3)
        for which, times in (("own", ours), ("general", general)):
            times.append(np.median([_microseconds(arguments[which], calls) for _ in range(3)]))  # as the C does
    S_theirs = np.array(out[1:], dtype=float).reshape(nu, nx).T  # column-major
    assert np.allclose(S_theirs, Z[:, nx:], rtol=0, atol=1e-9 * np.abs(Z).max()), "CasADi's S differs from ours"
    per_cycle = operations(function) / clock_hz() * 1e6
    ratios = np.array(ours) / np.array(theirs)  # round by round: the machine's slow and fast phases cancel
    return {"ours": float(np.median(ours)), "general": float(np.median(general)),
            "casadi_c": float(np.median(theirs)), "per_cycle": per_cycle, "operations": operations(function),
            "ratio": float(np.median(ratios)), "ratio_low": float(ratios.min()), "ratio_high": float(ratios.max())}


def no_per_sample(name: str, folder: Path, rounds: int) -> dict[str, float]:
    """Microseconds per NO sample (10 LM steps): the numba NO and the exported C NO."""
    _, motion_plan, y, harness, lines = no_harness(PAPER[name], folder)
    numba_us, c_us = [], []
    for _ in range(rounds):  # interleaved
        numba_us.append(numba_no(PAPER[name], motion_plan, y, 10, rounds)[0])
        c_us.append(c_no(harness, lines, 10, rounds)[0])
    return {"numba": float(np.median(numba_us)), "c": float(np.median(c_us))}


def closed_loop_ms(name: str, rounds: int) -> dict[str, dict[str, float]]:
    """Milliseconds per closed-loop run of EL and NO: the Python loop and the compiled one."""
    config = ua.load_config(PAPER[name])
    motion_plan = ua.plan(config)
    plant, x0 = build_plant(config), initial_state(config, motion_plan)
    bound = config.to_si(config.simulation.divergence_bound)
    times: dict[str, dict[str, list[float]]] = {c: {"python": [], "compiled": []} for c in ("el", "no")}
    for controller in times:
        simulate(motion_plan, make_controller(controller, config, motion_plan), plant, x0, bound)  # loaded
    for _ in range(rounds):  # interleaved
        for controller, by in times.items():
            for how, compiled in (("python", False), ("compiled", True)):
                run = make_controller(controller, config, motion_plan)
                t0 = time.perf_counter()
                simulate(motion_plan, run, plant, x0, bound, compiled=compiled)
                by[how].append((time.perf_counter() - t0) * 1e3)
    return {c: {how: float(np.median(t)) for how, t in by.items()} for c, by in times.items()}


def grid_seconds(folder: Path, num: int | None) -> tuple[int, float]:
    """Points and wall time [s] of ``underact sweep`` on the VI-B grid with 2 workers: the shipped 100 x 100,
    or ``num`` x ``num`` of it."""
    sweep = CONFIGS / "sweeps" / "roc_vi_b_fine.yaml"
    text = sweep.read_text()
    if num is not None:  # the shipped file's text with fewer points per axis (its base made absolute)
        text = text.replace("num: 100", f"num: {num}").replace("base: ../", f"base: {CONFIGS}/")
        sweep = folder / "grid.yaml"
        sweep.write_text(text)
    points = (num or 100) ** 2
    subprocess.run([sys.executable, "-m", "underact_cli", "plan", str(PAPER["vi_b"]), "-o", str(folder / "p.h5")],
                   check=True, capture_output=True)  # the plan cached and the kernels loaded: not the grid's time
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "underact_cli", "sweep", str(sweep), "-j", "2", "-o",
                    str(folder / "grid.h5")], check=True, capture_output=True)
    return points, time.perf_counter() - t0


def main() -> None:
    out = Bench(__doc__, lambda parser: parser.add_argument("--no-grid", action="store_true",
                                                            help="without the grid of part 3"))
    rounds = out.pick(ROUNDS, 1)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        kernels = {name: kernel(name, folder, out.pick(KERNEL_ROUNDS, 1), out.pick(10_000, 200),
                                "-O0" if out.quick else "-O3") for name in PAPER}
        nos = {}
        for name in PAPER:
            (folder / name).mkdir()
            nos[name] = no_per_sample(name, folder / name, out.pick(3, 1))
        loops = {name: closed_loop_ms(name, rounds) for name in PAPER}
        grid = None if out.args.no_grid else grid_seconds(folder, 3 if out.quick else None)
    for name in PAPER:
        out.figure(f"kernel_vs_casadi_c_{name}", kernels[name]["ratio"])
        out.figure(f"kernel_vs_casadi_c_lowest_{name}", kernels[name]["ratio_low"])
        out.figure(f"kernel_vs_casadi_c_highest_{name}", kernels[name]["ratio_high"])
        out.figure(f"kernel_vs_operations_per_cycle_{name}", kernels[name]["ours"] / kernels[name]["per_cycle"])
        out.figure(f"kernel_general_vs_own_{name}", kernels[name]["general"] / kernels[name]["ours"])
        out.figure(f"no_numba_vs_c_{name}", nos[name]["numba"] / nos[name]["c"])
        for c, t in loops[name].items():
            out.figure(f"closed_loop_python_vs_compiled_{c}_{name}", t["python"] / t["compiled"])
    if grid is not None:
        out.figure("grid_points", grid[0])
        out.figure("grid_seconds", grid[1])
    out.line(f"medians of interleaved rounds ({out.pick(KERNEL_ROUNDS, 1)} for the kernels, {rounds} else); ratios "
             "ours / theirs, the kernels' the median of the rounds' ratios (their range in brackets)")
    out.line(f"1. f^[m_S], A, S [us per call]  {'ours':>6} {'general':>8} {'CasADi C':>9} {'ops/cycle':>10} "
             f"{'ops':>7} {'ours/C':>18} {'general/ours':>12}")
    for name, k in kernels.items():
        out.line(f"   {name:<28} {k['ours']:>6.1f} {k['general']:>8.1f} {k['casadi_c']:>9.1f} "
                 f"{k['per_cycle']:>10.1f} {k['operations']:>7} {k['ratio']:>5.2f}x "
                 f"[{k['ratio_low']:.2f}-{k['ratio_high']:.2f}] {k['general'] / k['ours']:>11.2f}x")
    out.line(f"2. NO per sample, 10 LM steps [us] {'numba':>7} {'C':>8} {'numba/C':>8}")
    for name, t in nos.items():
        out.line(f"   {name:<31} {t['numba']:>7.0f} {t['c']:>8.0f} {t['numba'] / t['c']:>7.2f}x")
    out.line(f"3. one closed-loop run [ms]          {'Python':>7} {'compiled':>8} {'Python/compiled':>15}")
    for name, by in loops.items():
        for c, t in by.items():
            out.line(f"   {name} {c:<27} {t['python']:>7.2f} {t['compiled']:>8.2f} "
                     f"{t['python'] / t['compiled']:>14.2f}x")
    if grid is not None:
        out.line(f"   {grid[0]:,}-point VI-B grid of EL and NO on 2 workers: {grid[1]:.1f} s "
                 f"({2 * grid[0] / grid[1]:.0f} closed loops per second)")
    out.done()


if __name__ == "__main__":
    main()
