"""``underact export``: a planned motion's FF, EL and NO controllers as dependency-free C99, or their tables
as JSON (``docs/export.md``).

:func:`export_controller` reads a plan or simulation file
(:func:`~underact_cli.storage.read_result`), gathers the tables
(:func:`.tables.controller_tables`), renders them (:func:`.c_code.render_c`,
:func:`.json_tables.render_json`) and writes the files into a folder, all or
none.
"""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

from ..errors import OutputError, UnderactError
from ..storage import atomic_path, check_output, read_result, result_kind, write_durably
from ..version import __version__
from .c_code import render_c
from .json_tables import render_json
from .tables import ControllerTables, controller_tables

__all__ = ["EXPORT_FORMATS", "ControllerTables", "export_controller"]

#: The export formats: C99 sources (with a driver, a README and the runs to check them on), or JSON tables.
EXPORT_FORMATS = ("c", "json")


def export_controller(result: str | Path, fmt: str, out_dir: str | Path, overwrite: bool = False) -> list[Path]:
    """Export the controllers of a plan or simulation file into ``out_dir``.

    Parameters
    ----------
    result : str or Path
        A file of ``underact plan`` or ``underact simulate``.
    fmt : {"c", "json"}
        C99 sources with a driver, a README and (of a simulation file) its runs as the driver's input and
        output, or one JSON file of the tables.
    out_dir : str or Path
        The folder (made if missing).
    overwrite : bool
        Replace files of an earlier export there.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    UnderactError
        One line: a wrong format, a sweep or foreign file, an output that cannot be written.
    """
    result, out_dir = Path(result), Path(out_dir)
    if fmt not in EXPORT_FORMATS:
        raise UnderactError(f"--format: expected one of {', '.join(EXPORT_FORMATS)} (got {fmt!r})")
    check_output(out_dir, directory=True)
    kind = result_kind(result)
    if kind == "sweep":
        raise UnderactError(f"{result}: a sweep file; export takes a plan or simulation file (simulate one "
                            f"point of the sweep with its overrides, then export that)")
    motion = read_result(result)
    tables = controller_tables(motion, str(result), f"{motion.config.name}: exported by underact {__version__} "
                                                    f"from {result}")
    if fmt == "json":
        texts = render_json(tables)
    else:
        texts = render_c(tables, {c: (run.y, run.u) for c, run in motion.runs.items()})
    existing = [name for name in texts if (out_dir / name).exists()]
    if existing and not overwrite:
        raise OutputError(f"{out_dir / existing[0]}: exists; pass --overwrite to replace the export")
    with ExitStack() as stack:  # every file to a temporary name first: all are renamed, or none
        for name, text in texts.items():
            write_durably(stack.enter_context(atomic_path(out_dir / name)), text.encode())
    return [out_dir / name for name in texts]
