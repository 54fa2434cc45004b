"""The command line's conventions: --version, -h, choices and examples in the help, ``validate``, status lines."""

from __future__ import annotations

import os

import yaml

from underact_cli import __version__
from underact_cli.cli.progress import compiling_note, sweep_status
from underact_cli.config.experiment import load_config, validate_config
from underact_cli.core import sized_kernels

from .conftest import CONFIGS, invoke, one_line, run_cli

COMMANDS = ("plan", "simulate", "report", "compare", "sweep", "export", "schema", "init", "validate")


def test_version_and_short_help():
    proc = invoke("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"underact {__version__}"
    top = invoke("-h")
    assert top.returncode == 0 and all(command in top.stdout for command in COMMANDS)


def test_every_command_has_short_help_with_an_example():
    for command in COMMANDS:
        proc = invoke(command, "-h")
        assert proc.returncode == 0 and f"Example: underact {command}" in proc.stdout, command


def test_help_shows_choices_metavars_and_default_outputs():
    expected = {"report": ["table|markdown|json|csv", "simulate or sweep", "DIR"],
                "sweep": ["local|dask", "results/NAME_sweep.h5", "SWEEP"],
                "schema": ["[config|sweep]"], "export": ["c|json", "RESULT"],
                "plan": ["results/NAME_plan.h5", "KEY=VALUE", "CONFIG"],
                "simulate": ["results/NAME_simulation.h5", "NAMES"]}
    for command, fragments in expected.items():
        text = " ".join(invoke(command, "--help").stdout.replace("│", " ").split())  # line breaks and boxes undone
        for fragment in fragments:
            assert fragment in text, (command, fragment)


def test_validate_prints_the_resolved_config():
    path = CONFIGS / "paper_vi_b_2link.yaml"
    proc = invoke("validate", str(path), "--set", "timing.m=8")
    assert proc.returncode == 0, proc.stderr
    first, rest = proc.stdout.split("\n", 1)
    assert first == f"# {path}: valid with timing.m=8; resolved"
    resolved = yaml.safe_load(rest)
    assert resolved["planning"]["solver"] == "lm"  # a default the file does not give
    assert validate_config(resolved, "printed") == load_config(path, ["timing.m=8"])


def test_validate_a_sweep_counts_and_checks_its_points(tmp_path):
    proc = invoke("validate", str(CONFIGS / "sweeps" / "roc_vi_b.yaml"))
    assert proc.returncode == 0 and "a sweep of 121 points, every one valid" in proc.stdout.splitlines()[0]
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"name: bad\nbase: {CONFIGS / 'paper_vi_b_2link.yaml'}\ncontrollers: [el]\n"
                   "axes:\n  - key: timing.m\n    values: [6, 0]\n")
    assert "point 1" in one_line(invoke("validate", str(bad)))
    assert "timing.m" in one_line(invoke("validate", str(CONFIGS / "paper_vi_b_2link.yaml"), "--set", "timing.m=0"))


def test_a_cold_kernel_cache_is_announced(tmp_path, monkeypatch):
    """Both caches are asked: numba's of the general kernels and underact's of the robot's own."""
    config = load_config(CONFIGS / "paper_vi_b_2link.yaml")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    monkeypatch.setenv("UNDERACT_CACHE_DIR", str(tmp_path / "underact"))
    assert "compiling the kernels" in compiling_note(config)
    (tmp_path / "numba" / "sub").mkdir(parents=True)
    (tmp_path / "numba" / "sub" / "kernels.rollout-400.py311.nbi").write_bytes(b"")
    assert "compiling the kernels" in compiling_note(config)  # the arm's own kernels are not compiled yet
    own = sized_kernels.cache_folder() / "__pycache__"
    own.mkdir(parents=True, exist_ok=True)
    (own / "k0_m1_f1_k0_i0x.rollout-190.py311.nbi").write_bytes(b"")
    assert compiling_note(config) == ""


def test_a_sweep_says_it_plans_before_its_first_point():
    from underact_cli.sweep.runner import SweepProgress

    note = ": compiling the kernels first"
    assert sweep_status("roc (local, 2 workers)", SweepProgress(0, 121, 0), note) == (
        "roc (local, 2 workers): planning the motion: compiling the kernels first")
    assert sweep_status("roc", SweepProgress(5, 121, 0, resumed=5), "").startswith("roc: planning the motion")
    assert sweep_status("roc", SweepProgress(6, 121, 0, resumed=5), note) == "roc"


def test_flags_show_no_value_type_in_the_help():
    """A flag takes no value: the help shows none after it (typer writes ``<bool>``)."""
    for command in ("", *COMMANDS):
        text = invoke(*([command] if command else []), "--help").stdout
        assert "<bool>" not in text, command
        assert "--help" in text and "-h" in text


def test_shell_completion_is_offered_for_the_usual_shells():
    """Each shell's script, the shell named (typer's switch off its detection from the parent processes, which
    finds none where the tests run detached from a shell)."""
    env = {**os.environ, "_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION": "1"}
    for shell, mark in (("bash", "complete -o default -F _underact_completion underact"),
                        ("zsh", "#compdef underact"), ("fish", "complete --command underact")):
        proc = run_cli("--show-completion", shell, env=env)  # it ends by SystemExit: in a process of its own
        assert proc.returncode == 0 and mark in proc.stdout, shell
    assert "--install-completion" in invoke("--help").stdout


def test_controller_names_are_taken_in_any_case_and_a_near_miss_is_named():
    config = load_config(CONFIGS / "paper_vi_b_2link.yaml", ["simulation.controllers=[FF, El, NO]"])
    assert config.simulation.controllers == ["ff", "el", "no"]
    line = one_line(invoke("simulate", str(CONFIGS / "paper_vi_b_2link.yaml"), "--controllers", "EL,NOO"))
    assert line == ("error: --controllers: unknown controller 'noo' (did you mean 'no'?); expected a "
                    "comma-separated list of ff, el, el_initial, no, nmpc, lqr (each may be followed by a holder: "
                    "no+lqr)")
    line = one_line(invoke("validate", str(CONFIGS / "paper_vi_b_2link.yaml"), "--set",
                           "simulation.controllers=[el, nmcp]"))
    assert line.endswith("simulation.controllers.1: Input should be 'ff', 'el', 'el_initial', 'no', 'nmpc' or "
                         "'lqr', or one of them then a holder: 'no+lqr' (did you mean 'nmpc'?) (got 'nmcp')")


def test_a_mistyped_key_names_the_key_meant_among_its_siblings():
    path = CONFIGS / "paper_vi_b_2link.yaml"
    cases = {"robot.links.1.mas=2": "robot.links.1.mas: unknown key (did you mean 'mass'?)",
             "perturbatons.seed=1": "perturbatons: unknown key (did you mean 'perturbations'?)",
             "controllers.no.iteration=5": "controllers.no.iteration: unknown key (did you mean 'iterations'?)",
             "timing.zzz=1": "timing.zzz: unknown key"}
    for override, message in cases.items():
        assert one_line(invoke("validate", str(path), "--set", override)) == f"error: {path}: {message}", override


def test_set_on_a_sweep_overrides_its_base_and_is_kept_in_its_set(tmp_path):
    sweep = CONFIGS / "sweeps" / "mu_vi_b.yaml"
    proc = invoke("validate", str(sweep), "--set", "timing.m=4")
    assert proc.returncode == 0, proc.stderr
    assert "timing.m=4" in yaml.safe_load(proc.stdout.split("# base ")[0])["set"]
    assert yaml.safe_load(proc.stdout.split("(controllers from the sweep)\n")[1])["timing"]["m"] == 4
    from underact_cli.sweep import load_sweep

    assert load_sweep(sweep, ["timing.m=4"]).sha256 != load_sweep(sweep).sha256  # --resume tells them apart
    assert all(c.timing.m == 4 for c in load_sweep(sweep, ["timing.m=4"]).configs)
