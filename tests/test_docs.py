"""The README and docs/ say what the program does today: their output blocks are what the commands print,
the config key reference is the schema's, and no link leaves the repository."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from underact_cli.config.experiment import ExperimentConfig
from underact_cli.schema import key_table
from underact_cli.sweep import SweepConfig

from . import doc_outputs
from .conftest import ROOT

OUTPUT_BLOCKS = [(page, i) for page in doc_outputs.PAGES for i in range(len(doc_outputs.blocks(page)))]


@pytest.mark.slow
@pytest.mark.long
@pytest.mark.reference
@pytest.mark.parametrize("page, index", OUTPUT_BLOCKS, ids=lambda v: v.name if hasattr(v, "name") else str(v))
def test_an_output_block_is_what_its_commands_print(page, index):
    block = doc_outputs.blocks(page)[index]
    stale = doc_outputs.differences(doc_outputs.run(block), block)
    assert not stale, f"{page.name}: output block {index} is stale ({stale}); python -m tests.doc_outputs rewrites it"


@pytest.mark.workflow
def test_the_readmes_commands_run_in_order_as_written(tmp_path):
    """Every command of the README's bash blocks but the set-up's (install, tests), top to bottom, in a folder
    holding the repository's configs, as a reader would run them after the set-up."""
    import shutil
    import subprocess
    import sys

    blocks = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    lines = [line for block in blocks for line in block.splitlines()
             if line.strip() and not line.startswith(("pip install", "pytest"))]
    assert lines and any(line.startswith("underact simulate") for line in lines)
    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for line in lines:
        proc = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", line], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (line, proc.stderr[-2000:])


def test_the_config_key_reference_is_the_schemas():
    text = (ROOT / "docs" / "configs.md").read_text()
    assert key_table(ExperimentConfig) in text and key_table(SweepConfig) in text


def test_the_readme_is_a_users_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme) <= 16_000
    assert not re.search(r"\bsession", readme, re.I)
    assert OUTPUT_BLOCKS and any(page.name == "README.md" for page, _ in OUTPUT_BLOCKS)


def test_links_stay_in_the_repository_and_resolve():
    for page in doc_outputs.PAGES:
        prose = re.sub(r"```.*?```|^    [^\n]*", "", page.read_text(), flags=re.S | re.M)  # not code blocks,
        prose = re.sub(r"`[^`\n]*`", "", prose)  # nor code spans
        for target in re.findall(r"\]\(([^)#]+)", prose):
            assert not target.startswith(("http", "..")) or (page.parent / target).resolve().is_relative_to(ROOT), \
                (page.name, target)
            assert (page.parent / target).exists(), (page.name, target)
        assert "../shared" not in page.read_text(), page.name


def test_every_figure_in_docs_is_made_by_one_command_and_not_older_than_the_code_that_draws_it():
    """docs/make_figures.py makes every figure of docs/figures, and the code that drew them (its hash, which the
    script keeps beside them) is the figure code as it is."""
    import sys

    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import make_figures
    finally:
        sys.path.remove(str(ROOT / "docs"))
    figures = sorted(p.name for p in (ROOT / "docs" / "figures").iterdir() if p.suffix in (".png", ".gif"))
    assert figures == sorted([*make_figures.SOURCES, *make_figures.AGAINST])
    assert make_figures.STAMP.read_text().strip() == make_figures.figure_code_hash(), \
        "the figure code changed since docs/figures were drawn; python docs/make_figures.py redraws them"
