"""The package's structure: no import cycle, a core that imports nothing of the shell, a documented API."""

from __future__ import annotations

import ast
import importlib
import inspect
import re
import sys

import numpy as np
import pytest

import underact_cli as ua

from .conftest import ROOT

PACKAGE = ROOT / "underact_cli"
#: What the core may import besides itself: the standard library and these (llvmlite: numba's code generator, for
#: the clock read inside compiled code; mujoco: the optional engine of a MuJoCo plant, imported where asked for).
CORE_THIRD_PARTY = {"numpy", "scipy", "numba", "llvmlite", "mujoco"}


def _module_name(path, root=ROOT) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path, modules: set[str], root=ROOT) -> set[str]:
    """Every module that a file imports, at the top or inside a function, resolved to absolute names
    (``from . import x`` is the module ``x`` where there is one, not its package)."""
    name = _module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            submodules = {f"{base}.{alias.name}" for alias in node.names} & modules
            found.update(submodules or {base})
    return found


def _graph(package=PACKAGE, root=ROOT) -> dict[str, set[str]]:
    """Module -> the modules of the package it imports."""
    paths = {_module_name(p, root): p for p in package.rglob("*.py")}
    return {m: {i for i in _imports(p, set(paths), root) if i in paths and i != m} for m, p in paths.items()}


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the import graph as a list of modules, or None (depth-first search)."""
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> list[str] | None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n):] + [n]
            if n not in state and (cycle := visit(n, path + [n])):
                return cycle
        state[m] = 2
        return None

    return next(filter(None, (visit(m, [m]) for m in sorted(graph) if m not in state)), None)


def test_no_import_cycle():
    cycle = _find_cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_check_finds_a_cycle_through_a_lazy_import(tmp_path):
    """The check itself, on a package of three modules whose cycle closes inside a function."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "report.py").write_text("from .storage import read\n")
    (pkg / "storage.py").write_text("def read():\n    from . import sweep\n")
    (pkg / "sweep.py").write_text("from .report import x\n")
    assert _find_cycle(_graph(pkg, tmp_path)) == ["pkg.report", "pkg.storage", "pkg.sweep", "pkg.report"]


#: The most lines a module of the package may have: one topic per module.
MODULE_LINES = 600


def test_no_module_of_the_package_is_over_600_lines():
    long = {str(p.relative_to(PACKAGE)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MODULE_LINES}
    assert not long, long


def test_the_core_imports_nothing_of_the_shell():
    stdlib = set(sys.stdlib_module_names)
    modules = set(_graph())
    for path in (PACKAGE / "core").rglob("*.py"):
        for name in _imports(path, modules):
            top = name.split(".")[0]
            if top == "underact_cli":
                assert name.startswith("underact_cli.core"), (path.name, name)
            else:
                assert top in stdlib or top in CORE_THIRD_PARTY, (path.name, name)


#: The shell's layers from the bottom up: a module imports from its own layer or the ones below, never above.
#: The modules directly in the package (errors, version, schema) are the foundation every layer uses; the
#: package's ``__init__`` (the API) and ``__main__`` are the top.
LAYERS = [["core"], ["errors", "version", "schema"], ["robots"], ["peers"], ["config"], ["storage"], ["runtime"],
          ["analysis"], ["export"], ["sweep"], ["cli"], ["", "__main__"]]


def _layer(module: str) -> int:
    part = module.removeprefix("underact_cli").lstrip(".").split(".")[0]
    return next(i for i, names in enumerate(LAYERS) if part in names)


def test_the_shell_is_layered_and_no_import_runs_back_up():
    upward = [f"{m} -> {d}" for m, deps in _graph().items() for d in deps if _layer(d) > _layer(m)]
    assert not upward, upward


def test_the_top_of_the_package_holds_at_most_eight_modules_besides_init_and_main():
    top = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__", "__main__"}
    assert len(top) <= 8, sorted(top)
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()} <= {
        name for layer in LAYERS for name in layer}


# -- the public API --------------------------------------------------------------------
def _public_callables():
    for name in ua.__all__:
        obj = getattr(ua, name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            yield name, obj
            own = [c for c in inspect.getmro(obj) if c.__module__.startswith("underact_cli")]
            methods = {k: v for c in reversed(own) for k, v in vars(c).items()}
            for meth_name, meth in methods.items():
                if not meth_name.startswith("_") and (inspect.isfunction(meth) or isinstance(meth, classmethod)):
                    yield f"{name}.{meth_name}", getattr(obj, meth_name)
        elif inspect.isfunction(obj):
            yield name, obj


def _documented_parameters(doc: str) -> set[str]:
    """Names in a numpydoc ``Parameters`` section (``a, b : type`` documents both)."""
    if "Parameters\n" not in doc:
        return set()
    after = doc.split("Parameters\n", 1)[1]
    section = re.split(r"\n\s*(?:Returns|Yields|Raises|Attributes|Notes|Examples)\n\s*-+", after)[0]
    names = set()
    for line in section.splitlines():
        m = re.match(r"^\s*([\w, *]+?)\s*:", line)
        if m and not line.strip().startswith("-"):
            names.update(n.strip().lstrip("*") for n in m.group(1).split(","))
    return names


def test_every_public_function_documents_its_parameters():
    """After python-control's docstrings_test: each parameter of the public API is in its docstring."""
    missing = []
    for name, obj in _public_callables():
        doc = inspect.getdoc(obj) or ""
        if not doc:
            missing.append(f"{name} (no docstring)")
            continue
        target = obj.__init__ if inspect.isclass(obj) else obj
        if inspect.isclass(obj) and "__init__" not in vars(obj) and not hasattr(obj, "__dataclass_fields__"):
            continue
        try:
            params = [p for p in inspect.signature(target).parameters if p not in ("self", "cls")]
        except (TypeError, ValueError):
            continue
        if inspect.isclass(obj) and hasattr(obj, "__dataclass_fields__"):
            documented = _documented_parameters(doc.replace("Attributes\n", "Parameters\n", 1))
        else:
            documented = _documented_parameters(doc)
        missing += [f"{name}({p})" for p in params if p not in documented]
    assert not missing, "undocumented parameters: " + ", ".join(missing)


def test_the_parameter_parser_finds_what_numpydoc_lists():
    doc = ("Do.\n\nParameters\n----------\nx0 : ndarray, shape (2n,)\n    State.\na, b : float\n    Two.\n\n"
           "Returns\n-------\nfloat\n")
    assert _documented_parameters(doc) == {"x0", "a", "b"}


@pytest.mark.parametrize("name", ua.__all__)
def test_every_name_of_the_api_exists(name):
    assert hasattr(ua, name)


def _readme_api_blocks() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Python API", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


@pytest.mark.slow
def test_the_readme_api_examples_run(monkeypatch):
    monkeypatch.chdir(ROOT)
    for block in _readme_api_blocks():
        namespace: dict = {}
        exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 (our own README)
    run = namespace["run"]  # the object-level example: NO from a 20 deg passive error
    assert not run.diverged and np.all(np.abs(np.degrees(run.final_error)) < 5)


def test_the_readme_api_section_uses_only_the_public_api():
    code = "\n".join(_readme_api_blocks())
    assert code, "the README's API section has no example"
    used = set(re.findall(r"\bua\.(\w+)", code)) - {"__all__"}
    assert used and used <= set(ua.__all__), used - set(ua.__all__)
    assert "underact_cli." not in code.replace("import underact_cli as ua", "")


def test_the_package_modules_import():
    for path in PACKAGE.rglob("*.py"):
        importlib.import_module(_module_name(path))


@pytest.mark.slow
def test_the_api_pages_lab_example_runs_and_nos_known_delay_keeps_it_on_track(monkeypatch):
    """docs/api.md's object-level examples, run in order: the last one puts a lab between plant and NO."""
    monkeypatch.chdir(ROOT)
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), flags=re.S)
    namespace: dict = {}
    for block in blocks[1:]:
        if "ua.load_result(" in block or "ua.benchmark_controller(" in block:
            continue  # reads the command line's results, plans a swing-up (tests/test_load_result.py and
            # tests/test_benchmark_controller.py run them)
        exec(compile(block, "docs/api.md", "exec"), namespace)  # noqa: S102 (our own page)
    run = namespace["run"]
    assert "Sensing" in blocks[-1] and not run.diverged and np.all(np.abs(np.degrees(run.final_error)) < 5)
