"""Reading JSON inputs and writing results atomically.

Every result file hybridkit writes goes through :func:`atomic_open`: a temporary file in the
target's folder, renamed over the target once complete, so a reader (or a killed run) never
sees a partial file and a failed write leaves the old file as it was.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

from .errors import SpecError

__all__ = ["atomic_open", "read_json_object", "write_bytes_atomic", "write_json_atomic",
           "write_text_atomic"]


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs):
    """Open a temporary file beside ``path`` for writing (``mode`` "w" or "wb", ``kwargs`` as
    for :func:`open`); on leaving the block it is renamed to ``path``, or removed on an error.

    The target's folder is created if missing.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode: expected 'w' or 'wb', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def write_json_atomic(path: str | Path, data: dict) -> None:
    """Write JSON (indented, newline-terminated) to ``path`` atomically."""
    with atomic_open(path, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")


def read_json_object(path: str | Path, what: str = "file") -> dict:
    """The JSON object in ``path``; :class:`~hybridkit.errors.SpecError` naming the file (and
    the line for a syntax error) when it is missing, unreadable, not JSON or not an object.
    ``what`` names the expected file in the messages ("gait file", ...)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SpecError(path, "", f"{what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(path, "", f"cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise SpecError(path, "", f"not valid JSON ({exc.msg})", exc.lineno) from None
    if not isinstance(data, dict):
        raise SpecError(path, "", f"expected a JSON object ({what}), got {type(data).__name__}")
    return data
