"""Poincare-section coordinates <-> the full Pinocchio state (DESIGN.md section 2).

The section state is x = [q_c, v_c], the section's joint coordinates and their rates (for the
running biped [q1, q2, q3, q4, dq1, dq2, dq3, dq4]). The section's ``fixed`` joints are at
their values at rest; the other coordinates (the hip position of the biped) are fixed by
pinning the anchor frame at the origin, at rest: p_anchor(q) = 0 (solved by Newton's method)
and J_anchor(q) v = 0.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import SimulationError
from .graph import HybridSystem
from .robot import NO_STOP
from .terrain import PLANE_AXES

__all__ = ["MAX_RATE_OFFSET", "SectionMap", "offset_bound", "section_names", "section_offset"]


def section_names(system) -> list[str]:
    """Names of the section coordinates: the joints, then their rates prefixed with 'd'."""
    coords = list(system.section.coordinates)
    return coords + [f"d{c}" for c in coords]


MAX_RATE_OFFSET = 1000.0
"""rad/s (m/s for a slider): the largest rate offset of a start. No leg joint turns that fast:
the NLP holds section rates within 60 rad/s, the fastest shipped gait's knee peaks at 109."""


def section_offset(system, pairs) -> np.ndarray:
    """The offset vector of (name, value) pairs in section coordinates (rad, rad/s or m,
    m/s; unnamed ones 0). ValueError for an unknown or repeated name, or an offset no start
    can take (:func:`offset_bound`)."""
    names = section_names(system)
    offset = np.zeros(len(names))
    seen = set()
    for name, value in pairs:
        if name not in names:
            raise ValueError(f"unknown section coordinate {name!r}; expected one of: "
                             f"{', '.join(names)}")
        if name in seen:
            raise ValueError(f"{name} given twice")
        seen.add(name)
        bound, why = offset_bound(system, name)
        if not abs(value) <= bound:
            raise ValueError(f"{name} = {value:g}: expected an offset within +-{bound:g} "
                             f"{why}")
        offset[names.index(name)] = value
    return offset


def offset_bound(system, name: str) -> tuple[float, str]:
    """(largest |offset|, its unit and reason) of section coordinate ``name``: a joint's
    range between its URDF stops (beyond it every start is past a stop; a full turn for an
    angle without stops, NO_STOP for a slider without), a rate's MAX_RATE_OFFSET."""
    robot = system.robot
    rate = name not in system.section.coordinates
    joint = name[1:] if rate else name
    unit = "m" if robot.is_prismatic(joint) else "rad"
    if rate:
        return MAX_RATE_OFFSET, f"{unit}/s (no leg joint moves faster)"
    stops = {side: limit for j, _, side, limit in robot.joint_stops() if j == joint}
    if len(stops) == 2:
        return stops[1] - stops[-1], (f"{unit}, the range between the joint's URDF stops "
                                      f"[{stops[-1]:g}, {stops[1]:g}] {unit} (a larger one puts "
                                      "every start past a stop)")
    if unit == "rad":
        return 2 * np.pi, "rad (a full turn)"
    return NO_STOP, "m (a slider without stops)"


class SectionMap:
    """Converts between x (section coordinates) and (q, v) with the anchor at the origin."""

    def __init__(self, system: HybridSystem):
        robot = system.robot
        self.system = system
        self.model = robot.model
        self.data = self.model.createData()
        self.independent = np.array([robot.coordinate(j) for j in system.section.coordinates])
        self.fixed = np.array([robot.coordinate(j) for j, _ in system.section.fixed], dtype=int)
        self.fixed_values = np.array([value for _, value in system.section.fixed])
        taken = set(self.independent) | set(self.fixed)
        self.dependent = np.array([i for i in range(robot.nv) if i not in taken])
        self.anchor_id = robot.frame_id(system.section.anchor)
        self.rows = list(PLANE_AXES)
        if len(self.dependent) != len(self.rows):
            raise SimulationError(
                f"{system.path}: section.coordinates: expected all but {len(self.rows)} joint "
                f"coordinates (the anchor fixes {len(self.rows)}) outside 'fixed', got "
                f"{len(self.independent)} of {robot.nv - len(self.fixed)}")

    @property
    def n(self) -> int:
        return 2 * len(self.independent)

    def from_full(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """x = [q_c, v_c] from the full state."""
        return np.concatenate((q[self.independent], v[self.independent]))

    def off_fixed(self, q: np.ndarray, v: np.ndarray, tolerance: float = 1e-8) -> str:
        """Why the full state is not on the section's fixed joints (a joint further than
        ``tolerance`` from its value, or moving), or '' when it is."""
        names = [j for j, _ in self.system.section.fixed]
        for name, i, value in zip(names, self.fixed, self.fixed_values):
            if abs(q[i] - value) > tolerance or abs(v[i]) > tolerance:
                return (f"joint '{name}' is at {q[i]:.9g} moving at {v[i]:.3g} at the section; "
                        f"the section fixes it at {value:g} at rest")
        return ""

    def to_full(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) with q_c, v_c from x, the anchor at the origin and at rest (all NaN for a
        non-finite x, which the simulator then reports as a failed step)."""
        x = np.asarray(x, dtype=float)
        if not np.isfinite(x).all():
            return np.full(self.model.nq, np.nan), np.full(self.model.nv, np.nan)
        k = len(self.independent)
        q = np.zeros(self.model.nq)
        q[self.independent] = x[:k]
        q[self.fixed] = self.fixed_values
        for _ in range(20):
            pin.forwardKinematics(self.model, self.data, q)
            p = pin.updateFramePlacement(self.model, self.data, self.anchor_id).translation[self.rows]
            if np.linalg.norm(p) < 1e-15:
                break
            jac = self.anchor_jacobian(q)
            q[self.dependent] -= np.linalg.solve(jac[:, self.dependent], p)
        jac = self.anchor_jacobian(q)
        v = np.zeros(self.model.nv)
        v[self.independent] = x[k:]
        v[self.dependent] = -np.linalg.solve(jac[:, self.dependent], jac[:, self.independent] @ x[k:])
        return q, v

    def anchor_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the anchor's position (paper X, Y rows) in q, shape (2, nv)."""
        pin.computeJointJacobians(self.model, self.data, q)
        return pin.getFrameJacobian(self.model, self.data, self.anchor_id,
                                    pin.LOCAL_WORLD_ALIGNED)[self.rows]

    def tangent(self, x: np.ndarray) -> np.ndarray:
        """d(q, v)/dx of the embedding :meth:`to_full` (anchor pinned at the origin, at
        rest), shape (2 nv, n)."""
        model, data = self.model, self.data
        q, v = self.to_full(x)
        ind, dep = self.independent, self.dependent
        k, nv = len(ind), model.nv
        jac = self.anchor_jacobian(q)
        dq_dx = np.zeros((nv, k))
        dq_dx[ind, np.arange(k)] = 1.0
        dq_dx[dep] = -np.linalg.solve(jac[:, dep], jac[:, ind])    # dq_dep / dq_ind
        tangent = np.zeros((2 * nv, 2 * k))
        tangent[:nv, :k] = dq_dx
        tangent[nv:, k:] = dq_dx
        for j in range(k):                                        # d v_dep / d q_ind,j via dJ
            pin.computeJointJacobiansTimeVariation(model, data, q, dq_dx[:, j])
            djac = pin.getFrameJacobianTimeVariation(model, data, self.anchor_id,
                                                     pin.LOCAL_WORLD_ALIGNED)[self.rows]
            tangent[nv + dep, j] = -np.linalg.solve(jac[:, dep], djac @ v)
        return tangent
