"""A meshcat geometry that meshcat-python 0.3.2 lacks: three.js's parametric TorusGeometry."""

from __future__ import annotations

import numpy as np
from meshcat.geometry import Geometry

__all__ = ["Torus"]


class Torus(Geometry):
    """A ring of ``radius`` (centre line) and ``tube`` (cross-section radius), m, around y."""

    def __init__(self, radius: float, tube: float):
        super().__init__()
        self.radius = radius
        self.tube = tube

    def intrinsic_transform(self) -> np.ndarray:
        # three.js's torus lies around z; turn it about x onto y. meshcat flattens this matrix
        # row by row and three.js reads it column by column, hence the transpose.
        return np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]]).T

    def lower(self, object_data) -> dict:
        return {"uuid": self.uuid, "type": "TorusGeometry", "radius": self.radius,
                "tube": self.tube, "radialSegments": 12, "tubularSegments": 48}
