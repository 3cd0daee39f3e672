"""Axes creation and atomic PNG + SVG output shared by all figures (and the basin maps).

Figures are built on :class:`matplotlib.figure.Figure` objects, never through pyplot, so
no GUI backend or global figure state is involved (PNG is rendered by Agg).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
from matplotlib.figure import Figure

from ..files import atomic_open

__all__ = ["new_axes", "output_stem", "save_figure"]

FORMATS = ("png", "svg")


def new_axes(ax=None, figsize=(6.0, 4.0)):
    """``ax`` itself, or the axes of a new figure of ``figsize`` inches."""
    if ax is not None:
        return ax
    return Figure(figsize=figsize, layout="constrained").add_subplot()


def output_stem(path: str | Path) -> Path:
    """The output stem: ``path`` without a trailing ``.png`` or ``.svg``."""
    path = Path(path)
    return path.with_suffix("") if path.suffix.lower() in (".png", ".svg") else path


def save_figure(fig: Figure, stem: str | Path, dpi: int = 150) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg``, each through a temporary file and a rename.

    The SVG has no date and fixed element ids, so regenerating it gives the same file.
    """
    stem = output_stem(stem)
    written = []
    for fmt in FORMATS:
        target = stem.parent / f"{stem.name}.{fmt}"
        with atomic_open(target, "wb") as fh, matplotlib.rc_context({"svg.hashsalt": "hybridkit"}):
            fig.savefig(fh, format=fmt, dpi=dpi, metadata={"Date": None} if fmt == "svg" else None)
        written.append(target)
    return written
