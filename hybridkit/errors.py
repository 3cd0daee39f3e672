"""Exception hierarchy of hybridkit.

Every error caused by user input names the offending file first, then the key path (YAML) or
element (URDF), then what was expected and what was received. The command line prints
``str(error)`` as its one-line message and exits with status 2.
"""

from __future__ import annotations

import re

__all__ = ["HybridkitError", "SpecError", "UrdfError", "SimulationError", "LawFailure",
           "ControlError", "MAX_MESSAGE", "capped", "quoted"]

MAX_MESSAGE = 400
"""Characters of a message kept after the file and key: a message never echoes a file."""


def capped(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` on one line, cut to ``limit`` characters (the cut said)."""
    text = re.sub(r"\s*[\r\n]+\s*", " ", str(text))
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} more characters)"


def quoted(value, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters, for quoting user input in a message."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


class HybridkitError(Exception):
    """Base class of all hybridkit errors."""


class SpecError(HybridkitError, ValueError):
    """A malformed input file (mode graph, gait file, controller spec).

    ``str(error)`` is ``"<file>[:<line>]: <key path>: <message>"``, on one line, the key and
    the message capped (:func:`capped`).
    """

    def __init__(self, file: str, key: str, message: str, line: int | None = None):
        self.file = str(file)
        self.key = capped(key, 200)
        self.message = capped(message)
        self.line = line
        where = self.file if line is None else f"{self.file}:{line}"
        super().__init__(f"{where}: {self.key}: {self.message}" if key else
                         f"{where}: {self.message}")


class UrdfError(SpecError):
    """A malformed URDF or hybridkit annotation; ``key`` names the XML element."""


class SimulationError(HybridkitError, RuntimeError):
    """A simulation that could not be carried out (not a failed step, which is a status)."""


class ControlError(HybridkitError, RuntimeError):
    """A controller that returned controls the step cannot use (wrong size, not finite)."""


class LawFailure(SimulationError):
    """A mode's control law cannot give a torque at a state it reached (a singular
    decoupling matrix): the simulated step fails there, with this message."""
