"""Bad input on the command line, end to end: every case exits with 2 and one line on stderr naming the
file and the key, the option or the dataset; no traceback; nothing written or left behind.

The config keys are in test_config.py (``BAD_FILES``, ``BAD_OVERRIDES``), damaged result files in
test_report.py and test_sweep.py, faults (a full disk, signals) in test_faults.py.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import h5py
import pytest

from underact_cli.storage import save_plan

from .conftest import CONFIGS, invoke, leaves_nothing, one_line, paper_plan

CONFIG = str(CONFIGS / "paper_vi_b_2link.yaml")
SWEEP = str(CONFIGS / "sweeps" / "mu_vi_b.yaml")


def _write(name: str, content: bytes) -> Callable[[Path], str]:
    def make(folder: Path) -> str:
        (folder / name).write_bytes(content)
        return str(folder / name)
    return make


def _alias_bomb() -> bytes:
    """Nine levels of nine YAML aliases each: 9^9 strings if expanded."""
    lines = ['l0: &l0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 9)]
    return ("\n".join(lines) + "\n").encode()


def _plan_file(folder: Path) -> str:
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    path = folder / "plan.h5"
    save_plan(path, config, CONFIG, plan)
    return str(path)


def _plan_file_with(edit: Callable[[h5py.File], None]) -> Callable[[Path], str]:
    def make(folder: Path) -> str:
        path = _plan_file(folder)
        with h5py.File(path, "r+") as f:
            edit(f)
        return path
    return make


def _replace(name: str, value: object) -> Callable[[h5py.File], None]:
    def edit(f: h5py.File) -> None:
        del f[name]
        f[name] = value
    return edit


def _folder(folder: Path) -> str:
    (folder / "a_folder").mkdir()
    return str(folder / "a_folder")


#: id -> (the arguments, given the folder of the case's files and a maker of a file there; the fragments
#: of the one line)
CASES: dict[str, tuple[Callable[[Path], list[str]], tuple[str, ...]]] = {
    # files that are not an experiment config
    "an empty config file": (lambda d: ["plan", _write("empty.yaml", b"")(d)],
                             ("empty.yaml: the top level must be a mapping",)),
    "a binary config file": (lambda d: ["plan", _write("bin.yaml", b"\xff\xfe\x00\x01")(d)],
                             ("bin.yaml: not a text file (byte 0 is not UTF-8)",)),
    "a folder as the config": (lambda d: ["plan", _folder(d)], ("a_folder: is a directory, not a YAML file",)),
    "a tab in the indentation": (lambda d: ["plan", _write("tab.yaml", b"name: x\n\trobot: 1\n")(d)],
                                 ("tab.yaml: line 2, column 1: invalid YAML",)),
    "a YAML alias bomb": (lambda d: ["plan", _write("bomb.yaml", _alias_bomb())(d)],
                          ("bomb.yaml: name: Field required",)),
    "an HDF5 file as the config": (lambda d: ["plan", _plan_file(d)], ("plan.h5: not a text file",)),
    "a sweep file to plan": (lambda d: ["plan", SWEEP], ("mu_vi_b.yaml: a sweep file (it has base:)",
                                                         "run it with underact sweep")),
    "a config to sweep": (lambda d: ["sweep", CONFIG], ("paper_vi_b_2link.yaml: an experiment config",)),
    "a missing sweep file": (lambda d: ["sweep", str(d / "none.yaml")], ("none.yaml: no such file",)),
    # the command line itself
    "a word for the workers": (lambda d: ["plan", CONFIG, "-j", "abc"],
                               ("underact plan: Invalid value for '--workers' / '-j'", "see underact plan --help")),
    "negative workers": (lambda d: ["sweep", SWEEP, "-j", "-3"], ("-j/--workers: at least 1 worker process, got -3",)),
    "an unknown option": (lambda d: ["simulate", CONFIG, "--bogus"], ("underact simulate: No such option: --bogus",)),
    "a missing argument": (lambda d: ["report"], ("underact report: Missing argument",)),
    "an unknown command": (lambda d: ["plna", CONFIG], ("No such command 'plna'. Did you mean 'plan'?",)),
    "an unknown report format": (lambda d: ["report", _plan_file(d), "--format", "xml"],
                                 ("--format: expected one of table, markdown, json, csv (got 'xml')",)),
    "an empty controller in the list": (lambda d: ["simulate", CONFIG, "--controllers", "ff,,el"],
                                        ("--controllers: unknown controller ''",)),
    "an unknown executor": (lambda d: ["sweep", SWEEP, "--executor", "mpi"], ("--executor: expected local or dask",)),
    "a scheduler without dask": (lambda d: ["sweep", SWEEP, "--scheduler", "tcp://h:1"],
                                 ("--scheduler: needs --executor dask",)),
    "a connect timeout without a scheduler": (
        lambda d: ["sweep", SWEEP, "--executor", "dask", "--connect-timeout", "3"],
        ("--connect-timeout: needs --scheduler",)),
    "brackets in a file name": (lambda d: ["report", str(d / "[b]x.h5")], ("[b]x.h5: no such file",)),
    # result files
    "a config to report": (lambda d: ["report", CONFIG], ("paper_vi_b_2link.yaml: not an HDF5 file",)),
    "a truncated result file": (lambda d: ["report", _write("cut.h5", Path(_plan_file(d)).read_bytes()[:2000])(d)],
                                ("cut.h5: not an HDF5 file",)),
    "a folder to report": (lambda d: ["report", _folder(d)], ("a_folder: not an HDF5 file",)),
    "a stored config that is not YAML": (lambda d: ["report", _plan_file_with(_replace("config", "robot: [1,"))(d)],
                                         ("plan.h5:/config: not valid YAML",)),
    "a stored config that is not valid": (lambda d: ["simulate", CONFIG, "--plan", _plan_file_with(
        _replace("config", "name: x\n"))(d)], ("plan.h5:/config: robot: Field required",)),
    "a file of another kind as the plan": (lambda d: ["simulate", CONFIG, "--plan", _plan_file_with(
        lambda f: f.attrs.__setitem__("kind", "sweep"))(d)], ("plan.h5: a sweep file; expected a plan or simulation",)),
    "a plan of another motion": (lambda d: ["simulate", CONFIG, "--set", "motion.goal=[80, 45]", "--plan",
                                            _plan_file(d)], ("plan.h5", "motion.goal")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_command_line_input_is_one_line_and_leaves_nothing(case, tmp_path):
    make_args, fragments = CASES[case]
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    args = make_args(inputs)
    with leaves_nothing(tmp_path):
        proc = invoke(*args, *(("-o", str(tmp_path / "out.h5")) if args[0] in ("plan", "simulate", "sweep") else ()))
    line = one_line(proc)
    for fragment in fragments:
        assert fragment in line, (fragment, line)


def test_a_usage_error_in_a_fresh_process_is_one_line_too():
    """The console script's own entry (``main``), not only :func:`~underact_cli.cli.app.run`."""
    proc = subprocess.run([shutil.which("underact") or "underact", "plan", CONFIG, "-j", "abc"], capture_output=True,
                          text=True, timeout=120)
    assert "Invalid value for '--workers'" in one_line(proc)


# -- outputs that cannot be written ------------------------------------------------------
@pytest.fixture
def immutable(tmp_path):
    """A folder that not even root may write into (``chattr +i``); skipped where that cannot be set."""
    folder = tmp_path / "immutable"
    folder.mkdir()
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(folder)],
                                                         capture_output=True).returncode != 0:
        pytest.skip("needs chattr +i (root on a file system with attributes)")
    yield folder
    subprocess.run(["chattr", "-i", str(folder)], check=True)


@pytest.mark.parametrize("args", [["plan", CONFIG, "-o", "{d}/o.h5"], ["simulate", CONFIG, "-o", "{d}/o.h5"],
                                  ["sweep", SWEEP, "-o", "{d}/s.h5"], ["report", CONFIG, "--plots", "{d}/figures"]],
                         ids=["plan", "simulate", "sweep", "report --plots"])
def test_an_output_in_an_immutable_folder_is_refused_before_any_work(args, immutable, tmp_path):
    with leaves_nothing(tmp_path):
        proc = invoke(*(a.format(d=immutable) for a in args))
    assert f"cannot write into {immutable} (Operation not permitted)" in one_line(proc)
