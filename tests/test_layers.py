"""The package's imports: no cycle (counting imports inside functions and ``TYPE_CHECKING``
blocks, and the package ``__init__`` that every import of a submodule runs), and every module in
its layer (CONTRIBUTING.md draws them), importing only from its own layer or those below.

The graph is read from the source with :mod:`ast`, so it sees every ``import`` statement
wherever it stands; only ``importlib.import_module`` of a computed name (the backend registry,
the lazy names of :mod:`hcsflow.criteria` and :mod:`hcsflow.figures`) is not an edge, by design.
"""

from __future__ import annotations

import ast
import shutil
from collections.abc import Mapping
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hcsflow"

#: Layers, lowest first: a module may import its own layer and those below. A name matches a
#: module and everything below it; the longest match decides.
LAYERS: tuple[tuple[str, ...], ...] = (
    # physics and files: closures, kinetic theory, placement, states, the schema and its checks
    ("hcsflow._checks", "hcsflow._atomic", "hcsflow.provenance", "hcsflow.paper", "hcsflow.theory",
     "hcsflow.units", "hcsflow.dem", "hcsflow.spectra", "hcsflow.placement", "hcsflow.kinetic",
     "hcsflow.initial", "hcsflow.snapshot", "hcsflow.schema", "hcsflow"),
    # the physical case and the settings of a method
    ("hcsflow.case", "hcsflow.settings"),
    # what decides one series: options, onsets, the criterion objects, L*_c, survival, growth
    ("hcsflow.criteria", "hcsflow.criteria.options", "hcsflow.criteria.series",
     "hcsflow.criteria.rules", "hcsflow.criteria.critical_size", "hcsflow.criteria.survival",
     "hcsflow.criteria.growth"),
    # the protocol and the registry of methods
    ("hcsflow.backends", "hcsflow.backends.base"),
    # the run-file contract (reads the registry for each method's required variables)
    ("hcsflow.output",),
    # the methods
    ("hcsflow.backends.dns", "hcsflow.backends.cfd_dem", "hcsflow.backends.tfm"),
    # criteria over runs: verdicts, L*_c(t*), tables; Table 1
    ("hcsflow.criteria.verdicts", "hcsflow.criteria.time_dependence", "hcsflow.criteria.tables",
     "hcsflow.tables"),
    # configs, cost, the run command, figures
    ("hcsflow.config", "hcsflow.estimate", "hcsflow.run", "hcsflow.figures"),
    # the command line
    ("hcsflow.cli", "hcsflow.__main__"),
)


def _modules(root: Path) -> dict[str, Path]:
    out = {}
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in the file), and their packages."""
    modules = _modules(root)
    top = root.name
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    here = name.split(".") if is_package else name.split(".")[:-1]
                    here = here[:len(here) - (node.level - 1)]
                    base = ".".join([*here, base] if base else here)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                           for a in node.names]
            for target in targets:
                if target.split(".")[0] != top:
                    continue
                while target not in modules and "." in target:
                    target = target.rsplit(".", 1)[0]
                parts = target.split(".")
                for i in range(1, len(parts) + 1):  # importing a.b.c runs a and a.b too
                    dep = ".".join(parts[:i])
                    if dep != name and dep in modules:
                        graph[name].add(dep)
    return graph


def cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def layer_of(module: str) -> int:
    best, level = -1, None
    for i, names in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best:
                best, level = len(name), i
    assert level is not None, f"{module} is in no layer of LAYERS: add it"
    return level


def upward_imports(graph: Mapping[str, set[str]]) -> list[str]:
    """Every import of a module of a higher layer, in words."""
    return sorted(f"{m} (layer {layer_of(m)}) imports {d} (layer {layer_of(d)})"
                  for m, deps in graph.items() for d in deps if layer_of(d) > layer_of(m))


def test_no_import_cycle() -> None:
    assert cycles(import_graph()) == []


def test_a_planted_cycle_is_found(tmp_path: Path) -> None:
    """An import of the config inside a function of the schema module (the layer below it)
    closes a cycle config -> schema -> config: the test sees it."""
    copy = tmp_path / "hcsflow"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    schema = copy / "schema.py"
    schema.write_text(schema.read_text() + "\n\ndef _planted():\n    from hcsflow import config\n"
                      "    return config\n")
    planted = import_graph(copy)
    found = cycles(planted)
    assert any({"hcsflow.config", "hcsflow.schema"} <= set(c) for c in found), found
    assert "hcsflow.schema (layer 0) imports hcsflow.config (layer 7)" in upward_imports(planted)


def test_every_module_imports_only_its_layer_and_below() -> None:
    assert upward_imports(import_graph()) == []


@pytest.mark.parametrize("module", ["hcsflow.criteria.rules", "hcsflow.backends.base",
                                    "hcsflow.case", "hcsflow.schema"])
def test_lower_modules_load_alone(module: str) -> None:
    """A lower module imports in a fresh interpreter without loading an upper layer."""
    import subprocess
    import sys

    code = (f"import sys, {module}; bad = [m for m in sys.modules if m in "
            "('hcsflow.config', 'hcsflow.criteria.verdicts', 'hcsflow.output')]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout.strip()
    assert out == "[]"


@pytest.mark.parametrize("package", ["hcsflow.criteria", "hcsflow.figures"])
def test_lazy_names_are_not_hidden_by_their_modules(package: str) -> None:
    """A lazily exported name stays the object it names after every submodule of the package
    has been imported first (a name equal to a module's would then be the module: the bug that
    made ``from hcsflow.criteria import assess`` a module after the figures' tests ran)."""
    import importlib
    import pkgutil
    import subprocess
    import sys

    pkg = importlib.import_module(package)
    subs = [m.name for m in pkgutil.iter_modules(pkg.__path__)]
    assert not set(getattr(pkg, "_EXPORTS", {})) & set(subs)
    code = (f"import importlib, types, {package} as p\n"
            f"for m in {subs!r}: importlib.import_module('{package}.' + m)\n"
            "bad = [n for n in getattr(p, '_EXPORTS', {}) if isinstance(getattr(p, n), "
            "types.ModuleType)]\nprint(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True).stdout.strip()
    assert out == "[]"
