"""Content-hashed cache of reproduction steps (``report/.cache/``).

A step's key is the SHA-256 of its kind, its parameters, the bytes of its input files and the
hybridkit version. Its entry is a folder ``<name>-<key[:16]>/`` holding ``result.json`` and the
files the step wrote (figures, gait and run files). An entry is built in a temporary folder
and renamed into place when complete, so a killed run never leaves a half entry behind.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .. import __version__

__all__ = ["Cache", "Entry", "step_key"]

RESULT = "result.json"
STEP_FORMAT = 1
"""Bumped when a step's result layout changes, so old entries stop matching."""


@dataclass(frozen=True)
class Entry:
    """A completed step: its folder, its result and whether it came from the cache."""

    path: Path
    result: dict
    cached: bool


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def step_key(kind: str, params: dict, files: dict) -> str:
    """The key of a step: kind, parameters (JSON), input files' digests, hybridkit version
    (and :data:`STEP_FORMAT`)."""
    doc = {"kind": kind, "params": params, "hybridkit": __version__, "format": STEP_FORMAT,
           "files": {role: file_digest(p) for role, p in sorted(files.items())}}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


class Cache:
    """Step entries under ``root``; with ``fresh`` every lookup misses (entries are rebuilt)."""

    def __init__(self, root: str | Path, *, fresh: bool = False):
        self.root = Path(root)
        self.fresh = fresh
        self.root.mkdir(parents=True, exist_ok=True)

    def folder(self, name: str, key: str) -> Path:
        return self.root / f"{name}-{key[:16]}"

    def lookup(self, name: str, key: str) -> Entry | None:
        """The entry of ``(name, key)`` if complete and not ``fresh``, else None."""
        if self.fresh:
            return None
        path = self.folder(name, key)
        try:
            result = json.loads((path / RESULT).read_text())
        except (OSError, json.JSONDecodeError):
            return None
        return Entry(path, result, True)

    def scratch(self, name: str) -> Path:
        """A new temporary folder for a step to write into (then :meth:`commit` it)."""
        return Path(tempfile.mkdtemp(prefix=f".{name}-", dir=self.root))

    def commit(self, scratch: Path, name: str, key: str, result: dict) -> Entry:
        """Write ``result.json`` into ``scratch`` and rename it to the entry's folder."""
        (scratch / RESULT).write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
        target = self.folder(name, key)
        if target.exists():                        # --fresh: replace the old entry
            old = Path(tempfile.mkdtemp(prefix=f".old-{name}-", dir=self.root))
            os.replace(target, old / "entry")
            os.replace(scratch, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(scratch, target)
        return Entry(target, result, False)
