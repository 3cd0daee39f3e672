"""YAML reading shared by the law kinds: which coordinate a motor's entry drives, and a Bezier
reference's coefficients."""

from __future__ import annotations

import numpy as np

__all__ = ["bezier_coefficients", "controlled_coefficients", "driven_row"]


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


def controlled_coefficients(reader, table, path: tuple, driven: list[str],
                            alphas) -> tuple[tuple[int, int], ...]:
    """A law's ``controls:`` mapping at YAML ``path`` (motor: [coefficient indices]): the
    (output j among ``driven``, coefficient k of ``alphas[j]``) of each Bezier coefficient
    declared as a step-to-step control, in the mapping's order."""
    if not isinstance(table, dict):
        raise reader.src.error(path, "expected a mapping of output motor: [coefficient indices]")
    controlled = []
    for motor, entry in table.items():
        cpath = path + (motor,)
        reader.name(motor, cpath, driven, "output of the law")
        j = driven.index(motor)
        for k in reader.sequence(entry, cpath):
            if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k < len(alphas[j]):
                raise reader.src.error(cpath, f"expected coefficient indices from 0 to "
                                       f"{len(alphas[j]) - 1}, got {k!r}")
            if (j, k) in controlled:
                raise reader.src.error(cpath, f"coefficient {k} given twice")
            controlled.append((j, k))
    return tuple(controlled)

