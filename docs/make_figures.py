"""Regenerate the figures of docs/figures from the shipped configs, with the command line as a user runs it.

    UNDERACT_LEADERBOARD_DATA=<data folder> python docs/make_figures.py

Each figure is what ``underact report RESULT --plots DIR`` draws of a shipped experiment or sweep, and the
swing-ups against the best published run of the double-pendulum leaderboard, what ``underact score RESULT
--against CSV --plots DIR`` draws (``UNDERACT_LEADERBOARD_DATA``: the data folder of the leaderboard repository
dfki-ric-underactuated-lab/real_ai_gym_leaderboard, where ``<robot>/simulation_v2/<entry>/sim_swingup.csv``
are). The script
also writes ``figure_code.sha256``, the hash of the code that drew them; the test suite checks it against the
code as it is (tests/test_docs.py), so that no figure is older than the code that draws it.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
#: Where the hash of the code that drew the figures is kept.
STAMP = FIGURES / "figure_code.sha256"
#: Each figure of docs/figures: the command that writes the result, the result, the figure report draws of it.
SOURCES = {
    "vi_a_passive_over_active.png": (["simulate", "paper_vi_a_3link"], "paper_vi_a_3link_simulation.h5",
                                     "passive_over_active.png"),
    "vi_b_passive_over_active.png": (["simulate", "paper_vi_b_2link"], "paper_vi_b_2link_simulation.h5",
                                     "passive_over_active.png"),
    "roc_vi_b.png": (["sweep", "roc_vi_b"], "roc_vi_b_sweep.h5", "roc_map.png"),
    "roc_vi_b_peers.png": (["sweep", "roc_vi_b_peers"], "roc_vi_b_peers_sweep.h5", "roc_map.png"),
    "robustness_vi_b.png": (["sweep", "robustness_vi_b"], "robustness_vi_b_sweep.h5", "robustness.png"),
    "iterations_vi_a_timing.png": (["sweep", "iterations_vi_a"], "iterations_vi_a_sweep.h5",
                                   "no_timing_over_value.png"),
    "pendubot_swingup.png": (["simulate", "benchmarks/pendubot_swingup"], "pendubot_swingup_simulation.h5",
                             "swingup.png"),
    "pendubot_swingup.gif": (["simulate", "benchmarks/pendubot_swingup"], "pendubot_swingup_simulation.h5",
                             "arm_motion.gif"),
}
#: The swing-ups drawn against a published run: the figure, the robot and the published entry.
AGAINST = {f"{robot}_against_history_sac.png": (robot, "history_sac") for robot in ("pendubot", "acrobot")}


def figure_code_hash() -> str:
    """The hash of the code that draws the figures: the figures package and what the registry tells it of each
    controller (its name, title, style and panels; not its settings)."""
    sys.path.insert(0, str(ROOT))
    from underact_cli.config.controllers import CONTROLLERS, DESIRED_STYLE

    package = ROOT / "underact_cli"
    sources = b"".join(p.read_bytes() for p in sorted((package / "analysis" / "figures").glob("*.py")))
    drawn = repr([(e.name, e.title, e.style, e.panels) for e in CONTROLLERS.values()] + [DESIRED_STYLE])
    return hashlib.sha256(sources + drawn.encode()).hexdigest()


def underact(*args: str, cwd: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "underact_cli", *args], cwd=cwd, capture_output=True,
                          text=True, env=os.environ | {"COLUMNS": "120"})
    if proc.returncode:
        sys.exit(f"underact {' '.join(args)}: {proc.stderr.strip()}")


def main() -> None:
    data = os.environ.get("UNDERACT_LEADERBOARD_DATA")
    if not data:
        sys.exit("UNDERACT_LEADERBOARD_DATA: set it to the leaderboard repository's data folder (the figures against "
                 "published runs read it)")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        done: set[str] = set()
        for target, (command, result, figure) in SOURCES.items():
            if result not in done:
                gif = ["--gif"] * any(r == result and f.endswith(".gif") for _, r, f in SOURCES.values())
                underact(*command, "-o", f"results/{result}", cwd=work)
                underact("report", f"results/{result}", "--plots", f"plots/{result}", *gif, cwd=work)
                done.add(result)
            shutil.copyfile(work / "plots" / result / figure, FIGURES / target)
            print(f"wrote docs/figures/{target}")
        for target, (robot, entry) in AGAINST.items():
            result = f"{robot}_swingup_simulation.h5"
            if result not in done:
                underact("simulate", f"benchmarks/{robot}_swingup", "-o", f"results/{result}", cwd=work)
                done.add(result)
            published = Path(data) / robot / "simulation_v2" / entry / "sim_swingup.csv"
            underact("score", f"results/{result}", "--controller", "no+lqr", "--against", f"{entry}={published}",
                     "--plots", f"plots/{target}", cwd=work)
            shutil.copyfile(work / "plots" / target / "against_published.png", FIGURES / target)
            print(f"wrote docs/figures/{target}")
    STAMP.write_text(figure_code_hash() + "\n")


if __name__ == "__main__":
    main()
