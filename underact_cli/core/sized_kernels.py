"""The hot kernels compiled for one model's structure: the loops of :mod:`.kernels` with its sizes constant.

For a model of at most :data:`MAX_JOINTS` joints the rollout (``f^[m]``, ``A``, ``S``), a filter bank's
step, the Levenberg-Marquardt iterations, NO's compiled sample and the compiled closed loop are generated from the
general kernels' own source with the model's structure (kind, input mode, the free, known and driven
joints, ``n``, ``n_u``, ``2n``) compile-time constants and the dynamics and the RK4 step inlined into the
rollout. The compiler then knows every loop's trip count and every scratch array's shape: it unrolls the
small loops, keeps the scratch in registers and drops the branches of other models and modes. The
arithmetic is the general kernels' (the same operations in the same order, strict IEEE), so the numbers
are the same to the last bit (tested); only the time differs. Larger models use the general kernels.

A pushed plant's passive joints have inputs of their own (the pushes' forces, :mod:`.lab`): its closed loop
is generated in a module of its own (:func:`pushed_closed_loop`), which imports the model's kernels from the
model's module and the plant's rollout (``plant_rollout``) from the module of the pushed plant's structure,
the one the Python loop steps that plant with.

The generated modules are written once per machine into the user's cache directory
(``$XDG_CACHE_HOME/underact``, ``~/.cache/underact`` by default, or ``$UNDERACT_CACHE_DIR``), in a folder
named by a hash of the sources they come from, and numba caches their compiled code beside them.
"""

from __future__ import annotations

import ast
import contextlib
import copy
import functools
import hashlib
import importlib.util
import inspect
import os
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import closed_loop, kernels, shrinking_horizon
from .models.scratch import compiled_sources

Array = NDArray[np.int64]

#: Most joints of a model with kernels of its own.
MAX_JOINTS = 4
#: Environment variable: ``general`` makes every model use the general kernels (no compiling per model).
CHOICE = "UNDERACT_KERNELS"

#: Functions copied into a model's module, by their module, in dependency order; the first is inlined.
_COPIED = ((kernels, ("make_scratch", "rollout", "step_states", "_residual", "regularized_solve",
                      "_damped_step", "lm_solve")),
           (shrinking_horizon, ("_end_residual", "no_sample")),
           (closed_loop, ("_no_next", "closed_loop")))
_INLINED = {"make_scratch"}
#: Functions written out in a model's module where they are called, by the function that calls them: an
#: inlined call still binds its array arguments, a reference-count increment and decrement each, per call
#: (four per RK4 step here).
_WRITTEN_OUT = {"rollout": kernels.forward_dynamics}
#: The names that become the module's constants: the model arguments but ``params``, the inputs per sample and
#: the state's size.
_CONSTANTS = ("kind", "mode", "free", "known", "inp", "n", "n_u", "nx")


class KernelSet(NamedTuple):
    """The kernels a :class:`~.discretization.DiscreteModel` (its rollout, a filter bank's step), NO's sample and
    the compiled closed loop call.

    Each takes the model arguments first, as the general kernels do (a model's own kernels ignore them
    but ``params``).
    """

    rollout: Any
    step_states: Any
    lm_solve: Any
    no_sample: Any
    closed_loop: Any
    #: The structure they were generated for (None: the general kernels).
    structure: Structure | None = None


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

    @property
    def pushed_inp(self) -> tuple[int, ...]:
        """``inp`` of the pushed plant: each passive joint's force an input after the actuators'."""
        passive = [i for i, v in enumerate(self.inp) if v < 0]
        n_u = max(self.inp) + 1
        return tuple(n_u + passive.index(i) if v < 0 else v for i, v in enumerate(self.inp))


class _CompiledOnce:
    """A compiled kernel whose first call in this process compiles it, or loads its cached code, holding a lock
    file in the cache folder (``NAME.lock``): a process that needs the same kernel meanwhile (the workers of a
    sweep or a test run, started together on a machine whose cache is cold) waits and then loads the code the
    first one cached, instead of compiling it a second time. Later calls go straight to the kernel."""

    __slots__ = ("kernel", "_lock")

    def __init__(self, kernel: Any, name: str) -> None:
        self.kernel, self._lock = kernel, name

    def __call__(self, *args: Any) -> Any:
        if self._lock is not None:
            signature = tuple(self.kernel.typeof_pyval(a) for a in args)
            with _compile_lock(cache_folder() / f"{self._lock}.lock"):
                self.kernel.compile(signature)
            self._lock = None
        return self.kernel(*args)


@contextlib.contextmanager
def _compile_lock(path: Path) -> Iterator[None]:
    """An exclusive lock on ``path`` among this machine's processes (released however they end)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: every process compiles for itself
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _compiled_once(module: Any, names: tuple[str, ...], prefix: str) -> list[_CompiledOnce]:
    return [_CompiledOnce(getattr(module, name), f"{prefix}.{name}") for name in names]


#: The general kernels; a closed loop is compiled per model structure only (the general kernels keep the
#: Python loop: compiling the whole loop for every model of more joints would cost a minute once per machine
#: for what the kernels already do there).
GENERAL = KernelSet(*_compiled_once(kernels, ("rollout", "step_states", "lm_solve"), "general"),
                    _CompiledOnce(shrinking_horizon.no_sample, "general.no_sample"), None)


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
    return _model_kernels(Structure.of(kind, mode, free, known, inp, n), cache_folder())


@functools.cache
def _model_kernels(structure: Structure, folder: Path) -> KernelSet:
    module = _model_module(structure, folder)
    return KernelSet(*_compiled_once(module, ("rollout", "step_states", "lm_solve", "no_sample", "closed_loop"),
                                    structure.name),
                     structure)


def pushed_closed_loop(own: KernelSet) -> Any:
    """The closed loop of a pushed plant of the structure of ``own`` (a model's own kernels), generated on
    first use (see the module docstring); None for the general kernels."""
    if own.structure is None:
        return None
    return _pushed_kernel(own.structure, cache_folder())


@functools.cache
def _pushed_kernel(structure: Structure, folder: Path) -> _CompiledOnce:
    return _CompiledOnce(_pushed_module(structure, folder).closed_loop, f"{structure.name}_pushed.closed_loop")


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
    return _cache_root(os.environ.get("UNDERACT_CACHE_DIR"), os.environ.get("XDG_CACHE_HOME")) / \
        f"kernels-{_sources_hash()}"


@functools.cache
def _cache_root(underact_cache_dir: str | None, xdg_cache_home: str | None) -> Path:
    """The cache's root for these environment variables."""
    return Path(underact_cache_dir or Path(xdg_cache_home or Path.home() / ".cache") / "underact")


@functools.cache
def _sources_hash() -> str:
    """The hash of the generated kernels' sources (read once per process)."""
    sources = [Path(__file__), *compiled_sources()]
    return hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]


def generated_source(structure: Structure) -> str:
    """The source of a model's own kernels (see the module docstring)."""
    copied = {name for _, names in _COPIED for name in names} | {"plant_rollout"}
    bodies = [_sized_function(getattr(module, name).py_func, name in _INLINED, copied, _WRITTEN_OUT.get(name))
              for module, names in _COPIED for name in names]
    bodies.append("plant_rollout = rollout  # the plant's inputs are the model's\n")
    return _module_source(structure, [getattr(m, name).py_func for m, names in _COPIED for name in names], {}, bodies)


def pushed_source(structure: Structure, model_module: str, plant_module: str) -> str:
    """The source of a pushed plant's closed loop for a model of ``structure`` whose own kernels are the
    module ``model_module``, the pushed plant's those of ``plant_module`` (see the module docstring)."""
    copied = {name for _, names in _COPIED for name in names} | {"plant_rollout"}
    body = _sized_function(closed_loop.closed_loop.py_func, False, copied)
    own = {name: model_module for name in copied - {"closed_loop", "plant_rollout"}}
    return _module_source(structure, [closed_loop.closed_loop.py_func], own,
                          [f"from {plant_module} import rollout as plant_rollout", "", body])


def _module_source(structure: Structure, functions: list[Any], own: dict[str, str], bodies: list[str]) -> str:
    """A generated module: its imports (of the names ``functions`` use that it does not define: from the
    module ``own`` names, else from where they come from), the structure's constants, then ``bodies``."""
    defined = ({name for _, names in _COPIED for name in names} | {"plant_rollout"}) - set(own)
    written_out = {f.__name__ for f in _WRITTEN_OUT.values()}
    imported: dict[str, str] = {}  # name -> module
    for function in functions:
        used_by = [function] + ([_WRITTEN_OUT[function.__name__].py_func] if function.__name__ in _WRITTEN_OUT
                                else [])
        for f in used_by:
            for used in f.__code__.co_names:
                if (used not in defined | written_out and used in f.__globals__
                        and used not in ("np", "jit", "inline")):
                    imported.setdefault(used, own.get(used, f.__module__))
    header = [f'"""Generated by {__name__} from the general kernels for {structure}. Do not edit."""',
              "import numpy as np", "from underact_cli.core.models.scratch import inline, jit"]
    for module_name in dict.fromkeys(imported.values()):
        names = sorted(name for name, m in imported.items() if m == module_name)
        header.append(f"from {module_name} import {', '.join(names)}")
    values = structure._asdict() | {"n_u": max(structure.inp) + 1, "nx": 2 * structure.n}
    constants = [f"{name} = np.array({list(value)!r}, dtype=np.int64)" if isinstance(value, tuple)
                 else f"{name} = {value!r}" for name, value in values.items()]
    return "\n".join([*header, *constants, "", *bodies]) + "\n"


class _WriteOut(ast.NodeTransformer):
    """Writes the calls ``target = f(a, b, ...)`` and ``target op= f(...)`` of one function ``f`` out in place:
    ``for _f_once in range(1):`` around ``f``'s body, its parameters replaced by the call's arguments (names),
    its locals prefixed ``_f_`` (but the structure's names, which read the module's constants), each
    ``return v`` made ``_f_result = v; break``; then ``target = _f_result`` (or ``op=``)."""

    def __init__(self, callee: Any) -> None:
        definition = ast.parse(textwrap.dedent(inspect.getsource(callee))).body[0]
        assert isinstance(definition, ast.FunctionDef)
        self.name = definition.name
        self.parameters = [a.arg for a in definition.args.args]
        body = definition.body[1:] if ast.get_docstring(definition) else definition.body
        self.body = body
        self.stored = {node.id for statement in body for node in ast.walk(statement)
                       if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store)}
        for statement in body:
            for loop in ast.walk(statement):
                if isinstance(loop, (ast.For, ast.While)) and any(isinstance(r, ast.Return) for r in ast.walk(loop)):
                    raise ValueError(f"{self.name}: a return inside a loop cannot be written out")

    def _is_call(self, value: ast.expr | None) -> bool:
        return isinstance(value, ast.Call) and isinstance(value.func, ast.Name) and value.func.id == self.name

    def visit_Assign(self, node: ast.Assign) -> Any:
        return self._written_out(node) if self._is_call(node.value) else node

    def visit_AugAssign(self, node: ast.AugAssign) -> Any:
        return self._written_out(node) if self._is_call(node.value) else node

    def _written_out(self, node: ast.Assign | ast.AugAssign) -> list[ast.stmt]:
        call = node.value
        assert isinstance(call, ast.Call) and not call.keywords
        if not all(isinstance(a, ast.Name) for a in call.args):
            raise ValueError(f"{self.name}: arguments written out must be names")
        renamed = dict(zip(self.parameters, [a.id for a in call.args if isinstance(a, ast.Name)]))
        renamed |= {v: f"_{self.name}_{v}" for v in self.stored if v not in renamed and v not in _CONSTANTS}
        result = f"_{self.name}_result"
        body: list[ast.stmt] = []
        for statement in self.body:  # a top-level return becomes two statements
            written = _Renamed(renamed, result).visit(copy.deepcopy(statement))
            body += written if isinstance(written, list) else [written]
        once = ast.For(target=ast.Name(f"_{self.name}_once", ast.Store()),
                       iter=ast.Call(ast.Name("range", ast.Load()), [ast.Constant(1)], []),
                       body=body, orelse=[])
        node.value = ast.Name(result, ast.Load())
        return [ast.fix_missing_locations(once), node]


class _Renamed(ast.NodeTransformer):
    """Names renamed by ``renamed``; ``return v`` made ``result = v`` and ``break``."""

    def __init__(self, renamed: dict[str, str], result: str) -> None:
        self.renamed, self.result = renamed, result

    def visit_Name(self, node: ast.Name) -> ast.Name:
        node.id = self.renamed.get(node.id, node.id)
        return node

    def visit_Return(self, node: ast.Return) -> list[ast.stmt]:
        value = self.visit(node.value) if node.value is not None else ast.Constant(None)
        return [ast.Assign([ast.Name(self.result, ast.Store())], value), ast.Break()]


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


def _sized_function(function: Any, inlined: bool, copied: set[str], written_out: Any = None) -> str:
    """``function``'s source with the calls of ``written_out`` written out (:class:`_WriteOut`), reading the
    structure's constants (:class:`_ReadConstants`), decorated ``inline`` or ``jit``."""
    definition = ast.parse(textwrap.dedent(inspect.getsource(function))).body[0]
    assert isinstance(definition, ast.FunctionDef)
    if written_out is not None:
        definition = ast.fix_missing_locations(_WriteOut(written_out.py_func).visit(definition))
    definition = _ReadConstants(copied).visit(definition)
    definition.decorator_list = [ast.Name("inline" if inlined else "jit", ast.Load())]
    return ast.unparse(definition) + "\n"


@functools.cache
def _model_module(structure: Structure, folder: Path) -> ModuleType:
    return _load(structure.name, folder, lambda: generated_source(structure))


@functools.cache
def _pushed_module(structure: Structure, folder: Path) -> ModuleType:
    own, plant = _model_module(structure, folder), _model_module(structure._replace(inp=structure.pushed_inp), folder)
    return _load(f"{structure.name}_pushed", folder, lambda: pushed_source(structure, own.__name__, plant.__name__))


def _load(name: str, folder: Path, source: Any) -> ModuleType:
    """The generated module ``name`` of ``folder``, its file written from ``source()`` if it is not there."""
    path = folder / f"{name}.py"
    if not path.exists():  # written whole or not at all: another process may be importing it
        folder.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(source())
        os.replace(partial, path)
    spec = importlib.util.spec_from_file_location(f"underact_{name}_{folder.name[8:]}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's cached code finds its module's globals by the module's name
    spec.loader.exec_module(module)
    return module
