"""What every result file shares: its format, layout version and kind, its provenance, its stored config,
and the checks of its datasets' shapes that every reader makes."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import yaml
from numpy.typing import NDArray

from ..config.experiment import ExperimentConfig, config_to_yaml, validate_config
from ..config.yaml_input import parse_yaml
from ..errors import ResultFileError
from ..version import __version__

Array = NDArray[np.float64]


FORMAT = "underact"


LAYOUT_VERSION = 2


#: Groups a file of each kind must hold.
KINDS = {"plan": ("config", "plan", "gains"), "simulation": ("config", "plan", "gains", "plant", "runs"),
         "sweep": ("config", "sweep", "points")}


def write_provenance(f: h5py.File, kind: str, config: ExperimentConfig, config_path: str) -> None:
    """Root attributes and the resolved config."""
    f.attrs["format"] = FORMAT
    f.attrs["layout_version"] = LAYOUT_VERSION
    f.attrs["kind"] = kind
    f.attrs["underact_version"] = __version__
    f.attrs["created_utc"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    f.attrs["command"] = " ".join(sys.argv)
    f.attrs["config_path"] = str(config_path)
    f["config"] = config_to_yaml(config)


def open_result(path: str | Path, required: tuple[str, ...] = ("config",),
                kinds: tuple[str, ...] | None = None) -> h5py.File:
    """Open an underact HDF5 file for reading, checking its format, layout version, kind and groups.

    Parameters
    ----------
    path : str or Path
        The file.
    required : tuple of str
        Groups or datasets that must exist.
    kinds : tuple of str, optional
        The kinds of file (``plan``, ``simulation``, ``sweep``) the caller reads; any when not given.

    Returns
    -------
    h5py.File
        Open for reading; the caller closes it.

    Raises
    ------
    ResultFileError
        Naming the file and what is wrong with it.
    """
    path = Path(path)
    if not path.exists():
        raise ResultFileError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise ResultFileError(f"{path}: not an HDF5 file") from None
    problem = None
    version = int(f.attrs.get("layout_version", 0))
    missing = [name for name in required if name not in f]
    if f.attrs.get("format") != FORMAT:
        problem = "not an underact result file (no format attribute)"
    elif version != LAYOUT_VERSION:
        problem = f"layout version {version}, this underact reads version {LAYOUT_VERSION}"
    elif kinds is not None and f.attrs.get("kind") not in kinds:
        problem = f"a {f.attrs.get('kind')} file; expected a {' or '.join(kinds)} file"
    elif missing:
        problem = f"missing group or dataset /{missing[0]}"
    if problem:
        f.close()
        raise ResultFileError(f"{path}: {problem}")
    return f


def result_kind(path: str | Path) -> str:
    """The ``kind`` attribute of a result file (``plan``, ``simulation`` or ``sweep``).

    Parameters
    ----------
    path : str or Path
        The file, checked as by :func:`open_result`.

    Returns
    -------
    str
    """
    with open_result(path) as f:
        return str(f.attrs.get("kind", ""))


def _attrs(obj: h5py.HLObject) -> dict[str, Any]:
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in obj.attrs.items()}


def _strings(ds: h5py.Dataset) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in ds[()]]


def _stored_config(path: Path, f: h5py.File) -> ExperimentConfig:
    """The file's ``/config``, validated (a ConfigError names ``FILE:/config`` and the key)."""
    return validate_config(stored_yaml(path, f, "config"), f"{path}:/config")


def stored_yaml(path: Path, f: h5py.File, name: str) -> dict[str, Any]:
    """The YAML mapping stored as the text dataset ``/name``; a ResultFileError names ``FILE:/name`` where it
    is not one."""
    value = f[name][()] if isinstance(f.get(name), h5py.Dataset) else None
    if not isinstance(value, bytes):
        raise ResultFileError(f"{path}:/{name}: not a text dataset")
    try:
        data = parse_yaml(value.decode())
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ResultFileError(f"{path}:/{name}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ResultFileError(f"{path}:/{name}: not a YAML mapping")
    return data


def _check_shapes(path: Path, f: h5py.File, expected: dict[str, tuple[int, ...]]) -> None:
    """Each dataset of ``expected`` exists with its shape; else one line naming the first that does not."""
    for name, shape in expected.items():
        if not isinstance(f.get(name), h5py.Dataset):
            raise ResultFileError(f"{path}: missing dataset /{name}")
        if f[name].shape != shape:
            raise ResultFileError(f"{path}: dataset /{name} has shape {f[name].shape}, where its config "
                                  f"implies {shape}")


def _count(path: Path, f: h5py.File, name: str) -> int:
    """The length of the one-dimensional dataset ``name``, which gives a table's row count."""
    ds = f.get(name)
    if not isinstance(ds, h5py.Dataset) or ds.ndim != 1:
        raise ResultFileError(f"{path}: missing or malformed dataset /{name}")
    return int(ds.shape[0])


def _table_shapes(path: Path, f: h5py.File, group: str, columns: dict[str, tuple[int, ...]]) -> dict[str, tuple]:
    """Shapes of a table of rows, ``/group/column`` of shape ``(rows, *trailing)``, its rows counted by its first
    column."""
    rows = _count(path, f, f"{group}/{next(iter(columns))}")
    return {f"{group}/{name}": (rows, *trailing) for name, trailing in columns.items()}


@contextmanager
def _reading(path: Path, kinds: tuple[str, ...]) -> Iterator[h5py.File]:
    """Open a file of one of ``kinds`` with its groups; a dataset missing deeper down is named in one line."""
    with open_result(path, kinds=kinds) as f:
        found = str(f.attrs["kind"])
        missing = [name for name in KINDS[found] if name not in f]
        if missing:
            raise ResultFileError(f"{path}: missing group or dataset /{missing[0]}")
        try:
            yield f
        except KeyError as exc:
            raise ResultFileError(f"{path}: incomplete {found} file ({exc.args[0]})") from None
