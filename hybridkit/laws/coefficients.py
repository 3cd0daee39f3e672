"""Bezier coefficients declared as step-to-step controls (event-based updates, issue 30),
shared by the law kinds that have them (``pd``, ``virtual_constraints``): the coefficients
offset for the step, each one's Bernstein polynomial, and the parameters' names and offsets
of the law (:class:`CoefficientControls`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

__all__ = ["CoefficientControls", "coefficient_bases", "offset_coefficients"]


def offset_coefficients(alphas, controlled, offsets) -> list[np.ndarray]:
    """``alphas`` with ``offsets`` added to the ``controlled`` (output, coefficient) entries
    (none with offsets None)."""
    moved = [np.array(a, dtype=float) for a in alphas]
    if offsets is not None:
        for (j, k), offset in zip(controlled, offsets):
            moved[j][k] += offset
    return moved


def coefficient_bases(alphas, controlled) -> list[np.ndarray]:
    """The Bernstein polynomial of each ``controlled`` coefficient, as coefficients (a unit
    vector of its output's degree)."""
    units = []
    for j, k in controlled:
        unit = np.zeros(len(alphas[j]))
        unit[k] = 1.0
        units.append(unit)
    return units


class CoefficientControls:
    """What a law with Bezier coefficients as controls has: its graph motor ``names``, the
    ``indices`` of its outputs among them, ``controlled`` ((output, coefficient) pairs) and
    this step's ``offsets`` field (a dataclass field of the law)."""

    @property
    def parameters(self):
        return tuple(f"{self.names[self.indices[j]]}.bezier[{k}]" for j, k in self.controlled)

    def with_parameters(self, offsets):
        """This law with the step's ``offsets`` (one per controlled coefficient)."""
        if len(offsets) != len(self.controlled):
            raise ValueError(f"offsets: expected {len(self.controlled)} (the law's controls), "
                             f"got {len(offsets)}")
        return replace(self, offsets=np.array(offsets, dtype=float))
