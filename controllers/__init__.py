"""Step-to-step controllers of the active Poincare map (paper section 4, DESIGN.md 5).

Built-ins: :class:`PolePlacement` (eq. 26, deadbeat included), :class:`DLQR` (eq. 27),
:class:`LinearOGY` (eq. 30), :class:`NonlinearOGY` (eq. 33), :class:`DelayedFeedback`
(Pyragas/Ushio). A spec (YAML) names a class, built-in or ``module:Class``, and its params::

    class: PolePlacement
    params: {radius: 0.2}

:func:`load_controller` reads a spec; errors name the file and key.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from hybridkit.errors import SpecError
from hybridkit.yaml_source import YamlSource

from .base import Controller, DesignError, StateFeedback
from .delayed import DelayedFeedback
from .dlqr import DLQR
from .ogy import LinearOGY, NonlinearOGY
from .pole_placement import PolePlacement

__all__ = ["Controller", "StateFeedback", "DesignError", "PolePlacement", "DLQR", "LinearOGY",
           "NonlinearOGY", "DelayedFeedback", "BUILT_IN", "load_controller", "controller_from"]

BUILT_IN = {cls.__name__: cls for cls in (PolePlacement, DLQR, LinearOGY, NonlinearOGY,
                                           DelayedFeedback)}
SPEC_FORMAT = "hybridkit.controller/1"


def controller_from(name: str, params: dict, *, file: str = "<spec>") -> Controller:
    """Instantiate a built-in class or ``module:Class`` (a Controller subclass)."""
    if name in BUILT_IN:
        cls = BUILT_IN[name]
    elif ":" in name:
        module, _, attr = name.partition(":")
        try:
            cls = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise SpecError(file, "class", f"cannot import '{name}' ({exc})") from None
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            raise SpecError(file, "class", f"'{name}' is not a hybridkit Controller subclass")
    else:
        raise SpecError(file, "class", f"unknown controller '{name}'; expected one of "
                        f"{', '.join(BUILT_IN)} or module:Class")
    return cls(**params)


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
    return controller_from(doc["class"], params, file=src.file), doc
