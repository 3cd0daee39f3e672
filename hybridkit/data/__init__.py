"""Data shipped with hybridkit: ``urdf/`` and ``gaits/`` of the repository, installed here.

In a checkout these are the top-level folders; in an installed package they live beside this
file. :func:`data_path` finds them in either case.
"""

from pathlib import Path

__all__ = ["data_path"]


def data_path(kind: str, name: str) -> Path:
    """Path of a shipped file, e.g. ``data_path("gaits", "running.yaml")``."""
    here = Path(__file__).resolve().parent
    for base in (here / kind, here.parent.parent / kind):
        candidate = base / name
        if candidate.exists():
            return candidate
    raise FileNotFoundError(f"{kind}/{name}: not shipped with this hybridkit installation")
