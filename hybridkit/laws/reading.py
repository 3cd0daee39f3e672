"""YAML reading shared by the law kinds: which coordinate a motor's entry drives, and a Bezier
reference's coefficients."""

from __future__ import annotations

import numpy as np

__all__ = ["bezier_coefficients", "driven_row"]


def driven_row(reader, entry: dict, path: tuple, coordinates: np.ndarray,
               motor: int) -> np.ndarray:
    """The row c (nv,) of the coordinate c . q that a law's entry for graph motor ``motor``
    drives: that motor's own coordinate (``coordinates`` row), or with ``joint: NAME`` that
    joint's."""
    if "joint" not in entry:
        return np.asarray(coordinates)[motor].copy()
    row = np.zeros(np.asarray(coordinates).shape[1])
    row[reader.robot.coordinate(reader.joint(entry["joint"], path + ("joint",)))] = 1.0
    return row


def bezier_coefficients(reader, value, path: tuple) -> np.ndarray:
    """A ``bezier:`` list at YAML ``path``: at least two numbers (rad or m)."""
    coefficients = reader.sequence(value, path)
    if len(coefficients) < 2:
        raise reader.src.error(path, f"expected at least two Bezier coefficients (rad or m), "
                               f"got {len(coefficients)}")
    return np.array([reader.number(a, path + (k,)) for k, a in enumerate(coefficients)])
