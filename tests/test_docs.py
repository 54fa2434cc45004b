"""The README and docs/ say what the program does today: their output blocks are what the commands print,
the config key reference is the schema's, and no link leaves the repository."""

from __future__ import annotations

import re

import pytest

from underact_cli.config import ExperimentConfig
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
