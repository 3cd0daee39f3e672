"""Step-to-step controllers of the active Poincare map (paper section 4, DESIGN.md 5).

Built-ins: :class:`PolePlacement` (eq. 26, deadbeat included), :class:`DLQR` (eq. 27),
:class:`LinearOGY` (eq. 30), :class:`NonlinearOGY` (eq. 33), :class:`DelayedFeedback`
(Pyragas/Ushio), :class:`StepMPC` (nonlinear MPC on the full map), :class:`OpenLoop` (u = u*,
a passive walker's law). A spec (YAML) names a
class, built-in or ``module:Class``, and its params::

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
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

from hybridkit.errors import SpecError, capped, quoted
from hybridkit.model.yaml_source import YamlSource

from .base import Controller, DesignError, ParameterError, StateFeedback
from .delayed import DelayedFeedback
from .dlqr import DLQR
from .ogy import LinearOGY, NonlinearOGY
from .open_loop import OpenLoop
from .pole_placement import PolePlacement
from .step_mpc import StepMPC

__all__ = ["Controller", "StateFeedback", "DesignError", "ParameterError", "PolePlacement", "DLQR",
           "LinearOGY", "NonlinearOGY", "DelayedFeedback", "StepMPC", "OpenLoop", "BUILT_IN",
           "load_controller", "controller_class", "controller_from", "controller_inputs",
           "controller_search"]

BUILT_IN = {cls.__name__: cls for cls in (PolePlacement, DLQR, LinearOGY, NonlinearOGY,
                                           DelayedFeedback, StepMPC, OpenLoop)}
SPEC_FORMAT = "hybridkit.controller/1"
_SPEC_FOLDER: ContextVar[Path | None] = ContextVar("spec_folder", default=None)
"""The folder of the spec whose parameters are being checked and given to its class (by
:func:`load_controller`, :func:`controller_from` with ``search``), for parameters that name a
file relative to it (StepMPC's ``fallback``); None outside."""


@contextmanager
def _in_spec_folder(folder):
    """:data:`_SPEC_FOLDER` set to ``folder`` (a path or None) inside the block."""
    token = _SPEC_FOLDER.set(None if folder is None else Path(folder))
    try:
        yield
    finally:
        _SPEC_FOLDER.reset(token)


def controller_class(name: str, *, file: str = "<spec>", search: tuple[str, ...] = ()) -> type:
    """A built-in class or ``module:Class`` (a Controller subclass); ``module`` is looked up on
    sys.path, then in the folders ``search`` (see the module docstring). Any exception while
    importing the module is a SpecError naming ``file``, the module and the exception (its
    traceback kept as the cause, which ``hybridkit --debug`` prints)."""
    if name in BUILT_IN:
        return BUILT_IN[name]
    module, sep, attr = name.partition(":")
    if not (sep and module and attr):
        raise SpecError(file, "class", f"unknown controller {quoted(name)}; expected one of "
                        f"{', '.join(BUILT_IN)} or module:Class")
    try:
        _make_importable(module, search)
        imported = importlib.import_module(module)
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - the user's module may raise anything
        raise SpecError(file, "class", f"cannot import module '{module}' "
                        f"({type(exc).__name__}: {capped(exc, 200)})") from exc
    cls = getattr(imported, attr, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        found = "not found" if cls is None else "not a hybridkit Controller subclass"
        raise SpecError(file, "class", f"'{attr}' in module '{module}': {found}")
    return cls


def controller_from(name: str, params: dict, *, file: str = "<spec>",
                    search: tuple[str, ...] = ()) -> Controller:
    """Instantiate :func:`controller_class` with ``params``; ``search``'s first folder (the
    spec's, :func:`controller_search`) is the one its file parameters are relative to."""
    cls = controller_class(name, file=file, search=search)
    with _in_spec_folder(search[0] if search else None):
        return cls(**params)


def controller_inputs(spec_path: str | Path, controller: Controller,
                      what: str = "the controller spec") -> dict:
    """{path: what} of a loaded spec, for a user's class its module's file, and the files its
    parameters refer to (:meth:`Controller.spec_inputs`, StepMPC's fallback spec)."""
    inputs = {Path(spec_path): what}
    module = sys.modules.get(type(controller).__module__)
    if type(controller).__name__ not in BUILT_IN and getattr(module, "__file__", None):
        inputs[Path(module.__file__)] = ("the controller's module" if what == "the controller spec"
                                         else f"the module of {what}")
    return inputs | controller.spec_inputs()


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


def load_controller(path: str | Path, *, n_state: int | None = None,
                    n_controls: int | None = None) -> tuple[Controller, dict]:
    """Read a controller spec; returns (controller, spec dict).

    Unknown parameters (with the closest known name) and values outside their domain (also
    their sizes, when ``n_state`` and ``n_controls`` are given) are SpecErrors at their line.
    A parameter naming a file (StepMPC's ``fallback``) is relative to the spec's folder.
    """
    src, doc, params, cls = _read_spec(path)
    with _in_spec_folder(Path(os.path.abspath(path)).parent):  # file parameters: relative to it
        try:
            cls.validate(params, n_state, n_controls)
        except ParameterError as exc:
            raise src.error(("params", exc.key), exc.message) from None
        try:
            return cls(**params), doc
        except Exception as exc:  # noqa: BLE001 - a user's class may refuse its params any way
            raise src.error(("params",), f"{doc['class']} refused its parameters "
                            f"({type(exc).__name__}: {capped(exc, 200)})") from exc


def _read_spec(path: str | Path) -> tuple[YamlSource, dict, dict, type]:
    """(source, spec dict, params, class) of a controller spec, its keys and class checked
    (the class imported), its parameters not yet."""
    src = YamlSource.load(path)
    doc = src.data
    if not isinstance(doc, dict):
        raise src.error((), "expected a mapping with 'class' and 'params'")
    for key in doc:
        if key not in ("format", "class", "params", "doc"):
            raise src.error((key,), "unknown key; expected format, class, params, doc")
    if doc.get("format", SPEC_FORMAT) != SPEC_FORMAT:
        raise src.error(("format",), f"expected '{SPEC_FORMAT}', got {quoted(doc['format'])}")
    if not isinstance(doc.get("class"), str):
        raise src.error(("class",), "expected a controller class name (string)")
    params = doc.get("params", {}) or {}
    if not isinstance(params, dict):
        raise src.error(("params",), "expected a mapping of parameters")
    cls = controller_class(doc["class"], file=src.file, search=controller_search(path))
    return src, doc, params, cls
