"""Exception hierarchy of hybridkit.

Every error caused by user input names the offending file first, then the key path (YAML) or
element (URDF), then what was expected and what was received. The command line prints
``str(error)`` as its one-line message and exits with status 2.
"""

from __future__ import annotations

__all__ = ["HybridkitError", "SpecError", "UrdfError", "SimulationError"]


class HybridkitError(Exception):
    """Base class of all hybridkit errors."""


class SpecError(HybridkitError, ValueError):
    """A malformed input file (mode graph, gait file, controller spec).

    ``str(error)`` is ``"<file>[:<line>]: <key path>: <message>"``.
    """

    def __init__(self, file: str, key: str, message: str, line: int | None = None):
        self.file = str(file)
        self.key = key
        self.message = message
        self.line = line
        where = self.file if line is None else f"{self.file}:{line}"
        super().__init__(f"{where}: {key}: {message}" if key else f"{where}: {message}")


class UrdfError(SpecError):
    """A malformed URDF or hybridkit annotation; ``key`` names the XML element."""


class SimulationError(HybridkitError, RuntimeError):
    """A simulation that could not be carried out (not a failed step, which is a status)."""
