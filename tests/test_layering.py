"""Layering: the command line is a shell over the library (issue 28 item 5).

A command-line module is ``hybridkit/cli.py``, any ``*/cli.py`` or ``*_cli.py``, and
``hybridkit/argtypes.py`` (argparse's types). The library -- every other module of
``hybridkit/`` and of ``controllers/`` (installed as ``hybridkit.controllers``) -- never
imports one: not at module level, not inside a function, not through a package's
:func:`~hybridkit.lazy.lazy_exports` or a constant ``importlib.import_module``. And no
modules import each other in a cycle at module level (imports inside functions run after
every module is loaded, so they are not edges of that graph; neither are imports under
``if TYPE_CHECKING:``).

Each import is read with :mod:`ast` and resolved to the module it loads: absolute or
relative, ``from P import name`` as the submodule ``P.name`` when there is one, or as the
module a lazy package maps ``name`` to. A failure names the file, line, statement and, for a
cycle, every edge of it.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCES = {"hybridkit": ROOT / "hybridkit", "hybridkit.controllers": ROOT / "controllers"}
"""Top package name -> its folder (pyproject.toml's package-dir)."""
CLI_ONLY = {"hybridkit.argtypes"}
"""Modules that are not named like a command-line module but serve only the command line."""


@dataclass(frozen=True)
class Module:
    name: str
    path: Path
    is_package: bool

    @property
    def package(self) -> str:
        """The package a relative import of this module is relative to."""
        return self.name if self.is_package else self.name.rpartition(".")[0]


@dataclass(frozen=True)
class Import:
    source: str
    target: str
    path: Path
    line: int
    statement: str
    top_level: bool

    def where(self, root: Path) -> str:
        return f"{_shown(self.path, root)}:{self.line}: {self.statement}"


def _shown(path: Path, root: Path) -> str:
    try:
        return str(path.relative_to(root))
    except ValueError:
        return str(path)


def find_modules(sources: dict[str, Path]) -> dict[str, Module]:
    """Every module of ``sources`` (top package name -> folder), by dotted name."""
    found = {}
    for top, folder in sources.items():
        for path in sorted(folder.rglob("*.py")):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts.pop()
            name = ".".join([top, *parts])
            found[name] = Module(name, path, is_package)
    return found


def is_command_line(module: Module, cli_only=frozenset(CLI_ONLY)) -> bool:
    return (module.path.name == "cli.py" or module.path.name.endswith("_cli.py")
            or module.name in cli_only)


def _absolute(module: Module, level: int, name: str | None) -> str:
    if not level:
        return name or ""
    base = module.package.split(".")
    base = base[: len(base) - level + 1]
    return ".".join(base + ([name] if name else []))


def _known(dotted: str, modules) -> str | None:
    """``dotted`` if it is a module, else its longest prefix that is one (``import a.b.c``
    where ``c`` is a name, not a module), else None (another distribution's module)."""
    while dotted and dotted not in modules:
        dotted = dotted.rpartition(".")[0]
    return dotted or None


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"
            or isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _lazy_table(module: Module, tree: ast.Module) -> dict[str, str]:
    """{exported name: module} of ``lazy_exports(__name__, {module: (name, ...)})`` in a
    module (the dict given inline or bound to a name at module level)."""
    dicts = {t.id: node.value for node in tree.body if isinstance(node, ast.Assign)
             for t in node.targets if isinstance(t, ast.Name)}
    table = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and _called(node) == "lazy_exports" and len(node.args) > 1:
            exports = node.args[1]
            if isinstance(exports, ast.Name):
                exports = dicts.get(exports.id)
            if not isinstance(exports, ast.Dict):
                continue
            for key, names in zip(exports.keys, exports.values):
                if not (isinstance(key, ast.Constant) and isinstance(key.value, str)):
                    continue
                level = len(key.value) - len(key.value.lstrip("."))
                # import_module(".x", __name__) is relative to the module's own name
                target = _absolute(Module(module.name, module.path, True), level,
                                   key.value.lstrip(".") or None)
                for elt in getattr(names, "elts", ()):
                    if isinstance(elt, ast.Constant) and isinstance(elt.value, str):
                        table[elt.value] = target
    return table


def _called(call: ast.Call) -> str:
    func = call.func
    return func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")


def find_imports(modules: dict[str, Module]) -> list[Import]:
    """Every import of every module that loads another module of ``modules``."""
    trees = {name: ast.parse(m.path.read_text(), str(m.path)) for name, m in modules.items()}
    lazy = {name: _lazy_table(modules[name], tree) for name, tree in trees.items()}
    found = []
    for name, tree in trees.items():
        module = modules[name]

        def add(targets, node, top_level):
            text = ast.unparse(node).splitlines()[0]
            for target in dict.fromkeys(t for t in targets if t and t != name):
                found.append(Import(name, target, module.path, node.lineno, text, top_level))

        def visit(node, top_level):
            if isinstance(node, ast.Import):
                add([_known(a.name, modules) for a in node.names], node, top_level)
            elif isinstance(node, ast.ImportFrom):
                base = _absolute(module, node.level, node.module)
                targets = [_known(base, modules)]
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    if sub in modules:
                        targets.append(sub)
                    elif alias.name in lazy.get(base, {}):       # __getattr__ imports it now
                        targets.append(_known(lazy[base][alias.name], modules))
                add(targets, node, top_level)
            elif isinstance(node, ast.Call):
                called = _called(node)
                if called == "import_module" and node.args:
                    arg = node.args[0]
                    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                        level = len(arg.value) - len(arg.value.lstrip("."))
                        add([_known(_absolute(module, level, arg.value.lstrip(".") or None),
                                    modules)], node, top_level)
                elif called == "lazy_exports":
                    add([_known(t, modules) for t in lazy[name].values()], node, False)
            if isinstance(node, ast.If) and _is_type_checking(node.test):
                visit(node.test, top_level)
                for child in node.body:
                    visit(child, False)
                for child in node.orelse:
                    visit(child, top_level)
                return
            inner = top_level and not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                        ast.Lambda))
            for child in ast.iter_child_nodes(node):
                visit(child, inner)

        visit(tree, True)
    return found


def layering_violations(modules: dict[str, Module], imports: list[Import],
                        cli_only=frozenset(CLI_ONLY)) -> list[Import]:
    """Imports of a command-line module by a library module."""
    return [imp for imp in imports
            if not is_command_line(modules[imp.source], cli_only)
            and is_command_line(modules[imp.target], cli_only)]


def module_level_graph(imports: list[Import]) -> dict[str, dict[str, Import]]:
    """{module: {module it loads while it is imported: the import}}. Importing ``a.b.c``
    first imports ``a`` and ``a.b``: those are edges too, except the importer's own parent
    packages (already being imported when it runs)."""
    graph: dict[str, dict[str, Import]] = {}
    for imp in imports:
        if not imp.top_level:
            continue
        parts = imp.target.split(".")
        for k in range(1, len(parts) + 1):
            target = ".".join(parts[:k])
            if target != imp.source and not imp.source.startswith(target + "."):
                graph.setdefault(imp.source, {}).setdefault(target, replace(imp, target=target))
    return graph


def import_cycles(graph: dict[str, dict[str, Import]]) -> list[list[Import]]:
    """One cycle (its imports, in order) per strongly connected group of modules."""
    index, low, stack, on_stack, groups = {}, {}, [], set(), []

    def strongconnect(node):                          # Tarjan
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, {})):
            if nxt not in index:
                strongconnect(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.add(member)
                if member == node:
                    break
            if len(group) > 1:
                groups.append(group)

    for node in sorted(graph):
        if node not in index:
            strongconnect(node)
    return [_cycle_in(graph, group) for group in groups]


def _cycle_in(graph, group: set[str]) -> list[Import]:
    """The shortest cycle through the group's first module (breadth first)."""
    start = min(group)
    came_from = {start: None}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for nxt, imp in sorted(graph.get(node, {}).items()):
            if nxt == start:
                path = [imp]
                while came_from[node] is not None:
                    path.append(came_from[node])
                    node = came_from[node].source
                return path[::-1]
            if nxt in group and nxt not in came_from:
                came_from[nxt] = imp
                queue.append(nxt)
    raise AssertionError(f"no cycle through {start}")


def describe_cycle(cycle: list[Import], root: Path) -> str:
    names = " -> ".join([cycle[0].source] + [imp.target for imp in cycle])
    return "\n".join([names] + [f"    {imp.where(root)}" for imp in cycle])


def describe_violation(imp: Import, root: Path) -> str:
    how = "at module level" if imp.top_level else "inside a function or lazily"
    return f"{imp.where(root)}  ({imp.source} imports {imp.target}, {how})"


def _package():
    modules = find_modules(SOURCES)
    return modules, find_imports(modules)


def test_library_never_imports_the_command_line():
    modules, imports = _package()
    bad = layering_violations(modules, imports)
    assert not bad, ("library modules import command-line modules (move what they use into "
                     "the library; the command line imports it from there):\n"
                     + "\n".join(describe_violation(imp, ROOT) for imp in bad))


def test_no_import_cycles_at_module_level():
    _, imports = _package()
    cycles = import_cycles(module_level_graph(imports))
    assert not cycles, ("modules import each other at module level:\n"
                        + "\n".join(describe_cycle(c, ROOT) for c in cycles))


def test_every_module_is_seen_and_resolved():
    """The checks see controllers/ as hybridkit.controllers, and what the command line and
    the library are known to import (relative, absolute, in functions, lazily)."""
    modules, imports = _package()
    assert {"hybridkit.cli", "hybridkit.argtypes", "hybridkit.controllers",
            "hybridkit.controllers.step_mpc", "hybridkit.viz.cli"} <= set(modules)
    edges = {(i.source, i.target, i.top_level) for i in imports}
    assert ("hybridkit.cli", "hybridkit.viz.cli", True) in edges            # from .viz.cli
    assert ("hybridkit.cli", "hybridkit.control.basin_cli", False) in edges  # in a function
    assert ("hybridkit.controllers", "hybridkit.errors", True) in edges     # absolute
    assert ("hybridkit.reproduce", "hybridkit.reproduce.pipeline", False) in edges  # lazy
    assert all(is_command_line(modules[m]) for m in
               ("hybridkit.cli", "hybridkit.argtypes", "hybridkit.viz.cli",
                "hybridkit.control.basin_cli", "hybridkit.figures.cli", "hybridkit.reproduce.cli"))


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)


def test_the_checks_catch_what_issue_28_found(tmp_path):
    """The two cycles of issue 28 (a library module taking a name from the command line,
    the command line importing it back inside a function), a lazy export of a command-line
    module, argtypes in the library and a module-level cycle through a package's lazy name."""
    _write(tmp_path / "pkg", {
        "__init__.py": "",
        "argtypes.py": "",
        "viz/__init__.py": "",
        "viz/cli.py": "def _play():\n    from .playback import load\n",
        "viz/playback.py": "from .cli import DEFAULT_GAIT_STEPS\n",
        "control/__init__.py": "",
        "control/basin.py": "import numpy\nfrom .basin_cli import default_axes\n",
        "control/basin_cli.py": "def _cli():\n    from .basin import basin_map\n",
        "figs/__init__.py": "from ..lazy import lazy_exports\n"
                            "_EXPORTS = {'.cli': ('main',), '..a': ('A',)}\n"
                            "__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)\n",
        "figs/cli.py": "",
        "lazy.py": "",
        "model.py": "def f():\n    from . import argtypes\n",
        "a.py": "from .b import B\n",
        "b.py": "if True:\n    from pkg.figs import A\n",
    })
    modules = find_modules({"pkg": tmp_path / "pkg"})
    imports = find_imports(modules)
    bad = {(i.source, i.target, i.line) for i in
           layering_violations(modules, imports, cli_only={"pkg.argtypes"})}
    assert bad == {("pkg.viz.playback", "pkg.viz.cli", 1),
                   ("pkg.control.basin", "pkg.control.basin_cli", 2),
                   ("pkg.figs", "pkg.figs.cli", 3),
                   ("pkg.model", "pkg.argtypes", 2)}
    cycles = [describe_cycle(c, tmp_path) for c in import_cycles(module_level_graph(imports))]
    assert cycles == ["pkg.a -> pkg.b -> pkg.a\n"
                      "    pkg/a.py:1: from .b import B\n"
                      "    pkg/b.py:2: from pkg.figs import A"]
