"""Packages whose names load on first use (PEP 562): ``import hybridkit`` and the command
line's parser stay fast, and SciPy, CasADi, meshcat or matplotlib load only when a name that
needs them is used."""

from __future__ import annotations

from importlib import import_module

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict[str, tuple[str, ...]]):
    """(``__all__``, ``__getattr__``, ``__dir__``) for ``package`` exporting, for each module
    of ``exports`` (absolute, or relative to ``package``), the names it lists."""
    module_of = {name: module for module, names in exports.items() for name in names}
    names = list(module_of)

    def __getattr__(name: str):
        if name not in module_of:
            raise AttributeError(f"module '{package}' has no attribute '{name}'")
        return getattr(import_module(module_of[name], package), name)

    def __dir__():
        return sorted(names)

    return names, __getattr__, __dir__
