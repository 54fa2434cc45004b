"""The configs shipped with the package: the paper's experiments, the cart-pole and the sweeps.

They are package data (``underact_cli/configs``, the repository's ``configs/``), so an installed underact has
them wherever it runs: every command takes a shipped config by its name (``underact simulate
paper_vi_b_2link``, ``underact sweep roc_vi_b``) where no file of that name exists, and ``underact init NAME``
copies one (a sweep with its base config) to edit.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml

from ..errors import ConfigError, OutputError
from ..storage.atomic import atomic_path

#: Where the shipped configs are.
SHIPPED = (Path(__file__).resolve().parents[1] / "configs").resolve()


def shipped_configs() -> dict[str, Path]:
    """Every shipped config by name: ``paper_vi_b_2link``, ``sweeps/roc_vi_b`` (its path below the folder, without
    ``.yaml``)."""
    return {p.relative_to(SHIPPED).with_suffix("").as_posix(): p for p in sorted(SHIPPED.rglob("*.yaml"))}


def find_shipped(name: str) -> Path | None:
    """The shipped config called ``name`` (``sweeps/roc_vi_b`` or ``roc_vi_b``, with or without ``.yaml``), or
    None."""
    key = name.removesuffix(".yaml")
    configs = shipped_configs()
    if key in configs:
        return configs[key]
    by_stem = [path for full, path in configs.items() if full.rsplit("/", 1)[-1] == key]
    return by_stem[0] if len(by_stem) == 1 else None


def resolve(path: Path) -> Path:
    """``path`` where it exists, else the shipped config of that name, else ``path`` (whose reader then says
    that there is no such file)."""
    if path.exists():
        return path
    return find_shipped(str(path)) or path


def summary(path: Path) -> tuple[str, str]:
    """A shipped config's kind (``experiment`` or ``sweep``) and the first sentence of its opening comment."""
    text = path.read_text()
    opening = []
    for line in text.splitlines():
        if not line.startswith("#") or not line.strip("# "):
            break
        opening.append(line.strip("# "))
    sentence = " ".join(opening).split(". ")[0].rstrip(".")
    kind = "sweep" if "base" in (yaml.safe_load(text) or {}) else "experiment"
    return kind, sentence


def copy_shipped(name: str, folder: Path, overwrite: bool = False) -> list[Path]:
    """Copy the shipped config ``name`` into ``folder`` (a sweep with its base config, at the same places
    relative to each other, so that its ``base:`` holds).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ConfigError
        When no shipped config has that name.
    OutputError
        When a file to write exists (without ``overwrite``).
    """
    source = find_shipped(name)
    if source is None:
        raise ConfigError(f"{name}: no shipped config of that name; `underact init` lists them")
    sources = [source]
    base = (yaml.safe_load(source.read_text()) or {}).get("base")
    if base is not None:
        sources.append((source.parent / base).resolve())
    targets = [folder / s.relative_to(SHIPPED) for s in sources]
    existing = [t for t in targets if t.exists()]
    if existing and not overwrite:
        raise OutputError(f"{existing[0]}: exists; pass --overwrite to replace it")
    for s, t in zip(sources, targets):
        with atomic_path(t, replace=overwrite) as tmp:  # whole or not at all, and never over a file that appeared
            shutil.copyfile(s, tmp)
    return targets
