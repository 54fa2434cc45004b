"""Shared fixtures and helpers: robots of the paper's kind, the shipped plans, the command line, the documented
file layout."""

from __future__ import annotations

import functools
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from underact_cli.core.models import CartPole, Link, PlanarArm
from underact_cli.runtime.plan_cache import ENVIRONMENT

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def random_arm(n: int, rng: np.random.Generator, input_mode: str = "torque", gravity: float = 0.0,
               friction: bool = True, offset: bool = True) -> PlanarArm:
    """An n-link arm with random plausible parameters; joint 1 active, joint n-1 active for n >= 4; with
    ``offset``, centres of mass off the links' lines (by up to a fifth of the length, either side)."""
    links = []
    for i in range(n):
        length = rng.uniform(0.2, 0.5)
        mass = rng.uniform(0.3, 2.0)
        links.append(Link(length=length, mass=mass, com=rng.uniform(0.3, 0.7) * length,
                          inertia=mass * length**2 / 12 * rng.uniform(0.5, 1.5),
                          active=(i == 0 or (n >= 4 and i == n - 2)),
                          viscous=rng.uniform(0.0, 0.05) if friction else 0.0,
                          dry=rng.uniform(0.0, 0.1) if friction else 0.0,
                          com_offset=rng.uniform(-0.2, 0.2) * length if offset else 0.0))
    return PlanarArm(tuple(links), friction_smoothing=0.05, gravity=gravity, input_mode=input_mode)


def cart_pole(input_mode: str = "torque") -> CartPole:
    return CartPole(cart_mass=1.0, pole_mass=0.3, pole_com=0.25, pole_inertia=0.006, pole_length=0.5,
                    cart_viscous=0.1, cart_dry=0.2, pole_viscous=0.002, pole_dry=0.01, input_mode=input_mode)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@functools.cache
def paper_plan(name: str):
    """The shipped config ``name`` and its plan, planned once per test session."""
    import underact_cli as ua

    config = ua.load_config(CONFIGS / name)
    return config, ua.plan(config)


# -- the command line ------------------------------------------------------------------
def run_cli(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``underact ARGS`` in a fresh process (in the environment ``env``, else this one), its output captured."""
    return subprocess.run([sys.executable, "-m", "underact_cli", *args], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


def invoke(*args: str) -> subprocess.CompletedProcess:
    """``underact ARGS`` run in this process (:func:`underact_cli.cli.app.run`): as :func:`run_cli` without an
    interpreter's start, for the many cases that fail before any work. An exception that escapes the
    command line shows as the traceback it would print."""
    import contextlib
    import io
    import traceback

    from underact_cli.cli.app import run

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = run(list(args))
        except BaseException:  # noqa: BLE001 (the failure the tests look for)
            traceback.print_exc(file=err)
            code = 1
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def listing(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden and temporary ones too) with its content, and every folder."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(folder.rglob("*"))}


@contextmanager
def leaves_nothing(folder: Path) -> Iterator[None]:
    """The block adds, removes or changes no file or folder under ``folder``."""
    before = listing(folder)
    yield
    after = listing(folder)
    assert after == before, f"left behind or changed: {sorted(set(after) ^ set(before)) or 'a file changed'}"


def assert_one_line_error(proc: subprocess.CompletedProcess, *fragments: str) -> None:
    """A non-zero exit with one line on stderr, no traceback, holding every fragment."""
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def error_line(proc: subprocess.CompletedProcess, returncode: int = 2) -> str:
    """The one ``error:`` line of a command that failed with ``returncode`` and no traceback, among at most
    three lines on stderr (a sweep's progress bar prints its last state before it)."""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error:")]
    assert proc.returncode == returncode and len(errors) == 1 and len(lines) <= 3, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr
    return errors[0]


def assert_kept_as_said(line: str, out: Path) -> None:
    """What a sweep that stopped early says it kept is there: ``the N completed points are in OUT`` (a sweep file
    of N done points) or ``... are kept in OUT.parts`` (N journaled points), each with ``continue with
    --resume``; or ``interrupted after OUT was written`` (every point done); or ``nothing was written`` (``no
    result file was written``: stopped before the sweep began) and neither the file nor its journal exists
    (but a file that was there before, which it then says is as it was)."""
    import re

    import h5py

    parts = out.with_name(out.name + ".parts")
    if line == f"error: interrupted after {out} was written":  # the interrupt landed once all was done
        with h5py.File(out, "r") as f:
            assert f["points/done"][()].all(), line
        assert not parts.exists(), line
        return
    if "nothing was written" in line or line == "error: interrupted; no result file was written":
        assert not parts.exists() and "--resume" not in line, line
        assert out.exists() == line.endswith(f"{out} is as it was"), line
        return
    found = re.search(r"the (\d+) completed points are (in|kept in) (\S+): continue with --resume$", line)
    assert found, line
    count, where = int(found[1]), Path(found[3])
    if found[2] == "in":
        assert where == out
        with h5py.File(out, "r") as f:
            assert int(f["points/done"][()].sum()) == count, line
    else:
        assert where == parts and len(list(parts.glob("point_*.pkl"))) == count, line


def assert_shown(cell: str, value: float, decimals: int = 2) -> None:
    """A final error as the tables show it: to the decimals, or where that would read as zero in two
    significant digits (never ``-0.00`` for a result of 3e-9); ``-`` where the run has none."""
    if not np.isfinite(value):
        assert cell == "-"
    elif abs(value) >= 0.5 * 10.0**-decimals:
        assert cell == f"{value:.{decimals}f}"
    else:
        assert float(cell) == pytest.approx(value, rel=0.05) and (value == 0 or "e" in cell), (cell, value)


def one_line(proc: subprocess.CompletedProcess, returncode: int = 2) -> str:
    """The one line on stderr of a command that failed with ``returncode`` and no traceback."""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == returncode and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


# -- the documented HDF5 layout ----------------------------------------------------------
SECTIONS = {"plan": "## Datasets of a plan file", "simulation": "## Additional datasets of a simulation file",
            "sweep": "## Datasets of a sweep file"}


def documented_datasets(section: str = "plan") -> dict[str, str]:
    """Dataset -> shape expression from one section's table of docs/hdf5_layout.md."""
    text = (ROOT / "docs" / "hdf5_layout.md").read_text()
    text = text.split(SECTIONS[section], 1)[1].split("\n## ", 1)[0]
    return dict(re.findall(r"^\| `(/[\w/{}]+)` \| (\([^)]*\)) \|", text, flags=re.M))


def shape_of(expr: str, sizes: dict[str, int]) -> tuple[int, ...]:
    """A documented shape expression, ``(N + 1, nx)``, evaluated for the given sizes."""
    return tuple(eval(expr, {}, dict(sizes)) if expr != "()" else ())  # noqa: S307 (our own doc)



def pytest_configure(config: pytest.Config) -> None:
    """In the process that starts the run: the compiled kernels loaded (compiled on a fresh checkout, once,
    before the xdist workers start, instead of by each worker and each early command line at once), and one plan
    cache for the whole run (:mod:`underact_cli.runtime.plan_cache`), inherited by the workers and by every command line
    a test starts, so each motion is planned once. A run in an environment that names a cache uses that one.

    In every process (the workers too): a Ctrl-C interrupts, as in a terminal. A run started in the background
    of a shell without job control inherits SIGINT ignored, and so would every command line a test starts and
    then interrupts; a Python handler instead is reset to the default at their start."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if hasattr(config, "workerinput"):
        return
    _load_kernels()
    if os.environ.get(ENVIRONMENT):
        return
    folder = tempfile.mkdtemp(prefix="underact-plan-cache-")
    os.environ[ENVIRONMENT] = folder
    config.add_cleanup(lambda: shutil.rmtree(folder, ignore_errors=True))


#: The compiled entry points other than the rollout and the LM iterations, each called once; run by a second
#: process while this one compiles those two (the longest, one after the other: the iterations call the rollout).
_OTHER_KERNELS = """
import numpy as np
from underact_cli.core import kernels
from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.models import CartPole

model = DiscreteModel(CartPole(1.0, 0.3, 0.25, 0.006, 0.5, input_mode="acceleration"), 0.02, 2)
x = np.zeros(4)
model.continuous_jacobians(x, np.zeros(1))
model.inverse_dynamics(x, np.zeros(2))
model.distance(x, x)
kernels.gain_correction(np.zeros((3, 4)), x, x, np.zeros(3))
kernels.regularized_solve(np.eye(4, 5), 1, np.zeros((4, 1)), 0.1, np.zeros(4))
"""


def _load_kernels() -> None:
    """Every compiled kernel called once (numba compiles it and writes its cache, or loads the cache), in two
    processes at once."""
    from underact_cli.core.discretization import DiscreteModel

    others = subprocess.Popen([sys.executable, "-c", _OTHER_KERNELS], cwd=ROOT)
    model = DiscreteModel(cart_pole("acceleration"), 0.02, 2)
    x, u = np.zeros(4), np.zeros((3, 1))
    model.rollout(x, u)
    model.lm_solve(x, u, x, 0.1, 1)
    if others.wait() != 0:
        raise RuntimeError("compiling the kernels failed (see above)")


def without_plan_cache() -> dict[str, str]:
    """This process's environment without the plan cache: for a command line whose planning is what a test
    times or interrupts."""
    return {k: v for k, v in os.environ.items() if k != ENVIRONMENT}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Tests marked ``long`` first (a stable sort): the parallel workers then end on short tests and
    finish together."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


def damaged_copies(path: Path, tmp_path: Path):
    """Copies of an HDF5 file, each with one dataset deleted or cut by its last row: yields
    ``(dataset, damage, copy)`` (one copy file, rewritten for each)."""
    import shutil

    import h5py

    names: list[str] = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) and obj.ndim else None)
    copy = tmp_path / f"damaged_{path.name}"
    for name in names:
        for damage in ("deleted", "cut"):
            shutil.copyfile(path, copy)
            with h5py.File(copy, "r+") as f:
                data = f[name][()]
                del f[name]
                if damage == "cut":
                    f[name] = data[:-1]
            yield name, damage, copy
