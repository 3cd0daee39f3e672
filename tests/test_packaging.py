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
