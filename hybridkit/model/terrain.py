"""The sagittal plane and the terrain line: the one place where paper and URDF axes meet.

The paper works in a plane with X forward and Y up. URDF files follow ROS REP 103 (z up), so
the robot moves in the URDF's x-z plane: **paper (X, Y) = URDF (x, z)**. Everything in
hybridkit that reports planar quantities (foot positions, ground reactions, impulses) uses
:func:`to_plane` to go from a 3-vector in the URDF world frame to the paper's 2-vector.

The terrain is the line Y = X tan(phi) through the origin (paper section 2.4), phi > 0 uphill.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["PLANE_AXES", "to_plane", "to_world", "Terrain"]

PLANE_AXES = (0, 2)
"""Indices of the paper's X and Y axes in a URDF world-frame 3-vector."""


def to_plane(vector_world: np.ndarray) -> np.ndarray:
    """Paper (X, Y) components of a URDF world-frame vector (..., 3) -> (..., 2)."""
    return np.asarray(vector_world)[..., PLANE_AXES]


def to_world(vector_plane: np.ndarray) -> np.ndarray:
    """URDF world-frame 3-vector of a paper (X, Y) vector (zero out of the plane)."""
    out = np.zeros(3)
    out[list(PLANE_AXES)] = vector_plane
    return out


@dataclass(frozen=True)
class Terrain:
    """Straight terrain line through the origin with slope ``slope_deg`` (signed degrees)."""

    slope_deg: float = 0.0

    @property
    def slope_rad(self) -> float:
        return float(np.deg2rad(self.slope_deg))

    @cached_property
    def normal(self) -> np.ndarray:
        """Unit normal (paper X, Y) pointing out of the ground: (-sin phi, cos phi)."""
        phi = self.slope_rad
        return np.array([-np.sin(phi), np.cos(phi)])

    @cached_property
    def tangent(self) -> np.ndarray:
        """Unit tangent (paper X, Y) pointing uphill-forward: (cos phi, sin phi)."""
        phi = self.slope_rad
        return np.array([np.cos(phi), np.sin(phi)])

    def height(self, p_plane: np.ndarray) -> float:
        """Signed distance of a point (paper X, Y) above the terrain line, in metres."""
        return float(self.normal @ np.asarray(p_plane))

    def along(self, p_plane: np.ndarray) -> float:
        """Coordinate of a point along the terrain line, in metres from the origin."""
        return float(self.tangent @ np.asarray(p_plane))
