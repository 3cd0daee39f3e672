"""The package as pip installs it: every subpackage is listed, the public API is importable,
and no module reaches into another's private names."""

import ast
import re
from pathlib import Path

import tomllib

import hybridkit

ROOT = Path(__file__).resolve().parent.parent


def test_every_subpackage_is_installed():
    """A non-editable ``pip install .`` ships only the packages pyproject.toml lists."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in (ROOT / "hybridkit").rglob("__init__.py")}
    assert found - listed == set()


def test_public_api_names_resolve():
    for name in dir(hybridkit):
        if not name.startswith("_"):
            assert getattr(hybridkit, name) is not None


THIRD_PARTY_PRIVATE = {"_actions"}
"""argparse lists a parser's actions only as ``parser._actions``."""


def test_no_private_member_used_outside_its_module():
    """``obj._name`` attribute access on another module's objects: only ``self._x`` /
    ``cls._x`` (and Python's own dunders) inside the library."""
    offenders = []
    for path in [*(ROOT / "hybridkit").rglob("*.py"), *(ROOT / "controllers").rglob("*.py")]:
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and re.fullmatch(r"_[a-z]\w*", node.attr)
                    and node.attr not in THIRD_PARTY_PRIVATE
                    and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: .{node.attr}")
    assert offenders == []


def _module_imports(path: Path, module: str, package: str) -> set[str]:
    """hybridkit modules imported at module level by ``path`` (lazy imports inside functions
    are not edges: they run after every module is loaded)."""
    out = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.If):                 # `if TYPE_CHECKING:` imports only type
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("hybridkit"):
                out.add(target)
                out |= {f"{target}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("hybridkit")}
    return out


def test_no_import_cycles():
    modules = {}
    for path in (ROOT / "hybridkit").rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        package = ".".join(parts[:-1]) if parts[-1] != "__init__" else ".".join(parts[:-1])
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules[name] = (path, package)
    graph = {name: {m for m in _module_imports(path, name, package) if m in modules and m != name}
             for name, (path, package) in modules.items()}
    for name in graph:                               # a package's __init__ is not an edge back
        graph[name] = {m for m in graph[name] if not name.startswith(m + ".")}
    state, cycle = {}, []

    def visit(node, trail):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycle.append(trail[trail.index(nxt):] + [nxt] if nxt in trail else [node, nxt])
            elif nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert cycle == []
