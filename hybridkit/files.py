"""Reading JSON inputs, refusing outputs that would destroy inputs, writing results atomically.

Every result file hybridkit writes goes through :func:`atomic_open`: a temporary file in the
target's folder, renamed over the target once complete, so a reader (or a killed run) never
sees a partial file and a failed write leaves the old file as it was. The file gets the mode
an ordinary ``open`` would give (0666 less the umask). JSON is written strict
(:func:`strict_json`). Every verb passes its outputs and inputs to :func:`check_outputs`
before it starts working.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import sys
import tempfile
import threading
from pathlib import Path

from .errors import SpecError

__all__ = ["atomic_open", "check_outputs", "dumps_strict", "read_json_object", "strict_json",
           "sigterm_as_exit", "write_bytes_atomic", "write_json_atomic", "write_text_atomic"]

FLOAT_DIGITS = 309
"""An integer in a JSON input with more digits than this is beyond the range of a float."""


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs):
    """Open a temporary file beside ``path`` for writing (``mode`` "w" or "wb", ``kwargs`` as
    for :func:`open`); on leaving the block it is renamed to ``path``, or removed on an error
    (SIGTERM included: the command line turns it into SystemExit).

    The target's folder is created if missing; a path that cannot be written is a
    :class:`~hybridkit.errors.SpecError` naming it.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode: expected 'w' or 'wb', got {mode!r}")
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise SpecError(path, "", f"cannot write here ({exc.strerror or exc})") from None
    try:
        os.fchmod(fd, _umask_mode())
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
        _replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def sigterm_as_exit():
    """Inside the block (main thread only), SIGTERM raises SystemExit(143), so that cleanup
    runs: :func:`atomic_open` removes its temporary file."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _terminate(signum, frame):
    raise SystemExit(128 + signum)


def _replace(tmp: str, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except OSError as exc:
        raise SpecError(path, "", f"cannot write here ({exc.strerror or exc})") from None


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def write_json_atomic(path: str | Path, data: dict) -> None:
    """Write strict JSON (indented, newline-terminated) to ``path`` atomically."""
    text = json.dumps(strict_json(data), indent=2, allow_nan=False)
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text + "\n")


def dumps_strict(data) -> str:
    """``json.dumps`` of :func:`strict_json` (the command line's ``--json`` output)."""
    return json.dumps(strict_json(data), allow_nan=False)


def strict_json(data):
    """A copy of ``data`` in which every non-finite float is None (JSON's null).

    The innermost object around such a value that has a ``status`` says why: its
    ``non_finite`` lists the keys written as null, and a status ``"ok"`` becomes
    ``"non_finite"`` (a failure status is kept, it already says what happened).
    """
    return _strict(data)[0]


def _strict(value):
    """(clean copy, key paths of the non-finite numbers not yet reported by a status)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None, [""]
    if isinstance(value, (list, tuple)):
        items = [_strict(v) for v in value]
        return [v for v, _ in items], [f"[{i}]{p}" for i, (_, ps) in enumerate(items) for p in ps]
    if not isinstance(value, dict):
        return value, []
    out, found = {}, []
    for key, item in value.items():
        out[key], paths = _strict(item)
        found += [f".{key}{p}" for p in paths]
    if found and isinstance(out.get("status"), str):
        out["non_finite"] = [p.lstrip(".") for p in found]
        if out["status"] == "ok":
            out["status"] = "non_finite"
        found = []
    return out, found


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    value = int(text) if digits <= FLOAT_DIGITS else None
    if value is None or abs(value) > sys.float_info.max:
        raise ValueError(f"an integer of {digits} digits, beyond the range of a float")
    return value


def read_json_object(path: str | Path, what: str = "file") -> dict:
    """The JSON object in ``path``; :class:`~hybridkit.errors.SpecError` naming the file (and
    the line for a syntax error) when it is missing, unreadable, not JSON or not an object.
    ``what`` names the expected file in the messages ("gait file", ...)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"), parse_int=_parse_int)
    except FileNotFoundError:
        raise SpecError(path, "", f"{what} not found") from None
    except IsADirectoryError:
        raise SpecError(path, "", f"expected a {what}, got a directory") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(path, "", f"cannot be read ({getattr(exc, 'strerror', None) or exc})") \
            from None
    except json.JSONDecodeError as exc:
        raise SpecError(path, "", f"not valid JSON ({exc.msg})", exc.lineno) from None
    except RecursionError:
        raise SpecError(path, "", "not valid JSON for hybridkit (nested too deeply)") from None
    except ValueError as exc:                          # _parse_int
        raise SpecError(path, "", f"not valid JSON for hybridkit ({exc})") from None
    if not isinstance(data, dict):
        raise SpecError(path, "", f"expected a JSON object ({what}), got {type(data).__name__}")
    return data


# -- outputs ------------------------------------------------------------------------------
def check_outputs(inputs: dict, files=(), folders=()) -> None:
    """Refuse, before any work, outputs that would destroy an input or cannot be written.

    ``inputs`` maps each input path of the command to what it is ("the gait file", ...);
    ``files`` are (option, path) of the files to write; ``folders`` (option, folder, names)
    of folders written into, ``names`` the entries the command replaces there. Raises
    :class:`~hybridkit.errors.SpecError` starting with the output's path and naming the
    option when an output is (or holds) an input or lies in an input folder (symbolic links
    resolved), is a folder (for a file) or a file (for a folder), lies under a file, or is
    named by two options.
    """
    known = {_real(p): what for p, what in inputs.items() if p is not None}
    targets = []
    for option, path in files:
        path = Path(path)
        _writable(option, path, folder=False)
        targets.append((option, path))
    for option, folder, names in folders:
        folder = Path(folder)
        _writable(option, folder, folder=True)
        _outside_inputs(option, folder, known)
        targets += [(option, folder / name) for name in names]
    seen = {}
    for option, path in targets:
        _outside_inputs(option, path, known)
        real = _real(path)
        for source, what in known.items():
            if real in source.parents:
                raise SpecError(path, "", f"{option}: refused: it holds {what} ({source}), an "
                                "input of this command; choose another path")
        if real in seen:
            raise SpecError(path, "", f"{option}: refused: the file would be written twice "
                            f"(also by {seen[real]})")
        seen[real] = option


def _outside_inputs(option: str, path: Path, known: dict) -> None:
    """Refuse ``path`` when it is an input or lies in an input folder (``known``: resolved)."""
    real = _real(path)
    for source, what in known.items():
        if source == real or source in real.parents:
            it = f"it is {what}" if source == real else f"it lies in {what} ({source})"
            raise SpecError(path, "", f"{option}: refused: {it}, an input of this command; "
                            "choose another path")


def _real(path) -> Path:
    return Path(os.path.realpath(path))


def _writable(option: str, path: Path, *, folder: bool) -> None:
    """The path itself (a file, or a folder) and its nearest existing parent (a folder)."""
    if path.exists() and path.is_dir() != folder:
        raise SpecError(path, "", f"{option}: expected a {'folder' if folder else 'file path'}, "
                        f"got a {'file' if not path.is_dir() else 'folder'}")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise SpecError(path, "", f"{option}: cannot be written: {parent} is a file, not a "
                        "folder")
