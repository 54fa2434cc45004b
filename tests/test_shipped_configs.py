"""The shipped configs as package data: `underact init` lists and copies them (a sweep with its base), every
command takes one by name, and both work from an installed wheel outside the repository."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import underact_cli as ua
from underact_cli.cli.shipped import SHIPPED, find_shipped, shipped_configs

from .conftest import CONFIGS, ROOT, invoke, one_line


def test_every_config_of_the_repository_is_shipped_and_named_by_its_path():
    repository = {p.relative_to(CONFIGS).with_suffix("").as_posix() for p in CONFIGS.rglob("*.yaml")}
    assert set(shipped_configs()) == repository and "sweeps/roc_vi_b" in repository
    assert find_shipped("roc_vi_b") == find_shipped("sweeps/roc_vi_b.yaml") == SHIPPED / "sweeps" / "roc_vi_b.yaml"
    assert find_shipped("nothing") is None


def test_init_copies_a_sweep_with_its_base_so_that_it_validates_where_it_lands(tmp_path):
    proc = invoke("init", "roc_vi_b", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    sweep, base = tmp_path / "sweeps" / "roc_vi_b.yaml", tmp_path / "paper_vi_b_2link.yaml"
    assert sweep.read_text() == (CONFIGS / "sweeps" / "roc_vi_b.yaml").read_text()
    assert base.read_text() == (CONFIGS / "paper_vi_b_2link.yaml").read_text()
    assert ua.load_config(base).name == "paper_vi_b_2link"
    checked = invoke("validate", str(sweep))
    assert checked.returncode == 0 and "a sweep of 121 points, every one valid" in checked.stdout
    again = invoke("init", "roc_vi_b", str(tmp_path))
    assert one_line(again) == f"error: {sweep}: exists; pass --overwrite to replace it"
    assert invoke("init", "roc_vi_b", str(tmp_path), "--overwrite").returncode == 0


def test_init_lists_the_shipped_configs_and_refuses_an_unknown_name():
    listed = invoke("init")
    assert listed.returncode == 0
    for name in shipped_configs():
        assert name in listed.stdout
    assert one_line(invoke("init", "paper_vi_c")) == \
        "error: paper_vi_c: no shipped config of that name; `underact init` lists them"


def test_a_command_takes_a_shipped_config_by_name_where_no_file_has_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    proc = invoke("validate", "paper_vi_b_2link")
    assert proc.returncode == 0 and f"# {CONFIGS.resolve() / 'paper_vi_b_2link.yaml'}: valid" in proc.stdout
    mine = tmp_path / "paper_vi_b_2link"  # a file of that name comes first
    mine.write_text(yaml.safe_dump({"name": "mine"}))
    assert "robot" in one_line(invoke("validate", "paper_vi_b_2link"))


@pytest.mark.slow
def test_init_and_a_shipped_config_by_name_work_from_an_installed_wheel(tmp_path):
    """The wheel built from the repository, installed into a folder of its own (its dependencies this
    environment's), run from a folder outside the repository."""
    import shutil

    wheels, site, source = tmp_path / "wheels", tmp_path / "site", tmp_path / "source"
    # a copy of the repository's tracked files: building in the checkout would leave build/ there
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode:
        pytest.skip("needs the repository's git checkout")
    for name in tracked.stdout.splitlines():
        target = source / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if (ROOT / name).is_symlink():
            target.symlink_to(os.readlink(ROOT / name))
        else:
            shutil.copy2(ROOT / name, target)
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(source)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    (wheel,) = wheels.glob("underact-*.whl")
    install = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site),
                              str(wheel)], capture_output=True, text=True, timeout=600)
    assert install.returncode == 0, install.stderr
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = os.environ | {"PYTHONPATH": str(site)}

    def underact(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "underact_cli", *args], capture_output=True, text=True,
                              cwd=work, env=env, timeout=300)

    located = subprocess.run([sys.executable, "-c", "import underact_cli; print(underact_cli.__file__)"],
                             capture_output=True, text=True, cwd=work, env=env)
    assert Path(located.stdout.strip()).is_relative_to(site), located.stdout
    assert underact("init", "paper_vi_b_2link").returncode == 0
    assert (work / "paper_vi_b_2link.yaml").read_text() == (CONFIGS / "paper_vi_b_2link.yaml").read_text()
    checked = underact("validate", "mu_vi_b")
    assert checked.returncode == 0 and "a sweep of 11 points, every one valid" in checked.stdout, checked.stderr
    assert str(site) in checked.stdout


def test_no_shipped_config_plans_against_the_clock():
    """Every shipped experiment config (and every sweep's base) leaves planning.time_budget unset: its searches
    end on counts, so its plan is the machine's speed's no more than its load's
    (test_planning.py::test_a_plan_is_the_same_on_a_machine_of_any_speed_and_a_time_budget_that_cut_it_says_so)."""
    for name in shipped_configs():
        path = find_shipped(name)
        if "base" in yaml.safe_load(path.read_text()):
            continue  # a sweep: its base is a shipped config, checked as one
        assert ua.load_config(path).planning.time_budget is None, name
