"""``underact export``: the C controllers compute what the Python controllers computed.

The truth is the simulation file: each run's stored measurements ``/runs/{c}/y`` are piped through the
exported driver, whose inputs must be the stored ``/runs/{c}/u`` (FF and EL to 1e-12 of the inputs' size,
NO to 1e-6). The kernels use strict IEEE arithmetic and the C the same loops, so the C reproduces them to
the last bit where it is compiled without fused multiply-add (``-ffp-contract=off``, what ``cc -std=c99``
does on x86-64); the model test checks that bit for bit. NO's replay needs it: its prediction
``x~_k = f(y_{k-1}, u_{k-1})`` feeds each input into the next, and on VI-B one unit of rounding in ``y_0``
grows to differences of the inputs' own size by the end (``test_no_replay_amplifies_rounding``).
"""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.limits import InputLimits
from underact_cli.core.motion_plan import MotionPlan
from underact_cli.export.c_code import render_c
from underact_cli.export.tables import ControllerTables, NOExport
from underact_cli.robots import kind_of
from underact_cli.runtime.experiment import make_controller, run_experiment
from underact_cli.storage import save_simulation

from .conftest import (
    CONFIGS,
    cart_pole,
    invoke,
    leaves_nothing,
    one_line,
    paper_plan,
    random_arm,
)

CC = shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
#: The exported README's build flags, and no fused multiply-add (the default of cc -std=c99 on x86-64)
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off"]
TOLERANCE = {"ff": 1e-12, "el": 1e-12, "no": 1e-6}  # relative to the run's largest input


def compile_c(folder: Path, *extra: str, shared: bool = False) -> Path:
    """Compile every ``.c`` of ``folder`` (the driver, or a shared library without it); fail on any warning."""
    sources = sorted(str(p) for p in folder.glob("*.c") if not (shared and p.name == "ua_example.c"))
    out = folder / ("libua.so" if shared else "ua_example")
    flags = ["-shared", "-fPIC"] if shared else []
    proc = subprocess.run([CC, *CFLAGS, *flags, *sources, *extra, "-lm", "-o", str(out)], capture_output=True,
                          text=True)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr
    return out


def measurement_lines(y: np.ndarray) -> str:
    return "".join(f"{k} " + " ".join(repr(float(v)) for v in row) + "\n" for k, row in enumerate(y))


def pipe(driver: Path, controller: str, y: np.ndarray) -> subprocess.CompletedProcess:
    return subprocess.run([str(driver), controller], input=measurement_lines(y), capture_output=True, text=True,
                          timeout=120)


def simulation_file(name: str, folder: Path, config=None, motion_plan=None) -> Path:
    """A simulation file of the shipped config ``name`` (planned once per session), or of ``config``."""
    shipped, shipped_plan = paper_plan(name)
    config, motion_plan = config or shipped, motion_plan or shipped_plan
    result = run_experiment(config, motion_plan, ["ff", "el", "no"])
    path = folder / f"{config.name}.h5"
    save_simulation(path, config, str(CONFIGS / name), motion_plan, result.plant, result.x0, list(result.runs.values()))
    return path


def replayed(path: Path, driver: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """For each run of the file: the stored inputs and the driver's, over the samples the run had."""
    out = {}
    with h5py.File(path, "r") as f:
        for c in f["runs"]:
            y, u = f[f"runs/{c}/y"][()], f[f"runs/{c}/u"][()]
            ran = int(np.sum(np.all(np.isfinite(u), axis=1)))  # a diverged run stops
            proc = pipe(driver, c, y[:ran])
            assert proc.returncode == 0 and not proc.stderr, proc.stderr
            out[c] = u[:ran], np.loadtxt(proc.stdout.splitlines(), ndmin=2)
    return out


def assert_reproduced(path: Path, driver: Path) -> None:
    runs = replayed(path, driver)
    assert sorted(runs) == ["el", "ff", "no"]
    for c, (stored, exported) in runs.items():
        assert exported.shape == stored.shape and len(stored) > 10, c
        np.testing.assert_allclose(exported, stored, rtol=0, atol=TOLERANCE[c] * np.abs(stored).max(), err_msg=c)


# -- the shipped configs, end to end ---------------------------------------------------------------
@needs_cc
@pytest.mark.slow
@pytest.mark.long
@pytest.mark.parametrize("name", ["paper_vi_b_2link.yaml", "paper_vi_a_3link.yaml", "cart_pole_transfer.yaml"])
def test_exported_c_gives_the_stored_inputs_from_the_stored_measurements(name, tmp_path):
    path = simulation_file(name, tmp_path)
    out = tmp_path / "controller"
    proc = invoke("export", str(path), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    runs = [f"{kind}_{c}.txt" for kind in ("inputs", "measured") for c in ("el", "ff", "no")]
    assert sorted(p.name for p in out.iterdir()) == ["README.md", *runs, "ua_controller.c", "ua_controller.h",
                                                     "ua_example.c"]
    driver = compile_c(out)
    assert_reproduced(path, driver)
    for c in ("ff", "el", "no"):  # the check the exported README gives: the runs beside the sources, as text
        proc = subprocess.run([str(driver), c], stdin=(out / f"measured_{c}.txt").open(), capture_output=True,
                              text=True)
        assert proc.stdout == (out / f"inputs_{c}.txt").read_text(), c


@needs_cc
@pytest.mark.slow
def test_limits_fixed_damping_and_the_papers_start_in_c_as_in_python(tmp_path):
    """The settings the shipped configs leave at their defaults: an input limit that binds (EL saturates, NO's
    steps are projected), the paper's fixed mu_NO and its eq. (19) start always."""
    config, motion_plan = paper_plan("paper_vi_b_2link.yaml")
    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", ["robot.input_limit=10", "controllers.no.damping=fixed",
                                                               "controllers.no.start=el", "name=limited"])
    limited = MotionPlan.from_feedforward(config.build_robot(), config.build_timing(),
                                          replace(motion_plan.feedforward, limits=InputLimits(np.array([10.0]))),
                                          config.controllers.el.mu, config.controllers.el.G)
    path = simulation_file("paper_vi_b_2link.yaml", tmp_path, config, limited)
    with h5py.File(path, "r") as f:
        assert f["runs/el"].attrs["clipped"] > 0 and np.abs(f["runs/no/u"][()]).max() == 10.0  # the limit binds
    out = tmp_path / "controller"
    assert invoke("export", str(path), "-o", str(out)).returncode == 0
    assert_reproduced(path, compile_c(out))


@pytest.mark.slow
def test_no_replay_amplifies_rounding():
    """Why NO is compared to the last bit: one unit of rounding in y_0 moves NO's last inputs by their own size."""
    config, motion_plan = paper_plan("paper_vi_b_2link.yaml")
    y = run_experiment(config, motion_plan, ["no"]).runs["no"].y

    def inputs(y):
        controller = make_controller("no", config, motion_plan)
        return np.array([controller.step(k, y[k]) for k in range(len(y) - 1)])

    nudged = y.copy()
    nudged[0, 1] = np.nextafter(nudged[0, 1], 1.0)
    moved = np.abs(inputs(nudged) - inputs(y)).max(axis=1) / np.abs(inputs(y)).max()
    assert moved[0] < 1e-12 and moved[-12:].max() > 1e-2


# -- the model, bit for bit ---------------------------------------------------------------------
def _tables(robot, m_S: int = 3, n_sub: int = 2, limits: InputLimits | None = None) -> ControllerTables:
    """The tables of a motion at rest (enough for the model's functions), for any robot."""
    model = DiscreteModel(robot, 0.01, 3)
    N, nx, n_u = m_S * n_sub, model.nx, model.n_u
    lower, upper = (limits or InputLimits()).bounds(n_u)
    timing = {"T": 0.01 * m_S, "m": n_sub, "a": 1, "m_S": m_S, "T_S": 0.01, "n_samples": N, "n_sub_intervals": n_sub}
    return ControllerTables("test", "a test motion", {"kind": kind_of(robot).name, "input": robot.input_mode},
                            model.model_arguments,
                            robot.kernel_param_names(), 3, model.h, timing, np.zeros((N, n_u)),
                            np.zeros((N + 1, nx)), np.zeros((n_sub, m_S * n_u, nx)), lower, upper,
                            NOExport(0.01, 10, True, True, 1e-10, 10.0, None))


ROBOTS = {
    "2-link torque": lambda rng: random_arm(2, rng),
    "2-link torque, gravity, motors' rotors": lambda rng: replace(random_arm(2, rng, gravity=9.81),
                                                                  motor_inertia=6e-5, gear_ratio=6.0),
    "3-link acceleration, gravity": lambda rng: random_arm(3, rng, "acceleration", gravity=9.81),
    "4-link two active, torque": lambda rng: random_arm(4, rng),
    "4-link two active, acceleration": lambda rng: random_arm(4, rng, "acceleration"),
    "cart-pole torque": lambda rng: cart_pole("torque"),
    "cart-pole acceleration": lambda rng: cart_pole("acceleration"),
}


def _library(tables: ControllerTables, folder: Path) -> ctypes.CDLL:
    folder.mkdir()
    for name, text in render_c(tables).items():
        (folder / name).write_text(text)
    (folder / "state_size.c").write_text('#include <stddef.h>\n#include "ua_controller.h"\n'
                                         "size_t state_size(void) { return sizeof(ua_state); }\n")
    lib = ctypes.CDLL(str(compile_c(folder, shared=True)))
    lib.state_size.restype = ctypes.c_size_t
    return lib


@needs_cc
@pytest.mark.parametrize("robot", ROBOTS, ids=str)
def test_c_model_is_the_kernels_to_the_bit(robot, rng, tmp_path):
    """ua_predict against DiscreteModel.step at random states and inputs, for each model and input mode."""
    model_robot = ROBOTS[robot](rng)
    tables = _tables(model_robot)
    lib = _library(tables, tmp_path / "lib")
    state = ctypes.create_string_buffer(lib.state_size())
    lib.ua_init(state)
    model = DiscreteModel(model_robot, 0.01, 3)
    vec = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
    lib.ua_predict.argtypes = [ctypes.c_char_p, vec, vec, vec]
    for _ in range(20):
        x, u = rng.normal(size=model.nx), rng.normal(size=model.n_u) * 3
        got = np.empty(model.nx)
        assert lib.ua_predict(state, x, u, got) == 0
        np.testing.assert_array_equal(got, model.step(x, u))


@needs_cc
def test_every_kind_of_robot_and_setting_compiles_without_warnings(rng, tmp_path):
    """-Wall -Wextra -Werror -pedantic on each model, input mode, limits and NO setting."""
    variants = [_tables(ROBOTS[r](rng)) for r in ROBOTS]
    base = variants[0]
    variants += [replace(base, no=replace(base.no, adaptive=False, guarded=False)),
                 replace(base, lower=np.array([-2.0]), upper=np.array([2.0]))]
    for i, tables in enumerate(variants):
        folder = tmp_path / f"v{i}"
        folder.mkdir()
        for name, text in render_c(tables).items():
            (folder / name).write_text(text)
        compile_c(folder)


# -- the driver, the JSON and the command's errors ---------------------------------------------------------------
@pytest.fixture(scope="module")
def vi_b_file(tmp_path_factory) -> Path:
    return simulation_file("paper_vi_b_2link.yaml", tmp_path_factory.mktemp("vi_b"))


@needs_cc
@pytest.mark.slow
def test_driver_refuses_bad_input_with_one_line(vi_b_file, tmp_path):
    out = tmp_path / "c"
    assert invoke("export", str(vi_b_file), "-o", str(out)).returncode == 0
    driver = compile_c(out)
    y = np.zeros((3, 4))
    cases = {("xx",): (2, "usage"), ("no",): (1, "line 2: expected k and 4 numbers")}
    for args, (code, message) in cases.items():
        text = measurement_lines(y)
        if args == ("no",):
            text = text.replace("1 0.0 0.0 0.0 0.0", "1 0.0 0.0")
        proc = subprocess.run([str(driver), *args], input=text, capture_output=True, text=True)
        assert proc.returncode == code and message in proc.stderr, proc.stderr
    skipped = subprocess.run([str(driver), "no"], input="0 0 0 0 0\n2 0 0 0 0\n", capture_output=True, text=True)
    assert skipped.returncode == 1 and "sample 2: samples out of order" in skipped.stderr
    late = subprocess.run([str(driver), "el"], input="3 0 0 0 0\n", capture_output=True, text=True)
    assert late.returncode == 1 and "samples out of order" in late.stderr  # EL starts a sub-interval at its start
    beyond = subprocess.run([str(driver), "ff"], input="72 0 0 0 0\n", capture_output=True, text=True)
    assert beyond.returncode == 1 and "outside the motion" in beyond.stderr


@pytest.mark.slow
def test_json_holds_the_stored_tables_exactly(vi_b_file, tmp_path):
    assert invoke("export", str(vi_b_file), "-o", str(tmp_path), "--format", "json").returncode == 0
    doc = json.loads((tmp_path / "ua_controller.json").read_text())
    with h5py.File(vi_b_file, "r") as f:
        np.testing.assert_array_equal(doc["u"], f["plan/u_samples"][()])
        np.testing.assert_array_equal(doc["x_hat"], f["plan/x_hat"][()])
        np.testing.assert_array_equal(doc["R"], f["gains/R"][()])
    config, _ = paper_plan("paper_vi_b_2link.yaml")
    args = DiscreteModel(config.build_robot(), 0.032, 4).model_arguments
    np.testing.assert_array_equal(doc["model"]["params"], args.params)
    assert len(doc["model"]["param_names"]) == len(args.params)
    assert doc["model"]["free"] == [1] and doc["model"]["known"] == [0] and doc["limits"]["upper"] == [None]
    assert doc["timing"]["T_S"] == 0.032 and doc["no"]["iterations"] == 10


@pytest.mark.slow
def test_export_errors_are_one_line_and_leave_nothing(vi_b_file, tmp_path):
    sweep = tmp_path / "sweep.h5"
    shutil.copy(vi_b_file, sweep)
    with h5py.File(sweep, "a") as f:  # a file that says it is a sweep
        f.attrs["kind"] = "sweep"
    out = tmp_path / "out"
    with leaves_nothing(tmp_path):
        assert "a sweep file; export takes a plan or simulation file" in one_line(invoke("export", str(sweep), "-o",
                                                                                      str(out)))
        assert "--format: expected one of c, json" in one_line(invoke("export", str(vi_b_file), "-o", str(out), "-f",
                                                                      "fortran"))
        assert "not an HDF5 file" in one_line(invoke("export", str(CONFIGS / "paper_vi_b_2link.yaml"), "-o",
                                                     str(out)))
        assert "the output must be a folder" in one_line(invoke("export", str(vi_b_file), "-o", str(vi_b_file)))
    assert invoke("export", str(vi_b_file), "-o", str(out)).returncode == 0
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    with leaves_nothing(tmp_path):
        assert "exists; pass --overwrite" in one_line(invoke("export", str(vi_b_file), "-o", str(out)))
    assert invoke("export", str(vi_b_file), "-o", str(out), "--overwrite").returncode == 0
    assert {p.name: p.read_bytes() for p in out.iterdir()} == first  # the same motion gives the same files


@needs_cc
@pytest.mark.slow
def test_a_plan_file_exports_the_same_controller_without_runs(vi_b_file, tmp_path):
    from underact_cli.storage import save_plan

    config, motion_plan = paper_plan("paper_vi_b_2link.yaml")
    save_plan(tmp_path / "plan.h5", config, "configs/paper_vi_b_2link.yaml", motion_plan)
    assert invoke("export", str(tmp_path / "plan.h5"), "-o", str(tmp_path / "from_plan")).returncode == 0
    assert invoke("export", str(vi_b_file), "-o", str(tmp_path / "from_simulation")).returncode == 0
    assert sorted(p.name for p in (tmp_path / "from_plan").iterdir()) == ["README.md", "ua_controller.c",
                                                                          "ua_controller.h", "ua_example.c"]
    tables = [(tmp_path / folder / "ua_controller.c").read_text().split("/* the robot's parameters", 1)[1]
              for folder in ("from_plan", "from_simulation")]
    assert tables[0] == tables[1]  # the same model, tables and engine
    driver = compile_c(tmp_path / "from_plan")
    proc = subprocess.run([str(driver), "no"], stdin=(tmp_path / "from_simulation" / "measured_no.txt").open(),
                          capture_output=True, text=True)
    assert proc.stdout == (tmp_path / "from_simulation" / "inputs_no.txt").read_text()
