"""The hot kernels compiled for one model's structure: the loops of :mod:`.kernels` with its sizes constant.

For a model of at most :data:`MAX_JOINTS` joints the rollout (``f^[m]``, ``A``, ``S``), the
Levenberg-Marquardt iterations, NO's compiled sample and the compiled closed loop are generated from the
general kernels' own source with the model's structure (kind, input mode, the free, known and driven
joints, ``n``, ``n_u``, ``2n``) compile-time constants and the dynamics and the RK4 step inlined into the
rollout. The compiler then knows every loop's trip count and every scratch array's shape: it unrolls the
small loops, keeps the scratch in registers and drops the branches of other models and modes. The
arithmetic is the general kernels' (the same operations in the same order, strict IEEE), so the numbers
are the same to the last bit (tested); only the time differs. Larger models use the general kernels.

The generated modules are written once per machine into the user's cache directory
(``$XDG_CACHE_HOME/underact``, ``~/.cache/underact`` by default, or ``$UNDERACT_CACHE_DIR``), in a folder
named by a hash of the sources they come from, and numba caches their compiled code beside them.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import inspect
import os
import sys
import textwrap
from pathlib import Path
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import closed_loop, kernels, shrinking_horizon

Array = NDArray[np.int64]

#: Most joints of a model with kernels of its own.
MAX_JOINTS = 4
#: Environment variable: ``general`` makes every model use the general kernels (no compiling per model).
CHOICE = "UNDERACT_KERNELS"

#: Functions copied into a model's module, by their module, in dependency order; the first two are inlined.
_COPIED = ((kernels, ("make_scratch", "forward_dynamics", "rollout", "_residual", "regularized_solve",
                      "_damped_step", "lm_solve")),
           (shrinking_horizon, ("_end_residual", "no_sample")),
           (closed_loop, ("_no_next", "closed_loop")))
_INLINED = {"make_scratch", "forward_dynamics"}
#: The names that become the module's constants: the model arguments but ``params``, the inputs per sample and
#: the state's size.
_CONSTANTS = ("kind", "mode", "free", "known", "inp", "n", "n_u", "nx")


class KernelSet(NamedTuple):
    """The kernels a :class:`~.discretization.DiscreteModel`, NO's sample and the compiled closed loop call.

    Each takes the model arguments first, as the general kernels do (a model's own kernels ignore them
    but ``params``).
    """

    rollout: Any
    lm_solve: Any
    no_sample: Any
    closed_loop: Any


GENERAL = KernelSet(kernels.rollout, kernels.lm_solve, shrinking_horizon.no_sample, closed_loop.closed_loop)


class Structure(NamedTuple):
    """What a model's own kernels fix at compile time: the model arguments but ``params``."""

    kind: int
    mode: int
    free: tuple[int, ...]
    known: tuple[int, ...]
    inp: tuple[int, ...]
    n: int

    @classmethod
    def of(cls, kind: int, mode: int, free: Array, known: Array, inp: Array, n: int) -> Structure:
        """The structure of the model arguments ``kind, mode, free, known, inp, n`` (see :mod:`.kernels`)."""
        return cls(int(kind), int(mode), tuple(int(i) for i in free), tuple(int(i) for i in known),
                   tuple(int(i) for i in inp), int(n))

    @property
    def name(self) -> str:
        """A file name: ``k0_m1_f1_k0_ix0`` (kind, mode, free, known, inputs; ``x`` for none)."""
        def digits(values: tuple[int, ...]) -> str:
            return "".join("x" if v < 0 else str(v) for v in values)

        return f"k{self.kind}_m{self.mode}_f{digits(self.free)}_k{digits(self.known)}_i{digits(self.inp)}"


def kernels_for(kind: int, mode: int, free: Array, known: Array, inp: Array, n: int) -> KernelSet:
    """The kernels for a model: its own for at most :data:`MAX_JOINTS` joints, else the general ones.

    ``UNDERACT_KERNELS=general`` in the environment selects the general kernels for every model.

    Parameters
    ----------
    kind, mode, free, known, inp, n
        The model arguments but ``params`` (see :mod:`.kernels`).

    Returns
    -------
    KernelSet
    """
    if _general_serves(n):
        return GENERAL
    module = _model_module(Structure.of(kind, mode, free, known, inp, n), cache_folder())
    return KernelSet(module.rollout, module.lm_solve, module.no_sample, module.closed_loop)


def _general_serves(n: int) -> bool:
    return n > MAX_JOINTS or os.environ.get(CHOICE, "") == "general"


def compiled(kind: int, mode: int, free: Array, known: Array, inp: Array, n: int) -> bool:
    """Whether this machine's cache holds the model's compiled rollout (True where the general kernels serve)."""
    if _general_serves(n):
        return True
    name = Structure.of(kind, mode, free, known, inp, n).name
    return any((cache_folder() / "__pycache__").glob(f"{name}.rollout-*.nbi"))


def cache_folder() -> Path:
    """Where the generated modules and their compiled code live (see the module docstring): a folder named by
    a hash of every source they depend on (the kernels, NO's sample, the closed loop and its clock, every
    model's dynamics, this module)."""
    root = (os.environ.get("UNDERACT_CACHE_DIR")
            or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "underact")
    return Path(root) / f"kernels-{_sources_hash()}"


@functools.cache
def _sources_hash() -> str:
    """The hash of the generated kernels' sources (read once per process)."""
    core = Path(__file__).parent
    sources = [core / "kernels.py", core / "shrinking_horizon.py", core / "closed_loop.py", core / "clock.py",
               Path(__file__), *sorted(core.glob("models/*.py"))]
    return hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]


def generated_source(structure: Structure) -> str:
    """The source of a model's own kernels (see the module docstring)."""
    copied = {name for _, names in _COPIED for name in names}
    imported: dict[str, str] = {}  # name -> module
    bodies = []
    for module, names in _COPIED:
        for name in names:
            function = getattr(module, name).py_func
            for used in function.__code__.co_names:
                if used not in copied and used in function.__globals__ and used not in ("np", "jit", "inline"):
                    imported.setdefault(used, module.__name__)
            bodies.append(_sized_function(function, name in _INLINED, copied))
    header = [f'"""Generated by {__name__} from the general kernels for {structure}. Do not edit."""',
              "import numpy as np", "from underact_cli.core.models.scratch import inline, jit"]
    for module_name in dict.fromkeys(imported.values()):
        names = sorted(name for name, m in imported.items() if m == module_name)
        header.append(f"from {module_name} import {', '.join(names)}")
    values = structure._asdict() | {"n_u": max(structure.inp) + 1, "nx": 2 * structure.n}  # inp: input indices
    constants = [f"{name} = np.array({list(value)!r}, dtype=np.int64)" if isinstance(value, tuple)
                 else f"{name} = {value!r}" for name, value in values.items()]
    return "\n".join([*header, *constants, "", *bodies]) + "\n"


class _ReadConstants(ast.NodeTransformer):
    """Renames the parameters and local assignments of the structure's names (``n``, ``n_u`` = ``u.shape[1]``,
    ...) with a leading ``_``: the function then reads the module's constants of those names instead.

    A call of another copied function passes the caller's own parameters on (``rollout(_kind, ...)``), not the
    constants: so every kernel is compiled for the argument types of a call from Python (a constant would be
    a literal or a read-only array, and a second signature to compile)."""

    def __init__(self, copied: set[str]) -> None:
        self.copied = copied
        self.parameters: set[str] = set()

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.FunctionDef:
        self.parameters = {a.arg for a in node.args.args if a.arg in _CONSTANTS}
        self.generic_visit(node)
        return node

    def visit_arg(self, node: ast.arg) -> ast.arg:
        if node.arg in _CONSTANTS:
            node.arg = "_" + node.arg
        return node

    def visit_Name(self, node: ast.Name) -> ast.Name:
        if isinstance(node.ctx, ast.Store) and node.id in _CONSTANTS:
            node.id = "_" + node.id
        return node

    def visit_Call(self, node: ast.Call) -> ast.Call:
        self.generic_visit(node)
        if isinstance(node.func, ast.Name) and node.func.id in self.copied:
            for arg in node.args:
                if isinstance(arg, ast.Name) and arg.id in self.parameters:
                    arg.id = "_" + arg.id
        return node


def _sized_function(function: Any, inlined: bool, copied: set[str]) -> str:
    """``function``'s source reading the structure's constants (:class:`_ReadConstants`), decorated ``inline``
    or ``jit``."""
    definition = ast.parse(textwrap.dedent(inspect.getsource(function))).body[0]
    assert isinstance(definition, ast.FunctionDef)
    definition = _ReadConstants(copied).visit(definition)
    definition.decorator_list = [ast.Name("inline" if inlined else "jit", ast.Load())]
    return ast.unparse(definition) + "\n"


@functools.cache
def _model_module(structure: Structure, folder: Path) -> ModuleType:
    path = folder / f"{structure.name}.py"
    if not path.exists():  # written whole or not at all: another process may be importing it
        folder.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(generated_source(structure))
        os.replace(partial, path)
    spec = importlib.util.spec_from_file_location(f"underact_{structure.name}_{folder.name[8:]}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's cached code finds its module's globals by the module's name
    spec.loader.exec_module(module)
    return module
