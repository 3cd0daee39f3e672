"""Step-to-step controllers of the active Poincare map (paper section 4, DESIGN.md 5).

Built-ins: :class:`PolePlacement` (eq. 26, deadbeat included), :class:`DLQR` (eq. 27),
:class:`LinearOGY` (eq. 30), :class:`NonlinearOGY` (eq. 33), :class:`DelayedFeedback`
(Pyragas/Ushio). A spec (YAML) names a class, built-in or ``module:Class``, and its params::

    class: PolePlacement
    params: {radius: 0.2}

:func:`load_controller` reads a spec; errors name the file and key. ``module`` of a
``module:Class`` is imported from sys.path, else from the spec file's folder, else from the
current directory (that folder is then appended to sys.path, so worker processes that call
:func:`controller_from` with the same ``search`` find it too).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from pathlib import Path

from hybridkit.errors import SpecError
from hybridkit.yaml_source import YamlSource

from .base import Controller, DesignError, StateFeedback
from .delayed import DelayedFeedback
from .dlqr import DLQR
from .ogy import LinearOGY, NonlinearOGY
from .pole_placement import PolePlacement

__all__ = ["Controller", "StateFeedback", "DesignError", "PolePlacement", "DLQR", "LinearOGY",
           "NonlinearOGY", "DelayedFeedback", "BUILT_IN", "load_controller", "controller_from",
           "controller_search"]

BUILT_IN = {cls.__name__: cls for cls in (PolePlacement, DLQR, LinearOGY, NonlinearOGY,
                                           DelayedFeedback)}
SPEC_FORMAT = "hybridkit.controller/1"


def controller_from(name: str, params: dict, *, file: str = "<spec>",
                    search: tuple[str, ...] = ()) -> Controller:
    """Instantiate a built-in class or ``module:Class`` (a Controller subclass); ``module`` is
    looked up on sys.path, then in the folders ``search`` (see the module docstring)."""
    if name in BUILT_IN:
        cls = BUILT_IN[name]
    elif ":" in name:
        module, _, attr = name.partition(":")
        try:
            _make_importable(module, search)
            cls = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError, ValueError) as exc:
            raise SpecError(file, "class", f"cannot import '{name}' ({exc})") from None
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            raise SpecError(file, "class", f"'{name}' is not a hybridkit Controller subclass")
    else:
        raise SpecError(file, "class", f"unknown controller '{name}'; expected one of "
                        f"{', '.join(BUILT_IN)} or module:Class")
    return cls(**params)


def _make_importable(module: str, search) -> None:
    """Append the first folder of ``search`` holding ``module`` to sys.path, unless importable."""
    top = module.split(".")[0]
    if importlib.util.find_spec(top) is not None:
        return
    for folder in search:
        folder = str(Path(folder).resolve())
        if (Path(folder) / f"{top}.py").is_file() or (Path(folder) / top / "__init__.py").is_file():
            if folder not in sys.path:
                sys.path.append(folder)
            importlib.invalidate_caches()
            return


def controller_search(spec_path: str | Path) -> tuple[str, ...]:
    """Folders where a spec's ``module:Class`` may live: the spec's folder, then the cwd."""
    return (str(Path(spec_path).resolve().parent), os.getcwd())


def load_controller(path: str | Path) -> tuple[Controller, dict]:
    """Read a controller spec; returns (controller, spec dict)."""
    src = YamlSource.load(path)
    doc = src.data
    if not isinstance(doc, dict):
        raise src.error((), "expected a mapping with 'class' and 'params'")
    for key in doc:
        if key not in ("format", "class", "params", "doc"):
            raise src.error((key,), "unknown key; expected format, class, params, doc")
    if doc.get("format", SPEC_FORMAT) != SPEC_FORMAT:
        raise src.error(("format",), f"expected '{SPEC_FORMAT}', got {doc['format']!r}")
    if not isinstance(doc.get("class"), str):
        raise src.error(("class",), "expected a controller class name (string)")
    params = doc.get("params", {}) or {}
    if not isinstance(params, dict):
        raise src.error(("params",), "expected a mapping of parameters")
    return controller_from(doc["class"], params, file=src.file,
                           search=controller_search(path)), doc
