"""Reading configs: YAML, dotted overrides, and validation messages that name the file and the key.

The loader reads YAML 1.2 booleans (only ``true``/``false``: the controller key ``no:`` stays a string) and
refuses a key given twice; ``--set KEY=VALUE`` overrides walk dotted keys into mappings and lists; a
pydantic error becomes one line naming the source, the key and what was given.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ..errors import ConfigError
from ..robots import KINDS

#: Keys of an older config layout and where they are now.
MOVED_KEYS = {"controllers.mu_EL": "controllers.el.mu", "controllers.G": "controllers.el.G",
              "controllers.mu_NO": "controllers.no.mu", "controllers.iterations": "controllers.no.iterations",
              "controllers.time_budget": "controllers.no.time_budget",
              "controllers.damping": "controllers.no.damping", "controllers.no_start": "controllers.no.start",
              "controllers.el.compensate_delay": "controllers.el.assumed_delay (the delay in s the controller "
                                                 "assumes, its own setting)",
              "controllers.no.compensate_delay": "controllers.no.assumed_delay (the delay in s the controller "
                                                 "assumes, its own setting)"}


# -- loading ---------------------------------------------------------------------
class _Loader(yaml.SafeLoader):
    """Safe YAML loader with YAML 1.2 booleans: only true/false, so that the
    controller key ``no:`` stays a string (YAML 1.1 reads it as False); a key
    given twice in one mapping is an error (PyYAML would keep the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)  # type: ignore[no-untyped-call]
            if key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))


def parse_yaml(text: str) -> Any:
    """YAML text as Python data, with YAML 1.2 booleans (see :class:`_Loader`)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)


def _parse_value(text: str) -> Any:
    try:
        return parse_yaml(text)
    except yaml.YAMLError:
        return text


def split_override(assignment: str, source: str) -> tuple[str, Any]:
    """``KEY=VALUE`` as ``(KEY, value)``, the value parsed as YAML (text where it is not YAML).

    Raises
    ------
    ConfigError
        Naming ``source`` where the assignment has no ``=``.
    """
    if "=" not in assignment:
        raise ConfigError(f"{source}: override {assignment!r}: expected KEY=VALUE")
    path, text = assignment.split("=", 1)
    return path, _parse_value(text)


def resolve_key(data: Any, path: str, prefix: str, create: bool = False) -> tuple[Any, str | int]:
    """Walk a dotted key into nested mappings and lists.

    Parameters
    ----------
    data : dict
        The raw config mapping.
    path : str
        Dotted key, list items by index (``robot.links.1.mass``).
    prefix : str
        Start of every error message (the file, and what the key is for).
    create : bool
        Create missing mapping keys on the way, the last one included (validation then rejects
        unknown ones); without it a missing key is an error. List indices must exist either way.

    Returns
    -------
    container : dict or list
        What holds the last key.
    key : str or int
        The last key (an index for a list).

    Raises
    ------
    ConfigError
        Naming the part of the key that does not exist.
    """
    keys = path.strip().split(".")
    if not all(keys):
        raise ConfigError(f"{prefix}{path!r}: empty key in {path!r}")
    node: Any = data
    for depth in range(len(keys) - 1):
        key = _checked_key(node, keys, depth, prefix, create)
        node = node.setdefault(key, {}) if isinstance(node, dict) else node[key]
    return node, _checked_key(node, keys, len(keys) - 1, prefix, create)


def _checked_key(node: Any, keys: list[str], depth: int, prefix: str, create: bool) -> str | int:
    """``keys[depth]`` as a key of ``node`` (an index for a list), or the error that it is not one."""
    key, where, parent = keys[depth], ".".join(keys[:depth + 1]), ".".join(keys[:depth])
    if isinstance(node, list):
        if not key.lstrip("-").isdigit() or not -len(node) <= int(key) < len(node):
            raise ConfigError(f"{prefix}{where}: no such item ({parent or 'top level'} has {len(node)} items)")
        return int(key)
    if not isinstance(node, dict):
        raise ConfigError(f"{prefix}{where}: {parent} is a value, not a mapping")
    if key not in node and not create:
        raise ConfigError(f"{prefix}{where}: no such key{moved_key_hint(where)}")
    return key


def moved_key_hint(key: str) -> str:
    """``"; it is now NEW"`` for a key of an older layout (:data:`MOVED_KEYS`), else ``""``."""
    return f"; it is now {MOVED_KEYS[key]}" if key in MOVED_KEYS else ""


def apply_override(data: dict, assignment: str, source: str) -> None:
    """Apply one ``dotted.path=value`` override to the raw config mapping, in place.

    List items are addressed by index (``robot.links.1.mass=1.2``). Missing
    mapping keys are created (validation then rejects unknown ones); list
    indices must exist. The value is parsed as YAML (``1e-4``, ``[0, -20]``).

    Parameters
    ----------
    data : dict
        The raw config mapping.
    assignment : str
        ``KEY=VALUE``.
    source : str
        The config's file, named in errors.

    Raises
    ------
    ConfigError
        For a malformed assignment or a key that cannot exist.
    """
    path, value = split_override(assignment, source)
    container, key = resolve_key(data, path, f"{source}: override ", create=True)
    container[key] = value


def _union_member(part: str | int) -> bool:
    """Whether a part of an error's location names a member of a union type (``constrained-float``,
    ``list[float]``), not a key: config keys are snake_case names and indices."""
    return isinstance(part, str) and (any(c in part for c in "-[") or part in ("float", "int", "str", "bool"))


def did_you_mean(word: str, known: Iterable[str]) -> str:
    """``" (did you mean 'mass'?)"`` where ``word`` is close to one of ``known``, else ``""``."""
    close = difflib.get_close_matches(word, list(known), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _key_hint(key: str, known_keys: Iterable[str]) -> str:
    """The known key closest to the unknown dotted ``key`` among its siblings (:func:`did_you_mean`); list
    indices (``links.1``) match the rows of every item (``links[]``)."""
    parts = key.split(".")
    shape = ["#" if p.isdigit() else p for p in parts]
    siblings = set()
    for known in known_keys:
        segments = known.replace("[]", ".#").split(".")
        if segments[:len(shape) - 1] == shape[:-1] and len(segments) >= len(shape):
            siblings.add(segments[len(shape) - 1])
    return did_you_mean(parts[-1], sorted(siblings))


def validation_message(source: str, err: ValidationError, known_keys: Iterable[str] = ()) -> str:
    """One line for a pydantic error: the source, the key path and what is wrong (and a moved key's place, or
    the key or value meant where one of ``known_keys`` or of the allowed values is close)."""
    errors = err.errors()

    def keys(e: Any) -> list[str]:
        return [str(p) for p in e["loc"] if p not in KINDS and not _union_member(p)]

    # of a union's branches, the one that got furthest into the value (the list branch for a list)
    first = max((e for e in errors if keys(e)[:len(keys(errors[0]))] == keys(errors[0])), key=lambda e: len(e["loc"]))
    loc = keys(first)
    msg = first["msg"].removeprefix("Value error, ")
    named = re.match(r"([a-z_][a-z0-9_]*(?:\.[a-z0-9_]+)*): (.*)", msg)
    if named:  # a validator's message that names its key: absolute, or relative to where it ran
        path = named.group(1).split(".")
        loc = path if path[:len(loc)] == loc and len(path) > 1 else loc + path
        msg = named.group(2)
    if first["type"] == "extra_forbidden":
        msg = "unknown key" + (moved_key_hint(".".join(loc)) or _key_hint(".".join(loc), known_keys))
    elif "input" in first and first["type"] not in ("missing",) and not isinstance(first["input"], dict):
        msg = f"{msg} (got {first['input']!r})"
        if first["type"] == "literal_error" and isinstance(first["input"], str):
            msg += did_you_mean(first["input"].lower(), re.findall(r"'([^']*)'", first["ctx"]["expected"]))
    more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
    return f"{source}: {'.'.join(loc) + ': ' if loc else ''}{msg}{more}"


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping; errors name the file (and line)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a YAML file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc.__class__.__name__})") from None
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: {where}invalid YAML: {problem}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data
